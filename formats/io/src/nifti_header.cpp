// The NIfTI header (nifti_header.h). niftiio supplies the header structs, their byte
// swapping and the quaternion maths. Its file readers are not used: asked for "a.nii" they
// open "a.nii.gz" or "a.hdr" + "a.img" when that is what exists, they allocate what the
// header declares (extensions, data) before a caller could check it, and they report
// failures only as text on stderr.
#include "nifti_header.h"

#include <nifti2_io.h>

#include <cmath>
#include <cstring>
#include <string>

namespace wvol::io::detail {
namespace {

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

uint32_t byte_swapped(uint32_t v) { return __builtin_bswap32(v); }

template <class H>
void copy_fields(const H& h, NiftiHeader& out) {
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

Result<NiftiHeader> read_nifti_header(NiftiSource& src) {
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

    NiftiHeader h;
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

Result<NiftiStoredType> nifti_stored_type(int datatype) {
    switch (datatype) {
        case NIFTI_TYPE_UINT8: return NiftiStoredType{NiftiStored::kU8, 1};
        case NIFTI_TYPE_INT8: return NiftiStoredType{NiftiStored::kI8, 1};
        case NIFTI_TYPE_INT16: return NiftiStoredType{NiftiStored::kI16, 2};
        case NIFTI_TYPE_UINT16: return NiftiStoredType{NiftiStored::kU16, 2};
        case NIFTI_TYPE_INT32: return NiftiStoredType{NiftiStored::kI32, 4};
        case NIFTI_TYPE_UINT32: return NiftiStoredType{NiftiStored::kU32, 4};
        case NIFTI_TYPE_INT64: return NiftiStoredType{NiftiStored::kI64, 8};
        case NIFTI_TYPE_UINT64: return NiftiStoredType{NiftiStored::kU64, 8};
        case NIFTI_TYPE_FLOAT32: return NiftiStoredType{NiftiStored::kF32, 4};
        case NIFTI_TYPE_FLOAT64: return NiftiStoredType{NiftiStored::kF64, 8};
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

// dim[1..3] as sizes; axes past dim[0] count as 1, axes past the third must be 1.
Status nifti_check_dims(const NiftiHeader& h, uint64_t sizes[3]) {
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
Status nifti_set_geometry(const NiftiHeader& h, Volume& v) {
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

// vox_offset as a byte offset. 0 in a single file is an old writers' slip that niftiio
// and nibabel read as "right after the header and its 4-byte extender".
Result<uint64_t> nifti_voxel_offset(const NiftiHeader& h) {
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
Status nifti_check_file_size(uint64_t file_size, bool gzip, uint64_t extensions, uint64_t vox_offset,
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

// The stored type when values need no conversion.
std::optional<VoxelType> nifti_direct_type(NiftiStored s) {
    switch (s) {
        case NiftiStored::kU8: return VoxelType::kU8;
        case NiftiStored::kI16: return VoxelType::kI16;
        case NiftiStored::kU16: return VoxelType::kU16;
        case NiftiStored::kF32: return VoxelType::kF32;
        default: return std::nullopt;
    }
}

Status nifti_truncated(std::string message) { return truncated(std::move(message)); }

Result<NiftiLayout> read_nifti_layout(InputFile& file, NiftiSource& src, const ReadLimits& limits) {
    auto header = read_nifti_header(src);
    if (!header.ok()) return header.status();
    NiftiLayout out;
    out.h = *header;
    const NiftiHeader& h = out.h;
    auto stored = nifti_stored_type(h.datatype);
    if (!stored.ok()) return stored.status();
    out.stored = *stored;
    uint64_t sizes[3];
    WVOL_RETURN_IF_ERROR(nifti_check_dims(h, sizes));
    // Limits first, as the widest type the volume can get.
    auto checked = checked_volume_bytes(sizes, VoxelType::kF32, limits);
    if (!checked.ok()) return checked.status();
    out.count = sizes[0] * sizes[1] * sizes[2];
    if (__builtin_mul_overflow(out.count, uint64_t(stored->width), &out.stored_bytes) ||
        out.stored_bytes > SIZE_MAX) {
        return Status(ErrorCode::kTooLarge, "volume of " + std::to_string(out.count) +
                                                " voxels overflows memory size");
    }
    auto vox_offset = nifti_voxel_offset(h);
    if (!vox_offset.ok()) return vox_offset.status();
    out.vox_offset = *vox_offset;
    const uint64_t header_bytes = h.version == 1 ? 348 : 540;
    if (h.scl_slope != 0 && std::isfinite(h.scl_slope)) {
        if (!std::isfinite(h.scl_inter)) {
            return Status::Corrupt("scl_slope is set but scl_inter " + number(h.scl_inter) +
                                   " is not finite");
        }
        out.scale.on = !(h.scl_slope == 1 && h.scl_inter == 0);
        out.scale.slope = h.scl_slope;
        out.scale.inter = h.scl_inter;
    }
    out.shape.dims = Dims{uint32_t(sizes[0]), uint32_t(sizes[1]), uint32_t(sizes[2])};
    WVOL_RETURN_IF_ERROR(nifti_set_geometry(h, out.shape));
    WVOL_RETURN_IF_ERROR(nifti_check_file_size(file.size(), src.gzip(), out.vox_offset - header_bytes,
                                               out.vox_offset, out.stored_bytes));
    WVOL_RETURN_IF_ERROR(src.skip_to(out.vox_offset));
    const auto direct = nifti_direct_type(stored->kind);
    if (direct && !out.scale.on) out.in_place = direct;
    return out;
}

}  // namespace wvol::io::detail
