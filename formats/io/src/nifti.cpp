// NIfTI-1 and NIfTI-2 voxels (.nii, .nii.gz), read whole (read_nifti) or by slabs
// (VolumeStream): the stored values converted to the volume's type, which a first look at
// every value decides. The header is nifti_header.h's; the NIfTI-1 writer is nifti_write.cpp.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "nifti_header.h"
#include "voxel_data.h"

namespace wvol::io {
namespace {

using detail::NiftiLayout;
using detail::NiftiScale;
using detail::NiftiStored;
using detail::unsupported;

std::string number(double d) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", d);
    return buf;
}

// Calls fn(T{}) with the C type of a stored kind.
template <class Fn>
auto with_stored(NiftiStored kind, Fn&& fn) {
    switch (kind) {
        case NiftiStored::kU8: return fn(uint8_t{});
        case NiftiStored::kI8: return fn(int8_t{});
        case NiftiStored::kI16: return fn(int16_t{});
        case NiftiStored::kU16: return fn(uint16_t{});
        case NiftiStored::kI32: return fn(int32_t{});
        case NiftiStored::kU32: return fn(uint32_t{});
        case NiftiStored::kI64: return fn(int64_t{});
        case NiftiStored::kU64: return fn(uint64_t{});
        case NiftiStored::kF32: return fn(float{});
        case NiftiStored::kF64: return fn(double{});
    }
    return fn(uint8_t{});
}

template <class T>
double stored_value(const uint8_t* p, size_t i) {
    T x;
    std::memcpy(&x, p + i * sizeof(T), sizeof(T));
    return double(x);
}

double scaled(const NiftiScale& s, double stored) { return s.on ? stored * s.slope + s.inter : stored; }

// What the values tell of the type they fit: integral or not (the first one that is not
// ends the look), and the range of those looked at.
struct ValueScan {
    double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
    bool integral = true;
};

template <class T>
void scan_values(const uint8_t* raw, size_t count, const NiftiScale& scale, ValueScan& scan) {
    if constexpr (!std::is_integral_v<T>) {
        scan.integral = false;  // stored floats stay float32
    } else {
        for (size_t i = 0; i < count && scan.integral; ++i) {
            const double x = scaled(scale, stored_value<T>(raw, i));
            scan.integral = std::isfinite(x) && x == std::floor(x);
            scan.lo = std::min(scan.lo, x);
            scan.hi = std::max(scan.hi, x);
        }
    }
}

// The volume's type: the stored one where the values fit it, else the narrowest integer
// type they fit, else float32.
VoxelType output_type(NiftiStored kind, const ValueScan& scan) {
    if (!scan.integral) return VoxelType::kF32;
    auto fits = [&](VoxelType t) {
        switch (t) {
            case VoxelType::kU8: return scan.lo >= 0 && scan.hi <= 255;
            case VoxelType::kI16: return scan.lo >= -32768 && scan.hi <= 32767;
            case VoxelType::kU16: return scan.lo >= 0 && scan.hi <= 65535;
            case VoxelType::kF32: return true;
        }
        return false;
    };
    const std::optional<VoxelType> natural = detail::nifti_direct_type(kind);
    if (natural && fits(*natural)) return *natural;
    if (fits(VoxelType::kI16)) return VoxelType::kI16;
    if (fits(VoxelType::kU16)) return VoxelType::kU16;
    return VoxelType::kF32;
}

template <class Out>
void store(uint8_t* p, size_t i, Out x) {
    std::memcpy(p + i * sizeof(Out), &x, sizeof(Out));
}

// count stored values (native order) as `out`: value * slope + inter.
template <class T>
Status convert_values(const uint8_t* raw, size_t count, const NiftiScale& scale, VoxelType out, uint8_t* p) {
    for (size_t i = 0; i < count; ++i) {
        const double stored = stored_value<T>(raw, i);
        const double x = scaled(scale, stored);
        switch (out) {
            case VoxelType::kU8: p[i] = uint8_t(x); break;
            case VoxelType::kI16: store(p, i, int16_t(x)); break;
            case VoxelType::kU16: store(p, i, uint16_t(x)); break;
            case VoxelType::kF32:
                // Infinities and NaN stored as such pass; finite values must stay finite.
                if (std::fabs(x) > std::numeric_limits<float>::max() && std::isfinite(stored)) {
                    return unsupported("value " + number(x) +
                                       (scale.on ? " (after scl_slope and scl_inter)" : "") +
                                       " is outside the float32 range");
                }
                store(p, i, float(x));
                break;
        }
    }
    return Status::Ok();
}

void scan(const NiftiLayout& l, const uint8_t* raw, size_t count, ValueScan& s) {
    with_stored(l.stored.kind, [&](auto t) { scan_values<decltype(t)>(raw, count, l.scale, s); });
}
Status convert(const NiftiLayout& l, const uint8_t* raw, size_t count, VoxelType out, uint8_t* p) {
    return with_stored(l.stored.kind,
                       [&](auto t) { return convert_values<decltype(t)>(raw, count, l.scale, out, p); });
}

Status data_truncated(const NiftiLayout& l, uint64_t have) {
    return detail::nifti_truncated("data truncated: have " + std::to_string(have) + " bytes after vox_offset " +
                                   std::to_string(l.vox_offset) + ", need " + std::to_string(l.stored_bytes));
}

// Slabs of a NIfTI file: the stored slices read (inflated in order, from the top again
// for a read before the last one's end), put in host order and converted. A first pass
// at open decides the type where the values need converting.
class NiftiSlabs final : public detail::SlabSource {
public:
    Status open(const std::string& path, const ReadLimits& limits, Volume& shape) {
        WVOL_RETURN_IF_ERROR(file_.open(path));
        if (!file_.regular()) return unsupported("NIfTI input must be a regular file");
        src_ = std::make_unique<detail::NiftiSource>(file_);
        WVOL_RETURN_IF_ERROR(src_->open());
        auto layout = detail::read_nifti_layout(file_, *src_, limits);
        if (!layout.ok()) return layout.status();
        l_ = std::move(layout).value();
        slice_bytes_ = uint64_t(l_.shape.dims.x) * l_.shape.dims.y * l_.stored.width;
        type_ = l_.in_place ? *l_.in_place : VoxelType::kF32;
        if (!l_.in_place) WVOL_RETURN_IF_ERROR(choose_type());
        shape = l_.shape;
        shape.type = type_;
        return Status::Ok();
    }

    Status read(uint32_t z0, uint32_t nz, void* out) override {
        const uint64_t count = uint64_t(nz) * l_.shape.dims.x * l_.shape.dims.y;
        if (l_.in_place) return read_stored(z0, nz, static_cast<uint8_t*>(out));
        WVOL_RETURN_IF_ERROR(detail::allocate(raw_, size_t(count * l_.stored.width)));
        WVOL_RETURN_IF_ERROR(read_stored(z0, nz, raw_.data()));
        return convert(l_, raw_.data(), size_t(count), type_, static_cast<uint8_t*>(out));
    }

private:
    // Every value looked at, slab by slab, until one is not integral.
    Status choose_type() {
        ValueScan s;
        const uint32_t depth = l_.shape.dims.z;
        for (uint32_t z = 0; z < depth && s.integral; z += 16) {
            const uint32_t nz = std::min(16u, depth - z);
            WVOL_RETURN_IF_ERROR(detail::allocate(raw_, size_t(nz * slice_bytes_)));
            WVOL_RETURN_IF_ERROR(read_stored(z, nz, raw_.data()));
            scan(l_, raw_.data(), size_t(nz * slice_bytes_ / l_.stored.width), s);
        }
        type_ = output_type(l_.stored.kind, s);
        return Status::Ok();
    }

    Status read_stored(uint32_t z0, uint32_t nz, uint8_t* out) {
        if (src_->gzip() && z0 < next_z_) {
            src_ = std::make_unique<detail::NiftiSource>(file_);
            WVOL_RETURN_IF_ERROR(src_->open());
            next_z_ = 0;
        }
        const uint64_t at = uint64_t(z0) * slice_bytes_, n = uint64_t(nz) * slice_bytes_;
        WVOL_RETURN_IF_ERROR(src_->skip_to(l_.vox_offset + at));
        auto got = src_->read(out, size_t(n));
        if (!got.ok()) return got.status();
        if (*got < n) return data_truncated(l_, at + *got);
        next_z_ = z0 + nz;
        if (next_z_ == l_.shape.dims.z) WVOL_RETURN_IF_ERROR(src_->check_end());
        if (l_.h.swapped) detail::swap_bytes(out, size_t(n / l_.stored.width), l_.stored.width);
        return Status::Ok();
    }

    detail::InputFile file_;
    std::unique_ptr<detail::NiftiSource> src_;
    NiftiLayout l_;
    uint64_t slice_bytes_ = 0;  // stored
    VoxelType type_ = VoxelType::kF32;
    uint32_t next_z_ = 0;
    std::vector<uint8_t> raw_;
};

}  // namespace

namespace detail {

Result<std::unique_ptr<SlabSource>> open_nifti_stream(const std::string& path, const ReadLimits& limits,
                                                      Volume& shape) {
    auto slabs = std::make_unique<NiftiSlabs>();
    WVOL_RETURN_IF_ERROR(slabs->open(path, limits, shape));
    return std::unique_ptr<SlabSource>(std::move(slabs));
}

}  // namespace detail

Result<Volume> read_nifti(const std::string& path, const ReadLimits& limits) {
    detail::InputFile file;
    WVOL_RETURN_IF_ERROR(file.open(path));
    if (!file.regular()) return unsupported("NIfTI input must be a regular file");
    detail::NiftiSource src(file);
    WVOL_RETURN_IF_ERROR(src.open());
    auto layout = detail::read_nifti_layout(file, src, limits);
    if (!layout.ok()) return layout.status();
    const NiftiLayout& l = *layout;
    Volume v = l.shape;
    std::vector<uint8_t> raw;
    std::vector<uint8_t>& buffer = l.in_place ? v.data : raw;
    WVOL_RETURN_IF_ERROR(detail::allocate(buffer, size_t(l.stored_bytes)));
    auto got = src.read(buffer.data(), buffer.size());
    if (!got.ok()) return got.status();
    if (*got < l.stored_bytes) return data_truncated(l, *got);
    WVOL_RETURN_IF_ERROR(src.check_end());
    // A header in the other byte order from the host's means data in that order too.
    if (l.h.swapped) detail::swap_bytes(buffer.data(), size_t(l.count), l.stored.width);
    if (l.in_place) {
        v.type = *l.in_place;
        return v;
    }
    ValueScan s;
    scan(l, raw.data(), size_t(l.count), s);
    v.type = output_type(l.stored.kind, s);
    WVOL_RETURN_IF_ERROR(detail::allocate(v.data, size_t(l.count) * voxel_size(v.type)));
    WVOL_RETURN_IF_ERROR(convert(l, raw.data(), size_t(l.count), v.type, v.data.data()));
    return v;
}

}  // namespace wvol::io
