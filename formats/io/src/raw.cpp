// Headerless raw volumes, and choosing a reader or writer by file extension.
#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "endian.h"
#include "voxel_data.h"
#include "wvol/volume_io.h"

namespace wvol::io {
namespace {

std::string dims_text(const Dims& d) {
    return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z);
}

// The bytes a volume of v's dims and type holds (its data not looked at).
Result<size_t> checked_shape_bytes(const VolumeView& v) {
    if (v.dims.x == 0 || v.dims.y == 0 || v.dims.z == 0) {
        return Status(ErrorCode::kInvalidArgument,
                      "volume dims must be at least 1 (got " + dims_text(v.dims) + ")");
    }
    const uint64_t sizes[3] = {v.dims.x, v.dims.y, v.dims.z};
    ReadLimits unlimited;
    unlimited.max_voxels = UINT64_MAX;
    auto bytes = detail::checked_volume_bytes(sizes, v.type, unlimited);
    if (!bytes.ok()) return Status(ErrorCode::kInvalidArgument, bytes.status().message());
    return bytes;
}

Result<size_t> checked_view_bytes(const VolumeView& v) {
    auto bytes = checked_shape_bytes(v);
    if (bytes.ok() && v.data == nullptr) return Status(ErrorCode::kInvalidArgument, "volume has no data");
    return bytes;
}

}  // namespace

namespace detail {

// Lower-case extension with its dot ("" if none), from the last path component only.
// ".nii.gz" counts as one extension.
std::string extension(const std::string& path) {
    const size_t slash = path.rfind('/');
    const size_t base = slash == std::string::npos ? 0 : slash + 1;
    const size_t dot = path.rfind('.');
    if (dot == std::string::npos || dot < base || dot == base) return "";
    std::string ext = path.substr(dot);
    for (char& c : ext) c = (c >= 'A' && c <= 'Z') ? char(c - 'A' + 'a') : c;
    if (ext == ".gz" && dot >= base + 5) {
        std::string inner = path.substr(dot - 4, 4);
        for (char& c : inner) c = (c >= 'A' && c <= 'Z') ? char(c - 'A' + 'a') : c;
        if (inner == ".nii") return ".nii.gz";
    }
    return ext;
}

bool is_directory(const std::string& path) {
    struct stat st;
    return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}
Status check_geometry(const VolumeView& v) {
    for (double s : v.spacing)
        if (!std::isfinite(s) || s <= 0)
            return Status(ErrorCode::kInvalidArgument, "spacings must be finite and positive");
    for (double o : v.origin)
        if (!std::isfinite(o)) return Status(ErrorCode::kInvalidArgument, "origin must be finite");
    for (double d : v.direction)
        if (!std::isfinite(d)) return Status(ErrorCode::kInvalidArgument, "direction must be finite");
    return Status::Ok();
}
}  // namespace detail

Result<Volume> read_raw(const std::string& path, const RawLayout& layout,
                        const ReadLimits& limits) {
    const Dims& d = layout.dims;
    if (d.x == 0 || d.y == 0 || d.z == 0) {
        return Status(ErrorCode::kInvalidArgument,
                      "raw dims must be at least 1 (got " + dims_text(d) + ")");
    }
    const uint64_t sizes[3] = {d.x, d.y, d.z};
    auto bytes = detail::checked_volume_bytes(sizes, layout.type, limits);
    if (!bytes.ok()) return bytes.status();

    detail::InputFile file;
    WVOL_RETURN_IF_ERROR(file.open(path));
    auto mismatch = [&](uint64_t have) {
        return Status::Corrupt("file has " + std::to_string(have) + " bytes, " + dims_text(d) + " " +
                               voxel_type_name(layout.type) + " needs " + std::to_string(*bytes));
    };
    // Without a header the size is the only check that dims and type are right.
    if (file.regular() && file.size() != *bytes) return mismatch(file.size());

    Volume v;
    v.type = layout.type;
    v.dims = d;
    WVOL_RETURN_IF_ERROR(detail::allocate(v.data, *bytes));
    auto got = file.read_at(0, v.data.data(), *bytes);
    if (!got.ok()) return got.status();
    if (*got != *bytes) return mismatch(*got);
    if (!file.regular()) {
        uint8_t extra;
        auto more = file.read_at(*bytes, &extra, 1);
        if (!more.ok()) return more.status();
        if (*more != 0)
            return Status::Corrupt("input has more bytes than " + dims_text(d) + " " +
                                   voxel_type_name(layout.type) + " needs (" + std::to_string(*bytes) + ")");
    }
    if (layout.big_endian != detail::kHostBigEndian) {
        detail::swap_bytes(v.data.data(), *bytes / voxel_size(v.type), voxel_size(v.type));
    }
    return v;
}

Result<Volume> read_volume(const std::string& path, const std::optional<RawLayout>& raw,
                           const ReadLimits& limits) {
    const std::string ext = detail::extension(path);
    if (ext == ".nrrd" || ext == ".nhdr") return read_nrrd(path, limits);
    if (ext == ".mha" || ext == ".mhd") return read_metaimage(path, limits);
    if (ext == ".nii" || ext == ".nii.gz") return read_nifti(path, limits);
    if (detail::is_directory(path) || (!raw && is_dicom_file(path))) return read_dicom_series(path, {}, limits);
    if (!raw) return Status(ErrorCode::kInvalidArgument, "raw input needs --dims and --type");
    return read_raw(path, *raw, limits);
}

namespace detail {

Status write_slices(AtomicFile& file, const VolumeView& shape, const SliceFill& fill, bool little_endian) {
    const size_t width = voxel_size(shape.type);
    const uint64_t slice = uint64_t(shape.dims.x) * shape.dims.y;
    std::vector<uint8_t> buf;
    try {
        buf.resize(size_t(std::min<uint64_t>(shape.dims.z, 16) * slice * width));
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "cannot allocate a slab of 16 slices");
    }
    for (uint32_t z0 = 0; z0 < shape.dims.z; z0 += 16) {
        const uint32_t nz = std::min<uint32_t>(16, shape.dims.z - z0);
        const size_t n = size_t(nz * slice * width);
        WVOL_RETURN_IF_ERROR(fill(z0, nz, buf.data()));
        if (little_endian && kHostBigEndian && width > 1) swap_bytes(buf.data(), n / width, width);
        WVOL_RETURN_IF_ERROR(file.write(buf.data(), n));
    }
    return Status::Ok();
}

}  // namespace detail

Status write_volume_slices(const std::string& path, const VolumeView& shape, const SliceFill& fill,
                           const WriteOptions& options) {
    const std::string ext = detail::extension(path);
    if (ext == ".nii" || ext == ".nii.gz")
        return Status(ErrorCode::kUnsupported, "NIfTI output is written whole, not slab by slab");
    if (ext != ".raw" && ext != ".nrrd" && ext != ".nhdr" && ext != ".mha" && ext != ".mhd") {
        return Status(ErrorCode::kInvalidArgument,
                      "unknown output extension \"" + ext +
                          "\" (use .nrrd, .nhdr, .mha, .mhd, .nii, .nii.gz or .raw)");
    }
    auto bytes = checked_shape_bytes(shape);
    if (!bytes.ok()) return bytes.status();
    if (ext != ".raw") WVOL_RETURN_IF_ERROR(detail::check_geometry(shape));
    if (ext == ".mha" || ext == ".mhd") return detail::write_metaimage(path, shape, fill, options);
    if (ext == ".raw" || ext == ".nrrd") {
        AtomicFile file;
        WVOL_RETURN_IF_ERROR(file.open(path, options));
        if (ext == ".nrrd") {
            const std::string header = detail::nrrd_header(shape, "");
            WVOL_RETURN_IF_ERROR(file.write(header.data(), header.size()));
        }
        WVOL_RETURN_IF_ERROR(detail::write_slices(file, shape, fill, true));
        return file.commit();
    }
    // .nhdr: the data go to <stem>.raw beside the header.
    const std::string data_path = path.substr(0, path.size() - ext.size()) + ".raw";
    const size_t slash = data_path.rfind('/');
    const std::string data_name =
        slash == std::string::npos ? data_path : data_path.substr(slash + 1);
    return detail::write_detached(path, detail::nrrd_header(shape, data_name), data_path, data_name, options,
                                  [&](AtomicFile& data) { return detail::write_slices(data, shape, fill, true); });
}

Status write_volume(const std::string& path, const VolumeView& volume,
                    const WriteOptions& options) {
    const std::string ext = detail::extension(path);
    auto bytes = checked_view_bytes(volume);
    if (!bytes.ok()) return bytes.status();
    if (ext == ".nii" || ext == ".nii.gz") {
        WVOL_RETURN_IF_ERROR(detail::check_geometry(volume));
        return detail::write_nifti(path, volume, options);
    }
    const size_t slice = size_t(volume.dims.x) * volume.dims.y * voxel_size(volume.type);
    const auto* data = static_cast<const uint8_t*>(volume.data);
    return write_volume_slices(
        path, volume,
        [&](uint32_t z0, uint32_t nz, void* out) {
            std::memcpy(out, data + size_t(z0) * slice, size_t(nz) * slice);
            return Status::Ok();
        },
        options);
}

}  // namespace wvol::io
