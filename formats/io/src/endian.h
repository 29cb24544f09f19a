// Private helpers shared by the io sources: byte order, size checks against the read
// limits, errno mapping and a small positioned-read file handle (file.cpp).
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <new>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "wvol/status.h"
#include "wvol/types.h"
#include "wvol/volume_io.h"

namespace wvol::io::detail {

constexpr bool kHostBigEndian = std::endian::native == std::endian::big;

// A valid file using a feature the readers do not support (Status::Corrupt's sibling).
inline Status unsupported(std::string message) {
    return Status(ErrorCode::kUnsupported, std::move(message));
}

// Reverses each `width`-byte element of `data` in place (width 1, 2, 4 or 8).
inline void swap_bytes(void* data, size_t count, size_t width) {
    auto* p = static_cast<uint8_t*>(data);
    switch (width) {
        case 2:
            for (size_t i = 0; i < count; ++i, p += 2) std::swap(p[0], p[1]);
            break;
        case 4:
            for (size_t i = 0; i < count; ++i, p += 4) {
                std::swap(p[0], p[3]);
                std::swap(p[1], p[2]);
            }
            break;
        case 8:
            for (size_t i = 0; i < count; ++i, p += 8) {
                for (int k = 0; k < 4; ++k) std::swap(p[k], p[7 - k]);
            }
            break;
        default:
            break;
    }
}

// Byte count of a volume, refusing sizes that do not fit a Dims, overflow, or exceed
// the caller's voxel limit. Run before any allocation so that a hostile header cannot
// make us reserve memory.
inline Result<size_t> checked_volume_bytes(const uint64_t sizes[3], VoxelType type,
                                           const ReadLimits& limits) {
    for (int i = 0; i < 3; ++i) {
        if (sizes[i] > UINT32_MAX) {
            return Status(ErrorCode::kTooLarge, "size " + std::to_string(sizes[i]) +
                                                    " on axis " + std::to_string(i) +
                                                    " exceeds 4294967295");
        }
    }
    uint64_t count = 0, bytes = 0;
    if (__builtin_mul_overflow(sizes[0], sizes[1], &count) ||
        __builtin_mul_overflow(count, sizes[2], &count)) {
        return Status(ErrorCode::kTooLarge, "sizes " + std::to_string(sizes[0]) + " " +
                                                std::to_string(sizes[1]) + " " +
                                                std::to_string(sizes[2]) +
                                                " overflow a 64-bit voxel count");
    }
    if (count > limits.max_voxels) {
        return Status(ErrorCode::kTooLarge, "volume has " + std::to_string(count) +
                                                " voxels, more than the limit of " +
                                                std::to_string(limits.max_voxels));
    }
    if (__builtin_mul_overflow(count, uint64_t(voxel_size(type)), &bytes) ||
        bytes > SIZE_MAX) {
        return Status(ErrorCode::kTooLarge,
                      "volume of " + std::to_string(count) + " voxels overflows memory size");
    }
    return size_t(bytes);
}

// Sizes a voxel buffer, mapping allocation failure to kOutOfMemory.
inline Status allocate(std::vector<uint8_t>& data, size_t bytes) {
    try {
        data.resize(bytes);
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory,
                      "cannot allocate " + std::to_string(bytes) + " bytes for the volume");
    } catch (const std::length_error&) {
        return Status(ErrorCode::kOutOfMemory,
                      "cannot allocate " + std::to_string(bytes) + " bytes for the volume");
    }
    return Status::Ok();
}

// kNoSpace for a full device or a file-size limit, kIo with strerror otherwise.
Status errno_status(const std::string& what, int err);

// Read-only file, read by offset so that header and data can be read independently.
class InputFile {
public:
    InputFile() = default;
    ~InputFile();
    InputFile(const InputFile&) = delete;
    InputFile& operator=(const InputFile&) = delete;

    // `what` names the file in messages ("" for the caller's primary path).
    Status open(const std::string& path, const std::string& what = "");
    uint64_t size() const { return size_; }
    bool regular() const { return regular_; }
    // Reads up to n bytes at offset; fewer only at end of file.
    Result<size_t> read_at(uint64_t offset, void* buf, size_t n);

private:
    int fd_ = -1;
    uint64_t size_ = 0;
    bool regular_ = false;
    std::string what_;
};

// The NRRD header text for a raw little-endian volume; names `data_file` when the
// header is detached, else ends with the blank line that precedes attached data
// (nrrd.cpp).
std::string nrrd_header(const VolumeView& volume, const std::string& data_file);

// Writers chosen by write_volume (raw.cpp) after it has checked dims and data: .mha/.mhd
// (metaimage.cpp) and .nii/.nii.gz (nifti.cpp). `path` keeps its extension.
Status write_metaimage(const std::string& path, const VolumeView& volume, const SliceFill& fill,
                       const WriteOptions& options);
// The voxels fill() gives, slab by slab, to `file`: little-endian (NRRD, raw) or in the
// host's order (MetaImage, which declares it).
Status write_slices(AtomicFile& file, const VolumeView& shape, const SliceFill& fill, bool little_endian);
Status write_nifti(const std::string& path, const VolumeView& volume, const WriteOptions& options);

// Geometry every writer checks first: spacing finite and > 0, origin and direction finite.
Status check_geometry(const VolumeView& volume);

}  // namespace wvol::io::detail
