// wvol formats: reading and writing uncompressed volume files (NRRD, MetaImage, NIfTI,
// DICOM series, raw), and crash-safe file output.
//
// Geometry (spacing, origin, direction) is carried in the LPS patient frame of
// VolumeView (wvol/types.h) whatever the file's own convention: NIfTI's RAS is converted
// on the way in and out.
//
// Errors are values: messages name the problem, not the file; the caller adds the
// path it passed in. When a detached header names a data file, the message names
// that data file.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "wvol/status.h"
#include "wvol/types.h"

namespace wvol::io {

// An owning uncompressed volume: x fastest, native byte order.
struct Volume {
    VoxelType type = VoxelType::kI16;
    Dims dims;
    double spacing[3] = {1, 1, 1};
    double origin[3] = {0, 0, 0};
    double direction[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major, columns are axes
    std::vector<uint8_t> data;  // dims.count() * voxel_size(type) bytes

    VolumeView view() const {
        VolumeView v;
        v.data = data.data();
        v.type = type;
        v.dims = dims;
        for (int i = 0; i < 3; ++i) v.spacing[i] = spacing[i];
        for (int i = 0; i < 3; ++i) v.origin[i] = origin[i];
        for (int i = 0; i < 9; ++i) v.direction[i] = direction[i];
        return v;
    }
};

struct ReadLimits {
    // Refuse volumes with more voxels than this before allocating (2^34 by default).
    uint64_t max_voxels = uint64_t(1) << 34;
};

struct RawLayout {
    Dims dims;
    VoxelType type = VoxelType::kI16;
    bool big_endian = false;
};

// NRRD (attached .nrrd or detached .nhdr): dimension 3, types uchar/short/ushort/float
// (and their NRRD synonyms), encodings raw and gzip, endian little or big, "spacings".
Result<Volume> read_nrrd(const std::string& path, const ReadLimits& limits = {});
// MetaImage (.mha with the data inline, .mhd with ElementDataFile LOCAL or a data file):
// ObjectType Image, NDims 3, ElementType MET_UCHAR/MET_SHORT/MET_USHORT/MET_FLOAT,
// ElementSpacing, Offset (Position/Origin), TransformMatrix (Rotation/Orientation),
// BinaryDataByteOrderMSB (ElementByteOrderMSB), CompressedData (zlib). Lists, file
// patterns and other element types are refused by name.
Result<Volume> read_metaimage(const std::string& path, const ReadLimits& limits = {});

// NIfTI-1 and NIfTI-2 in one file (.nii), plain or gzip (told by content, not by name).
// Scalar data of 1 to 3 dimensions, or more where every axis past the third has size 1
// (a 4D file with one volume). uint8, int16, uint16 and float32 are read as they are;
// int8, int32, uint32, int64 and uint64 become i16 (else u16) when every value fits,
// else f32; float64 becomes f32, rounding values that float32 cannot hold exactly.
// A set scl_slope (nonzero, finite, and not slope 1 with inter 0) gives the values
// stored * slope + inter; when all are integral they take the first of the stored type
// (if u8, i16 or u16), i16 and u16 that holds them, else f32 (NaN passes through).
// Geometry: the sform when sform_code > 0, else the qform, else pixdim alone (origin 0,
// identity direction); RAS becomes LPS, metres and microns millimetres. Header
// extensions are skipped; two-file .hdr/.img is refused.
Result<Volume> read_nifti(const std::string& path, const ReadLimits& limits = {});

// A DICOM series: a directory of single-frame slices (any transfer syntax GDCM decodes,
// JPEG lossless included). Slices are sorted by position along the slice normal. Values
// are rescaled to modality units (Hounsfield for CT): i16 when slope and intercept are
// integral and every value fits, else f32. One slice file given instead of a directory
// reads as a one-slice volume, its z spacing its SliceThickness (else 1 mm), with a note
// in DicomReport::warnings.
struct DicomOptions {
    std::string series_uid;  // which series, when the directory holds several
};
struct DicomReport {
    std::string series_uid;
    size_t slices = 0;
    double min_gap = 0, max_gap = 0;  // between neighbouring slice positions, mm
    std::vector<std::string> warnings;  // gaps, uneven spacing, skipped files
};
// Without GDCM (WVOL_WITH_GDCM off) this returns kUnsupported.
Result<Volume> read_dicom_series(const std::string& directory, const DicomOptions& options = {},
                                 const ReadLimits& limits = {}, DicomReport* report = nullptr);
bool dicom_supported();
// A DICOM Part 10 file (a 128-byte preamble, then "DICM"), whatever its name; false for
// anything that is not a readable regular file. Needs no GDCM.
bool is_dicom_file(const std::string& path);

// Headerless raw voxels; the file size must equal dims * voxel size exactly.
Result<Volume> read_raw(const std::string& path, const RawLayout& layout,
                        const ReadLimits& limits = {});
// By extension: .nrrd/.nhdr, .mha/.mhd, .nii/.nii.gz; a directory is a DICOM series;
// without `raw`, a DICOM file (is_dicom_file) is a one-slice series; anything else needs
// `raw`.
Result<Volume> read_volume(const std::string& path, const std::optional<RawLayout>& raw,
                           const ReadLimits& limits = {});

// A volume file read slab by slab, for a streaming encode: its shape and geometry are
// read and checked at open as read_volume() checks them, the voxels when asked, a range of
// whole slices at a time in the host's byte order. Raw, NRRD (raw and gzip, attached or
// detached), MetaImage (raw and zlib, .mha and .mhd), NIfTI (.nii, .nii.gz; stored
// values that need converting are all looked at once at open, to choose the type as
// read_volume does) and DICOM series (a directory or a slice file, read_dicom_series's
// series: every slice is decoded once at open for the same reason, one slice's memory at
// a time); other formats are kUnsupported. Reads may come in any order, but compressed
// data is read in order:
// a read before the last one's end inflates from the top again, one past it inflates and
// drops what lies between, so in-order reads (a pass, or a rank's share) are the cheap ones.
class VolumeStream {
public:
    static Result<std::unique_ptr<VolumeStream>> open(const std::string& path, const std::optional<RawLayout>& raw,
                                                      const ReadLimits& limits = {}, const DicomOptions& dicom = {});
    ~VolumeStream();
    // Type, dims and geometry; no data.
    const Volume& shape() const;
    // For a DICOM series, what read_dicom_series reports (its warnings); else null.
    const DicomReport* dicom_report() const;
    // Slices [z0, z0 + nz) into out (nz * dims.x * dims.y voxels). A file cut short is
    // kTruncated, naming the data and what it holds.
    Status read(uint32_t z0, uint32_t nz, void* out);

    struct Impl;

private:
    explicit VolumeStream(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

struct WriteOptions {
    bool overwrite = false;  // without it, an existing output is an error (kIo)
};

// .nrrd writes an attached header; .nhdr writes a detached header plus a .raw data file
// beside it; .mha writes MetaImage with the data inline, .mhd a header plus a .raw data
// file; .nii and .nii.gz write NIfTI-1; .raw writes bare voxels (little-endian). Chosen
// by extension. Geometry goes into every format but raw.
Status write_volume(const std::string& path, const VolumeView& volume,
                    const WriteOptions& options = {});

// write_volume for a volume produced slab by slab (a streaming decode, a large phantom):
// fill(z0, nz, out) gives slices [z0, z0 + nz) in host order (nz * dims.x * dims.y voxels),
// z0 rising from 0 in steps of at most 16 slices; `shape` gives dims, type and geometry,
// its data unused. .raw, .nrrd, .nhdr, .mha and .mhd; NIfTI is kUnsupported (write_volume
// writes it whole). A failed fill leaves no output.
using SliceFill = std::function<Status(uint32_t z0, uint32_t nz, void* out)>;
Status write_volume_slices(const std::string& path, const VolumeView& shape, const SliceFill& fill,
                           const WriteOptions& options = {});

// Writes `bytes` to a temporary file beside `path`, fsyncs, then renames it over `path`.
// On any failure (including ENOSPC / EFBIG) the temporary is removed and `path` is left
// as it was. Refuses to replace an existing `path` unless options.overwrite.
Status write_file_atomic(const std::string& path, const void* bytes, size_t size,
                         const WriteOptions& options = {});

// Streaming form of write_file_atomic for large outputs. The temporary is
// `.NAME.tmp.PID.N` beside `path`; open() first removes such temporaries of the same
// NAME whose PID is no longer running (left by a writer killed with SIGKILL).
class AtomicFile {
public:
    AtomicFile() = default;
    ~AtomicFile();  // abandons (removes the temporary) unless commit() succeeded
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;

    Status open(const std::string& path, const WriteOptions& options = {});
    Status write(const void* bytes, size_t size);
    // At `offset` of the temporary (pwrite), for outputs written out of order.
    Status write_at(uint64_t offset, const void* bytes, size_t size);
    Status commit();  // flush, fsync, rename
    void abandon();
    const std::string& temp_path() const { return temp_path_; }

private:
    std::string path_, temp_path_;
    int fd_ = -1;
    bool overwrite_ = false;
};

// Reads a whole file, refusing files above max_bytes (kTooLarge).
Result<std::vector<uint8_t>> read_file(const std::string& path,
                                       uint64_t max_bytes = uint64_t(1) << 40);

}  // namespace wvol::io
