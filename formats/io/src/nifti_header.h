// Private to formats/io: the NIfTI-1 and NIfTI-2 header (.nii, .nii.gz), read and checked
// as far as the voxels, for reading whole (nifti.cpp: read_nifti) and by slabs
// (VolumeStream). Format: https://nifti.nimh.nih.gov/nifti-1 and /nifti-2
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "endian.h"
#include "inflate.h"
#include "wvol/volume_io.h"

namespace wvol::io::detail {

Status nifti_truncated(std::string message);

// The file's bytes in order, inflated when they start with the gzip magic. Deciding by
// content rather than by name also reads an uncompressed .nii.gz, as nibabel does.
class NiftiSource {
public:
    explicit NiftiSource(detail::InputFile& file) : file_(file) {}

    Status open() {
        uint8_t magic[2] = {0, 0};
        auto got = file_.read_at(0, magic, 2);
        if (!got.ok()) return got.status();
        if (!(*got == 2 && magic[0] == 0x1f && magic[1] == 0x8b)) return Status::Ok();
        detail::Inflater::Options options;
        options.window_bits = 15 + 16;
        options.invalid = "gzip data are not valid";
        gzip_.emplace(file_, 0, std::move(options));
        return gzip_->start();
    }
    bool gzip() const { return gzip_.has_value(); }

    // Up to n bytes; fewer only where the data end.
    Result<size_t> read(void* out, size_t n) {
        auto got = gzip_ ? gzip_->read(out, n) : file_.read_at(position_, out, n);
        if (got.ok()) position_ += *got;
        return got;
    }

    Status skip_to(uint64_t target) {
        if (!gzip_) {
            position_ = target;
            return Status::Ok();
        }
        auto skipped = gzip_->skip(target > position_ ? target - position_ : 0);
        if (!skipped.ok()) return skipped.status();
        position_ += *skipped;
        if (position_ < target) {
            return nifti_truncated("gzip data end at byte " + std::to_string(position_) +
                             ", before the voxel data at vox_offset " + std::to_string(target));
        }
        return Status::Ok();
    }

    // After the voxels: the gzip member must reach its trailer, whose CRC inflate checks.
    // Anything beyond the voxels is ignored, as niftiio and nibabel do.
    Status check_end() {
        if (!gzip_) return Status::Ok();
        auto end = gzip_->finish(/*errors_first=*/true);
        if (!end.ok()) return end.status();
        if (*end == detail::Inflater::End::kCutShort) return nifti_truncated("gzip data end before their trailer");
        return Status::Ok();
    }

private:
    detail::InputFile& file_;
    std::optional<detail::Inflater> gzip_;
    uint64_t position_ = 0;  // in the (inflated) data
};

// NIfTI-1 and NIfTI-2 header fields, widened to the NIfTI-2 types.
struct NiftiHeader {
    int version = 1;
    bool swapped = false;
    int datatype = 0;
    int64_t dim[8] = {};
    double pixdim[8] = {};
    double vox_offset = 0;
    double scl_slope = 0, scl_inter = 0;
    int qform_code = 0, sform_code = 0;
    double quatern[3] = {}, qoffset[3] = {};
    double srow[3][4] = {};
    int xyzt_units = 0;
};

enum class NiftiStored { kU8, kI8, kI16, kU16, kI32, kU32, kI64, kU64, kF32, kF64 };

struct NiftiStoredType {
    NiftiStored kind;
    size_t width;
};

struct NiftiScale {
    bool on = false;
    double slope = 1, inter = 0;
};

// The stored type when values need no conversion.
std::optional<VoxelType> nifti_direct_type(NiftiStored s);

// Everything read_nifti checks before it allocates the voxels: the header, the stored
// type and dims within `limits` (as float32, the widest type conversion can give), the
// geometry, the scale, and the file's size against vox_offset and the data; the source is
// left at vox_offset.
struct NiftiLayout {
    NiftiHeader h;
    NiftiStoredType stored;
    uint64_t count = 0;         // voxels
    uint64_t stored_bytes = 0;  // count * stored.width
    uint64_t vox_offset = 0;
    NiftiScale scale;
    Volume shape;  // dims and geometry, no data
    // The stored type, when the values need no conversion (direct type and no scale).
    std::optional<VoxelType> in_place;
};
Result<NiftiLayout> read_nifti_layout(InputFile& file, NiftiSource& src, const ReadLimits& limits);
}  // namespace wvol::io::detail
