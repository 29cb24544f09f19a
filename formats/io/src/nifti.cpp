// NIfTI-1 and NIfTI-2 reading (.nii, .nii.gz); the NIfTI-1 writer is nifti_write.cpp.
// Format: https://nifti.nimh.nih.gov/nifti-1 and https://nifti.nimh.nih.gov/nifti-2
//
// The header is parsed here; niftiio supplies the header structs, their byte swapping and
// the quaternion maths. Its file readers are not used: asked for "a.nii" they open
// "a.nii.gz" or "a.hdr" + "a.img" when that is what exists, they allocate what the header
// declares (extensions, data) before a caller could check it, and they report failures
// only as text on stderr.
#include <nifti2_io.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "endian.h"
#include "inflate.h"
#include "wvol/volume_io.h"

namespace wvol::io {
namespace {

using detail::unsupported;

Status truncated(std::string message) { return Status(ErrorCode::kTruncated, std::move(message)); }

std::string number(double d) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", d);
    return buf;
}

// Deflate expands at most 1032:1; a header asking for more than this can hold is refused
// before its buffer is allocated.
constexpr uint64_t kMaxInflateRatio = 1040;
// Bytes the reader will inflate and drop to reach vox_offset (header extensions).
constexpr uint64_t kMaxExtensionBytes = uint64_t(1) << 30;

// The file's bytes in order, inflated when they start with the gzip magic. Deciding by
// content rather than by name also reads an uncompressed .nii.gz, as nibabel does.
class Source {
public:
    explicit Source(detail::InputFile& file) : file_(file) {}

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
            return truncated("gzip data end at byte " + std::to_string(position_) +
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
        if (*end == detail::Inflater::End::kCutShort) return truncated("gzip data end before their trailer");
        return Status::Ok();
    }

private:
    detail::InputFile& file_;
    std::optional<detail::Inflater> gzip_;
    uint64_t position_ = 0;  // in the (inflated) data
};

// NIfTI-1 and NIfTI-2 header fields, widened to the NIfTI-2 types.
struct Header {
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

uint32_t byte_swapped(uint32_t v) { return __builtin_bswap32(v); }

template <class H>
void copy_fields(const H& h, Header& out) {
    out.datatype = h.datatype;
    for (int i = 0; i < 8; ++i) {
        out.dim[i] = h.dim[i];
        out.pixdim[i] = h.pixdim[i];
    }
    out.vox_offset = double(h.vox_offset);
    out.scl_slope = h.scl_slope;
    out.scl_inter = h.scl_inter;
    out.qform_code = h.qform_code;
    out.sform_code = h.sform_code;
    out.quatern[0] = h.quatern_b;
    out.quatern[1] = h.quatern_c;
    out.quatern[2] = h.quatern_d;
    out.qoffset[0] = h.qoffset_x;
    out.qoffset[1] = h.qoffset_y;
    out.qoffset[2] = h.qoffset_z;
    for (int c = 0; c < 4; ++c) {
        out.srow[0][c] = h.srow_x[c];
        out.srow[1][c] = h.srow_y[c];
        out.srow[2][c] = h.srow_z[c];
    }
    out.xyzt_units = h.xyzt_units;
}

Result<Header> read_header(Source& src) {
    auto too_short = [](size_t have, size_t need, const char* what) {
        return truncated("header truncated: have " + std::to_string(have) + " of the " +
                         std::to_string(need) + " bytes of a " + what + " header");
    };
    union {
        nifti_1_header n1;
        nifti_2_header n2;
        uint8_t bytes[sizeof(nifti_2_header)];
    } raw{};
    static_assert(sizeof(nifti_1_header) == 348 && sizeof(nifti_2_header) == 540);
    auto got = src.read(raw.bytes, 4);
    if (!got.ok()) return got.status();
    if (*got < 4) return too_short(*got, 348, "NIfTI");
    uint32_t sizeof_hdr;
    std::memcpy(&sizeof_hdr, raw.bytes, 4);

    Header h;
    h.swapped = sizeof_hdr == byte_swapped(348) || sizeof_hdr == byte_swapped(540);
    if (h.swapped) sizeof_hdr = byte_swapped(sizeof_hdr);
    if (sizeof_hdr != 348 && sizeof_hdr != 540) {
        return Status(ErrorCode::kBadMagic, "not a NIfTI file (sizeof_hdr is " +
                                                std::to_string(int32_t(sizeof_hdr)) +
                                                ", not 348 or 540)");
    }
    h.version = sizeof_hdr == 348 ? 1 : 2;
    const char* name = h.version == 1 ? "NIfTI-1" : "NIfTI-2";
    got = src.read(raw.bytes + 4, sizeof_hdr - 4);
    if (!got.ok()) return got.status();
    if (*got < sizeof_hdr - 4) return too_short(*got + 4, sizeof_hdr, name);

    const char* magic = h.version == 1 ? raw.n1.magic : raw.n2.magic;
    const std::string want = h.version == 1 ? "n+1" : "n+2";
    if (std::memcmp(magic, want.c_str(), 4) != 0) {
        if (std::memcmp(magic, h.version == 1 ? "ni1" : "ni2", 4) == 0) {
            return unsupported(std::string("two-file ") + name +
                               " (.hdr and .img) is not supported; only single-file .nii");
        }
        return Status(ErrorCode::kBadMagic, std::string("no ") + name + " magic \"" + want +
                                                "\"" +
                                                (h.version == 1 ? " (ANALYZE 7.5 is not supported)" : ""));
    }
    if (h.version == 2 && std::memcmp(magic + 4, "\r\n\032\n", 4) != 0) {
        return Status::Corrupt("NIfTI-2 magic is damaged after \"n+2\" (copied as text?)");
    }
    if (h.version == 1) {
        if (h.swapped) nifti_swap_as_nifti1(&raw.n1);
        copy_fields(raw.n1, h);
    } else {
        if (h.swapped) nifti_swap_as_nifti2(&raw.n2);
        copy_fields(raw.n2, h);
    }
    return h;
}

enum class Stored { kU8, kI8, kI16, kU16, kI32, kU32, kI64, kU64, kF32, kF64 };

struct StoredType {
    Stored kind;
    size_t width;
};

Result<StoredType> stored_type(int datatype) {
    switch (datatype) {
        case NIFTI_TYPE_UINT8: return StoredType{Stored::kU8, 1};
        case NIFTI_TYPE_INT8: return StoredType{Stored::kI8, 1};
        case NIFTI_TYPE_INT16: return StoredType{Stored::kI16, 2};
        case NIFTI_TYPE_UINT16: return StoredType{Stored::kU16, 2};
        case NIFTI_TYPE_INT32: return StoredType{Stored::kI32, 4};
        case NIFTI_TYPE_UINT32: return StoredType{Stored::kU32, 4};
        case NIFTI_TYPE_INT64: return StoredType{Stored::kI64, 8};
        case NIFTI_TYPE_UINT64: return StoredType{Stored::kU64, 8};
        case NIFTI_TYPE_FLOAT32: return StoredType{Stored::kF32, 4};
        case NIFTI_TYPE_FLOAT64: return StoredType{Stored::kF64, 8};
        case DT_BINARY:
        case NIFTI_TYPE_COMPLEX64:
        case NIFTI_TYPE_RGB24:
        case NIFTI_TYPE_FLOAT128:
        case NIFTI_TYPE_COMPLEX128:
        case NIFTI_TYPE_COMPLEX256:
        case NIFTI_TYPE_RGBA32:
            return unsupported(std::string("datatype ") + nifti_datatype_string(datatype) + " (" +
                               std::to_string(datatype) +
                               ") is not supported (integer and float scalars are)");
        default:
            return Status::Corrupt("unknown datatype " + std::to_string(datatype));
    }
}

// The stored type when values need no conversion.
std::optional<VoxelType> direct_type(Stored s) {
    switch (s) {
        case Stored::kU8: return VoxelType::kU8;
        case Stored::kI16: return VoxelType::kI16;
        case Stored::kU16: return VoxelType::kU16;
        case Stored::kF32: return VoxelType::kF32;
        default: return std::nullopt;
    }
}

// dim[1..3] as sizes; axes past dim[0] count as 1, axes past the third must be 1.
Status check_dims(const Header& h, uint64_t sizes[3]) {
    const int64_t ndim = h.dim[0];
    if (ndim < 1 || ndim > 7) {
        return Status::Corrupt("dim[0] is " + std::to_string(ndim) + ", not 1 to 7");
    }
    for (int i = 1; i <= ndim; ++i) {
        if (h.dim[i] < 1) {
            return Status::Corrupt("dim[" + std::to_string(i) + "] is " + std::to_string(h.dim[i]) +
                                   "; sizes must be at least 1");
        }
    }
    if (ndim >= 4 && h.dim[4] > 1) {
        return unsupported("4D image with " + std::to_string(h.dim[4]) +
                           " volumes is not supported (only one volume)");
    }
    for (int i = 5; i <= ndim; ++i) {
        if (h.dim[i] > 1) {
            return unsupported("dim[" + std::to_string(i) + "] is " + std::to_string(h.dim[i]) +
                               ": more than one value per voxel is not supported");
        }
    }
    for (int i = 0; i < 3; ++i) sizes[i] = i + 1 <= ndim ? uint64_t(h.dim[i + 1]) : 1;
    return Status::Ok();
}

// Fills the LPS geometry from the sform, else the qform, else pixdim.
Status set_geometry(const Header& h, Volume& v) {
    // RAS affine, 3 rows by 4 columns.
    double a[3][4] = {};
    const char* source = "pixdim";
    if (h.sform_code > 0) {
        source = "sform";
        std::memcpy(a, h.srow, sizeof a);
    } else if (h.qform_code > 0) {
        source = "qform";
        // niftiio's reading of the qform: qfac is the sign of pixdim[0], a pixdim that
        // is not positive counts as 1.
        const nifti_dmat44 q = nifti_quatern_to_dmat44(
            h.quatern[0], h.quatern[1], h.quatern[2], h.qoffset[0], h.qoffset[1], h.qoffset[2],
            h.pixdim[1], h.pixdim[2], h.pixdim[3], h.pixdim[0] < 0 ? -1.0 : 1.0);
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 4; ++c) a[r][c] = q.m[r][c];
    } else {
        // No placement: spacing alone, origin 0 and identity direction in our frame.
        for (int i = 0; i < 3; ++i) {
            const double d = h.pixdim[i + 1];
            a[i][i] = d > 0 && std::isfinite(d) ? d : 1;
        }
        a[0][0] = -a[0][0];  // undone by the RAS to LPS flip below
        a[1][1] = -a[1][1];
    }
    double unit = 1;  // to millimetres
    switch (h.xyzt_units & 7) {
        case NIFTI_UNITS_METER: unit = 1000; break;
        case NIFTI_UNITS_MICRON: unit = 1e-3; break;
        default: break;  // mm, or unknown: mm by convention
    }
    for (int r = 0; r < 3; ++r) {
        // RAS to LPS: x and y change sign.
        const double flip = r < 2 ? -1 : 1;
        for (int c = 0; c < 4; ++c) a[r][c] *= flip * unit;
    }
    for (int c = 0; c < 3; ++c) {
        const double len = std::sqrt(a[0][c] * a[0][c] + a[1][c] * a[1][c] + a[2][c] * a[2][c]);
        if (!std::isfinite(len) || len == 0) {
            return Status::Corrupt(std::string("the ") + source + " gives axis " + std::to_string(c) +
                                   (std::isfinite(len) ? " a zero length" : " a non-finite length"));
        }
        v.spacing[c] = len;
        for (int r = 0; r < 3; ++r) v.direction[3 * r + c] = a[r][c] / len;
    }
    for (int r = 0; r < 3; ++r) {
        if (!std::isfinite(a[r][3]))
            return Status::Corrupt(std::string("the ") + source + " origin is not finite");
        v.origin[r] = a[r][3];
    }
    return Status::Ok();
}

struct Scale {
    bool on = false;
    double slope = 1, inter = 0;
};

template <class T>
double stored_value(const uint8_t* p, size_t i) {
    T x;
    std::memcpy(&x, p + i * sizeof(T), sizeof(T));
    return double(x);
}

template <class Out>
void store(uint8_t* p, size_t i, Out x) {
    std::memcpy(p + i * sizeof(Out), &x, sizeof(Out));
}

// The volume's values from stored voxels of C type T (native order): value*slope+inter,
// kept integral where they are integral and fit, else f32.
template <class T>
Status convert(const std::vector<uint8_t>& raw, size_t count, const Scale& scale,
               std::optional<VoxelType> natural, Volume& v) {
    auto value = [&](double stored) {
        return scale.on ? stored * scale.slope + scale.inter : stored;
    };
    VoxelType out = VoxelType::kF32;
    if constexpr (std::is_integral_v<T>) {
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        bool integral = true;
        for (size_t i = 0; i < count && integral; ++i) {
            const double x = value(stored_value<T>(raw.data(), i));
            integral = std::isfinite(x) && x == std::floor(x);
            lo = std::min(lo, x);
            hi = std::max(hi, x);
        }
        auto fits = [&](VoxelType t) {
            switch (t) {
                case VoxelType::kU8: return lo >= 0 && hi <= 255;
                case VoxelType::kI16: return lo >= -32768 && hi <= 32767;
                case VoxelType::kU16: return lo >= 0 && hi <= 65535;
                case VoxelType::kF32: return true;
            }
            return false;
        };
        if (integral) {
            if (natural && fits(*natural)) {
                out = *natural;
            } else if (fits(VoxelType::kI16)) {
                out = VoxelType::kI16;
            } else if (fits(VoxelType::kU16)) {
                out = VoxelType::kU16;
            }
        }
    }
    v.type = out;
    WVOL_RETURN_IF_ERROR(detail::allocate(v.data, count * voxel_size(out)));
    uint8_t* p = v.data.data();
    for (size_t i = 0; i < count; ++i) {
        const double stored = stored_value<T>(raw.data(), i);
        const double x = value(stored);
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

Status convert_stored(Stored kind, const std::vector<uint8_t>& raw, size_t count,
                      const Scale& scale, Volume& v) {
    const auto natural = direct_type(kind);
    switch (kind) {
        case Stored::kU8: return convert<uint8_t>(raw, count, scale, natural, v);
        case Stored::kI8: return convert<int8_t>(raw, count, scale, natural, v);
        case Stored::kI16: return convert<int16_t>(raw, count, scale, natural, v);
        case Stored::kU16: return convert<uint16_t>(raw, count, scale, natural, v);
        case Stored::kI32: return convert<int32_t>(raw, count, scale, natural, v);
        case Stored::kU32: return convert<uint32_t>(raw, count, scale, natural, v);
        case Stored::kI64: return convert<int64_t>(raw, count, scale, natural, v);
        case Stored::kU64: return convert<uint64_t>(raw, count, scale, natural, v);
        case Stored::kF32: return convert<float>(raw, count, scale, natural, v);
        case Stored::kF64: return convert<double>(raw, count, scale, natural, v);
    }
    return Status(ErrorCode::kInvalidArgument, "unknown stored type");
}

// vox_offset as a byte offset. 0 in a single file is an old writers' slip that niftiio
// and nibabel read as "right after the header and its 4-byte extender".
Result<uint64_t> voxel_offset(const Header& h) {
    const uint64_t header_bytes = h.version == 1 ? 348 : 540;
    if (!std::isfinite(h.vox_offset) || h.vox_offset < 0 || h.vox_offset != std::floor(h.vox_offset) ||
        h.vox_offset >= 0x1p53) {
        return Status::Corrupt("vox_offset " + number(h.vox_offset) + " is not a byte offset");
    }
    uint64_t vox_offset = uint64_t(h.vox_offset);
    if (vox_offset == 0) vox_offset = header_bytes + 4;
    if (vox_offset < header_bytes) {
        return Status::Corrupt("vox_offset " + std::to_string(vox_offset) + " lies inside the " +
                               std::to_string(header_bytes) + "-byte header");
    }
    return vox_offset;
}

// Sizes checked against the file before anything as large as the volume is allocated:
// `extensions` bytes lie between the header and the voxels at vox_offset.
Status check_file_size(uint64_t file_size, bool gzip, uint64_t extensions, uint64_t vox_offset,
                       uint64_t stored_bytes) {
    if (gzip) {
        if (extensions > kMaxExtensionBytes) {
            return Status(ErrorCode::kTooLarge, "vox_offset " + std::to_string(vox_offset) +
                                                    " leaves more than 1 GiB of header extensions");
        }
        if (stored_bytes / kMaxInflateRatio > file_size) {
            return truncated("gzip data of " + std::to_string(file_size) + " bytes cannot hold the " +
                             std::to_string(stored_bytes) + " bytes of voxels the header declares");
        }
    } else if (file_size < vox_offset || file_size - vox_offset < stored_bytes) {
        const uint64_t have = file_size > vox_offset ? file_size - vox_offset : 0;
        return truncated("data truncated: have " + std::to_string(have) + " bytes after vox_offset " +
                         std::to_string(vox_offset) + ", need " + std::to_string(stored_bytes));
    }
    return Status::Ok();
}

}  // namespace

Result<Volume> read_nifti(const std::string& path, const ReadLimits& limits) {
    detail::InputFile file;
    WVOL_RETURN_IF_ERROR(file.open(path));
    if (!file.regular()) return unsupported("NIfTI input must be a regular file");
    Source src(file);
    WVOL_RETURN_IF_ERROR(src.open());
    auto header = read_header(src);
    if (!header.ok()) return header.status();
    const Header& h = *header;

    auto stored = stored_type(h.datatype);
    if (!stored.ok()) return stored.status();
    uint64_t sizes[3];
    WVOL_RETURN_IF_ERROR(check_dims(h, sizes));
    // Limits first, as the widest type the volume can get.
    auto checked = detail::checked_volume_bytes(sizes, VoxelType::kF32, limits);
    if (!checked.ok()) return checked.status();
    const size_t count = size_t(sizes[0] * sizes[1] * sizes[2]);
    uint64_t stored_bytes = 0;
    if (__builtin_mul_overflow(uint64_t(count), uint64_t(stored->width), &stored_bytes) ||
        stored_bytes > SIZE_MAX) {
        return Status(ErrorCode::kTooLarge, "volume of " + std::to_string(count) +
                                                " voxels overflows memory size");
    }

    auto vox_offset = voxel_offset(h);
    if (!vox_offset.ok()) return vox_offset.status();
    const uint64_t header_bytes = h.version == 1 ? 348 : 540;

    Scale scale;
    if (h.scl_slope != 0 && std::isfinite(h.scl_slope)) {
        if (!std::isfinite(h.scl_inter)) {
            return Status::Corrupt("scl_slope is set but scl_inter " + number(h.scl_inter) +
                                   " is not finite");
        }
        scale.on = !(h.scl_slope == 1 && h.scl_inter == 0);
        scale.slope = h.scl_slope;
        scale.inter = h.scl_inter;
    }

    Volume v;
    v.dims = Dims{uint32_t(sizes[0]), uint32_t(sizes[1]), uint32_t(sizes[2])};
    WVOL_RETURN_IF_ERROR(set_geometry(h, v));

    WVOL_RETURN_IF_ERROR(
        check_file_size(file.size(), src.gzip(), *vox_offset - header_bytes, *vox_offset, stored_bytes));
    WVOL_RETURN_IF_ERROR(src.skip_to(*vox_offset));

    const auto direct = direct_type(stored->kind);
    const bool in_place = direct && !scale.on;
    std::vector<uint8_t> raw;
    std::vector<uint8_t>& buffer = in_place ? v.data : raw;
    WVOL_RETURN_IF_ERROR(detail::allocate(buffer, size_t(stored_bytes)));
    auto got = src.read(buffer.data(), buffer.size());
    if (!got.ok()) return got.status();
    if (*got < stored_bytes) {
        return truncated("data truncated: have " + std::to_string(*got) + " bytes after vox_offset " +
                         std::to_string(*vox_offset) + ", need " + std::to_string(stored_bytes));
    }
    WVOL_RETURN_IF_ERROR(src.check_end());
    // A header in the other byte order from the host's means data in that order too.
    if (h.swapped) detail::swap_bytes(buffer.data(), count, stored->width);

    if (in_place) {
        v.type = *direct;
        return v;
    }
    WVOL_RETURN_IF_ERROR(convert_stored(stored->kind, raw, count, scale, v));
    return v;
}

}  // namespace wvol::io
