// NIfTI-1 writing (.nii, .nii.gz): the volume's LPS geometry as a RAS sform and qform.
#include <nifti2_io.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <new>
#include <string>
#include <vector>

#include "endian.h"
#include "wvol/volume_io.h"

namespace wvol::io::detail {
namespace {

std::string number(double d) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", d);
    return buf;
}

// Sizes, type and units; the geometry comes after (set_geometry).
Result<nifti_1_header> header_fields(const VolumeView& volume) {
    const uint32_t sizes[3] = {volume.dims.x, volume.dims.y, volume.dims.z};
    for (int i = 0; i < 3; ++i) {
        if (sizes[i] > 32767) {
            return unsupported("NIfTI-1 holds at most 32767 voxels per axis; axis " + std::to_string(i) +
                               " has " + std::to_string(sizes[i]));
        }
    }
    nifti_1_header h{};
    h.sizeof_hdr = 348;
    h.dim[0] = 3;
    for (int i = 0; i < 3; ++i) h.dim[i + 1] = int16_t(sizes[i]);
    for (int i = 4; i < 8; ++i) h.dim[i] = 1;
    // clang-format off
    switch (volume.type) {
        case VoxelType::kU8: h.datatype = NIFTI_TYPE_UINT8; break;
        case VoxelType::kI16: h.datatype = NIFTI_TYPE_INT16; break;
        case VoxelType::kU16: h.datatype = NIFTI_TYPE_UINT16; break;
        case VoxelType::kF32: h.datatype = NIFTI_TYPE_FLOAT32; break;
    }
    // clang-format on
    h.bitpix = int16_t(8 * voxel_size(volume.type));
    h.vox_offset = 352;
    h.xyzt_units = NIFTI_UNITS_MM;
    std::memcpy(h.magic, "n+1", 4);
    std::strncpy(h.descrip, "wvol", sizeof h.descrip - 1);
    return h;
}

Status set_geometry(const VolumeView& volume, nifti_1_header& h) {
    // Our LPS geometry as a RAS affine: x and y rows change sign.
    nifti_dmat44 a{};
    for (int r = 0; r < 3; ++r) {
        const double flip = r < 2 ? -1 : 1;
        for (int c = 0; c < 3; ++c) a.m[r][c] = flip * volume.direction[3 * r + c] * volume.spacing[c];
        a.m[r][3] = flip * volume.origin[r];
    }
    a.m[3][3] = 1;
    constexpr double kFloatMax = std::numeric_limits<float>::max();
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 4; ++c) {
            const double x = c < 3 ? volume.spacing[c] : a.m[r][c];
            if (std::fabs(a.m[r][c]) > kFloatMax || x > kFloatMax) {
                return unsupported("geometry value " + number(std::max(std::fabs(a.m[r][c]), x)) +
                                   " is beyond the float32 range of NIfTI-1");
            }
        }
    }
    // Code 1, scanner coordinates: our geometry is the DICOM patient frame of the
    // scanner, and 1 is what ITK and dcm2niix write for it (2, "aligned", would claim a
    // registration to another image).
    h.sform_code = NIFTI_XFORM_SCANNER_ANAT;
    for (int c = 0; c < 4; ++c) {
        h.srow_x[c] = float(a.m[0][c]);
        h.srow_y[c] = float(a.m[1][c]);
        h.srow_z[c] = float(a.m[2][c]);
    }
    // The qform is the sform's nearest rotation (exact when the axes are orthogonal).
    double qb, qc, qd, qx, qy, qz, dx, dy, dz, qfac;
    nifti_dmat44_to_quatern(a, &qb, &qc, &qd, &qx, &qy, &qz, &dx, &dy, &dz, &qfac);
    h.qform_code = NIFTI_XFORM_SCANNER_ANAT;
    h.quatern_b = float(qb);
    h.quatern_c = float(qc);
    h.quatern_d = float(qd);
    h.qoffset_x = float(qx);
    h.qoffset_y = float(qy);
    h.qoffset_z = float(qz);
    h.pixdim[0] = float(qfac);
    for (int i = 0; i < 3; ++i) h.pixdim[i + 1] = float(volume.spacing[i]);
    return Status::Ok();
}

// The header bytes, then the voxels, through one gzip member.
Status write_gzip(AtomicFile& out, const std::vector<uint8_t>& head, const VolumeView& volume) {
    z_stream zs{};
    if (deflateInit2(&zs, Z_DEFAULT_COMPRESSION, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK) {
        return Status(ErrorCode::kOutOfMemory, "cannot start gzip compression");
    }
    struct End {
        z_stream* zs;
        ~End() { deflateEnd(zs); }
    } end{&zs};
    std::vector<uint8_t> chunk;
    try {
        chunk.resize(size_t(1) << 20);
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "cannot allocate a gzip buffer");
    }
    auto feed = [&](const void* bytes, size_t n, bool last) -> Status {
        auto* p = static_cast<const uint8_t*>(bytes);
        do {
            const size_t step = std::min<size_t>(n, size_t(1) << 30);
            zs.next_in = const_cast<Bytef*>(p);
            zs.avail_in = uInt(step);
            p += step;
            n -= step;
            const int flush = last && n == 0 ? Z_FINISH : Z_NO_FLUSH;
            int rc;
            do {
                zs.next_out = chunk.data();
                zs.avail_out = uInt(chunk.size());
                rc = deflate(&zs, flush);
                if (rc == Z_STREAM_ERROR) return Status(ErrorCode::kIo, "gzip compression failed");
                WVOL_RETURN_IF_ERROR(out.write(chunk.data(), chunk.size() - zs.avail_out));
            } while (zs.avail_out == 0 || (flush == Z_FINISH && rc != Z_STREAM_END));
        } while (n > 0);
        return Status::Ok();
    };
    WVOL_RETURN_IF_ERROR(feed(head.data(), head.size(), false));
    return feed(volume.data, volume.bytes(), true);
}

}  // namespace

Status write_nifti(const std::string& path, const VolumeView& volume, const WriteOptions& options) {
    auto h = header_fields(volume);
    if (!h.ok()) return h.status();
    WVOL_RETURN_IF_ERROR(set_geometry(volume, *h));
    // Header, a zero extender (no extensions), then the voxels in host order, which the
    // header's own byte order announces.
    std::vector<uint8_t> head(352, 0);
    std::memcpy(head.data(), &*h, sizeof(nifti_1_header));

    const bool gzip = path.size() >= 3 && (path[path.size() - 2] | 0x20) == 'g' &&
                      (path[path.size() - 1] | 0x20) == 'z' && path[path.size() - 3] == '.';
    AtomicFile out;
    WVOL_RETURN_IF_ERROR(out.open(path, options));
    if (gzip) {
        WVOL_RETURN_IF_ERROR(write_gzip(out, head, volume));
    } else {
        WVOL_RETURN_IF_ERROR(out.write(head.data(), head.size()));
        WVOL_RETURN_IF_ERROR(out.write(volume.data, volume.bytes()));
    }
    return out.commit();
}

}  // namespace wvol::io::detail
