// Private to formats/io: what the readers and writers of a text header with its voxels
// (NRRD, MetaImage) share. The header's lines, bounded so that hostile or binary input is
// not scanned (and buffered) without end; where the voxels are (after the header, or in a
// data file it names); reading them; and writing a detached header with its data file.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "endian.h"
#include "inflate.h"
#include "wvol/volume_io.h"

namespace wvol::io::detail {

// Real headers are a few hundred bytes; these bounds only stop runaway input.
constexpr size_t kMaxHeaderBytes = size_t(1) << 20;
constexpr size_t kMaxLineBytes = size_t(1) << 16;

// The first kMaxHeaderBytes of a file, taken line by line.
class HeaderLines {
public:
    // `format` names the header in messages ("NRRD", "MetaImage").
    Status read(InputFile& file, const char* format);

    bool empty() const { return text_.empty(); }
    // The text is the whole file, not its first kMaxHeaderBytes.
    bool whole_file() const { return whole_file_; }
    // Every line has been taken.
    bool at_end() const { return pos_ == text_.size(); }
    // The line taken last ended the text without a newline.
    bool last() const { return last_; }
    // The offset after the lines taken so far: where attached data begin.
    uint64_t position() const { return pos_; }
    int line_number() const { return line_number_; }

    // The next line without its newline; an error when it is longer than kMaxLineBytes or
    // runs past kMaxHeaderBytes.
    Result<std::string_view> next();
    // kTooLarge: the header runs past kMaxHeaderBytes.
    Status too_long() const;

private:
    std::string text_;
    const char* format_ = "";
    bool whole_file_ = false, last_ = false;
    size_t pos_ = 0;
    int line_number_ = 0;
};

// The words a header's messages use for its sizes: NRRD {"sizes", "dimension", "size",
// "bad size"}, MetaImage {"DimSize", "NDims", "DimSize", "bad DimSize value"}.
struct SizeWords {
    const char* field;  // "sizes has 2 values, dimension is 3"
    const char* count;
    const char* item;  // "size 0 on axis 1"
    const char* bad;   // "bad size \"x\""
};
// Three sizes of at least 1, blank-separated.
Status parse_sizes(std::string_view value, const SizeWords& words, uint64_t sizes[3]);

// Where a header's voxels are: after it in its own file, or in the data file it names,
// relative to the header's directory. `what` names them in messages.
struct VoxelSource {
    InputFile data_file;
    InputFile* file = nullptr;
    uint64_t start = 0;
    std::string what;
};
Status locate_voxels(InputFile& header_file, const std::string& header_path, uint64_t header_end,
                     const std::optional<std::string>& data_file, VoxelSource& out);

// Where a file's voxels are for VolumeStream: raw bytes from `offset` of *voxels.file, or
// a compressed stream from there (inflated with `inflate`) whose first `skip` inflated
// bytes are dropped. Never moved once filled (voxels.file may point at header_file).
struct StreamSource {
    InputFile header_file;
    VoxelSource voxels;
    uint64_t offset = 0;
    bool compressed = false;
    Inflater::Options inflate;
    uint64_t skip = 0;
};

// A volume's shape, geometry and byte order as a header gives them.
struct VolumeLayout {
    VoxelType type = VoxelType::kU8;
    uint64_t sizes[3] = {0, 0, 0};
    size_t bytes = 0;
    double spacing[3] = {1, 1, 1};
    double origin[3] = {0, 0, 0};
    double direction[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    bool big_endian = false;
};
// A Volume with the layout's type, dims and geometry and no data yet.
Volume empty_volume(const VolumeLayout& layout);
// The voxels, read in the layout's byte order, put in the host's.
void to_host_order(Volume& v, const VolumeLayout& layout);

// Reads layout.bytes at `offset` into v.data. A short read (the file shrank since its
// size was checked) is kTruncated with need(bytes read).
Status read_voxels(InputFile& file, uint64_t offset, const VolumeLayout& layout, Volume& v,
                   const std::function<std::string(uint64_t)>& need);

// The one reading of a text header with its voxels, `format` ("NRRD") naming it:
// read_header(InputFile&) -> Result<RawHeader> (with header_end); interpret(raw, limits)
// -> Result<Header> (a VolumeLayout with data_file); read_data(VoxelSource&, header,
// Volume&), which fills v.data in the file's byte order.
template <class ReadHeader, class Interpret, class ReadData>
Result<Volume> read_header_and_voxels(const std::string& path, const ReadLimits& limits, const char* format,
                                      ReadHeader read_header, Interpret interpret, ReadData read_data) {
    InputFile file;
    WVOL_RETURN_IF_ERROR(file.open(path));
    if (!file.regular()) return unsupported(std::string(format) + " input must be a regular file");
    auto raw = read_header(file);
    if (!raw.ok()) return raw.status();
    auto header = interpret(*raw, limits);
    if (!header.ok()) return header.status();
    VoxelSource src;
    WVOL_RETURN_IF_ERROR(locate_voxels(file, path, raw->header_end, header->data_file, src));
    Volume v = empty_volume(*header);
    WVOL_RETURN_IF_ERROR(read_data(src, *header, v));
    to_host_order(v, *header);
    return v;
}

// read_header_and_voxels' first half, for VolumeStream: the header read and interpreted
// and the voxels located into `src`, the interpreted header returned.
template <class Header, class ReadHeader, class Interpret>
Result<Header> open_header_stream(const std::string& path, const ReadLimits& limits, const char* format,
                                  ReadHeader read_header, Interpret interpret, StreamSource& src) {
    WVOL_RETURN_IF_ERROR(src.header_file.open(path));
    if (!src.header_file.regular()) return unsupported(std::string(format) + " input must be a regular file");
    auto raw = read_header(src.header_file);
    if (!raw.ok()) return raw.status();
    auto header = interpret(*raw, limits);
    if (!header.ok()) return header.status();
    WVOL_RETURN_IF_ERROR(locate_voxels(src.header_file, path, raw->header_end, header->data_file, src.voxels));
    return header;
}

// Lower-case extension with its dot ("" if none), from the last path component only;
// ".nii.gz" counts as one extension (raw.cpp; read_volume and VolumeStream choose by it).
std::string extension(const std::string& path);
bool is_directory(const std::string& path);

// A format whose slabs take more than offsets into its data (NIfTI's conversion): read
// as VolumeStream::read reads, in host order.
class SlabSource {
public:
    virtual ~SlabSource() = default;
    virtual Status read(uint32_t z0, uint32_t nz, void* out) = 0;
};
// `shape`: dims, type and geometry (no data).
Result<std::unique_ptr<SlabSource>> open_nifti_stream(const std::string& path, const ReadLimits& limits,
                                                      Volume& shape);
// A DICOM series (a directory, or one slice file): every slice decoded once at open to
// choose read_dicom_series's type; `report` as read_dicom_series fills it (dicom.cpp).
Result<std::unique_ptr<SlabSource>> open_dicom_stream(const std::string& path, const DicomOptions& options,
                                                      const ReadLimits& limits, Volume& shape,
                                                      DicomReport& report);

// An NRRD file's layout and where its voxels are, checked as read_nrrd checks them
// (nrrd.cpp), for VolumeStream.
Status open_nrrd_stream(const std::string& path, const ReadLimits& limits, VolumeLayout& layout,
                        StreamSource& src);

// The same for MetaImage (metaimage.cpp).
Status open_metaimage_stream(const std::string& path, const ReadLimits& limits, VolumeLayout& layout,
                             StreamSource& src);

// Writes a detached header at `path` and its data file at `data_path` (named `data_name`
// in messages). Both are opened first, so that an existing header is refused before any
// data is written; without overwrite, a data file left without its header is removed.
Status write_detached(const std::string& path, const std::string& header, const std::string& data_path,
                      const std::string& data_name, const WriteOptions& options,
                      const std::function<Status(AtomicFile&)>& write_data);

}  // namespace wvol::io::detail
