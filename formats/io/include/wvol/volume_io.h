// wvol formats: reading and writing uncompressed volume files (NRRD, raw), and
// crash-safe file output.
//
// Errors are values: messages name the problem, not the file; the caller adds the
// path it passed in. When a detached header names a data file, the message names
// that data file.
#pragma once

#include <cstdint>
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
    std::vector<uint8_t> data;  // dims.count() * voxel_size(type) bytes

    VolumeView view() const {
        VolumeView v;
        v.data = data.data();
        v.type = type;
        v.dims = dims;
        for (int i = 0; i < 3; ++i) v.spacing[i] = spacing[i];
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
// Headerless raw voxels; the file size must equal dims * voxel size exactly.
Result<Volume> read_raw(const std::string& path, const RawLayout& layout,
                        const ReadLimits& limits = {});
// By extension: .nrrd/.nhdr through read_nrrd; anything else needs `raw`.
Result<Volume> read_volume(const std::string& path, const std::optional<RawLayout>& raw,
                           const ReadLimits& limits = {});

struct WriteOptions {
    bool overwrite = false;  // without it, an existing output is an error (kIo)
};

// .nrrd writes an attached header; .nhdr writes a detached header plus a .raw data file
// beside it; .raw writes bare voxels (little-endian). Chosen by extension.
Status write_volume(const std::string& path, const VolumeView& volume,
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
