// Headerless raw volumes, and choosing a reader or writer by file extension.
#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "endian.h"
#include "voxel_data.h"
#include "wvol/volume_io.h"

namespace wvol::io {
namespace {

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

std::string dims_text(const Dims& d) {
    return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z);
}

// Voxels go out little-endian whatever the host order is.
Status write_voxels(AtomicFile& file, const VolumeView& v, size_t bytes) {
    const size_t width = voxel_size(v.type);
    if (!detail::kHostBigEndian || width == 1) return file.write(v.data, bytes);
    std::vector<uint8_t> chunk;
    try {
        chunk.resize(std::min<size_t>(bytes, size_t(1) << 20));
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "cannot allocate a write buffer");
    }
    const auto* p = static_cast<const uint8_t*>(v.data);
    for (size_t done = 0; done < bytes;) {
        const size_t n = std::min(chunk.size(), bytes - done);
        std::copy(p + done, p + done + n, chunk.data());
        detail::swap_bytes(chunk.data(), n / width, width);
        WVOL_RETURN_IF_ERROR(file.write(chunk.data(), n));
        done += n;
    }
    return Status::Ok();
}

Result<size_t> checked_view_bytes(const VolumeView& v) {
    if (v.dims.x == 0 || v.dims.y == 0 || v.dims.z == 0) {
        return Status(ErrorCode::kInvalidArgument,
                      "volume dims must be at least 1 (got " + dims_text(v.dims) + ")");
    }
    const uint64_t sizes[3] = {v.dims.x, v.dims.y, v.dims.z};
    ReadLimits unlimited;
    unlimited.max_voxels = UINT64_MAX;
    auto bytes = detail::checked_volume_bytes(sizes, v.type, unlimited);
    if (!bytes.ok()) return Status(ErrorCode::kInvalidArgument, bytes.status().message());
    if (v.data == nullptr) return Status(ErrorCode::kInvalidArgument, "volume has no data");
    return bytes;
}

}  // namespace

namespace detail {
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
    const std::string ext = extension(path);
    if (ext == ".nrrd" || ext == ".nhdr") return read_nrrd(path, limits);
    if (ext == ".mha" || ext == ".mhd") return read_metaimage(path, limits);
    if (ext == ".nii" || ext == ".nii.gz") return read_nifti(path, limits);
    if (is_directory(path) || (!raw && is_dicom_file(path))) return read_dicom_series(path, {}, limits);
    if (!raw) return Status(ErrorCode::kInvalidArgument, "raw input needs --dims and --type");
    return read_raw(path, *raw, limits);
}

Status write_volume(const std::string& path, const VolumeView& volume,
                    const WriteOptions& options) {
    const std::string ext = extension(path);
    if (ext != ".raw" && ext != ".nrrd" && ext != ".nhdr" && ext != ".mha" && ext != ".mhd" &&
        ext != ".nii" && ext != ".nii.gz") {
        return Status(ErrorCode::kInvalidArgument,
                      "unknown output extension \"" + ext +
                          "\" (use .nrrd, .nhdr, .mha, .mhd, .nii, .nii.gz or .raw)");
    }
    auto bytes = checked_view_bytes(volume);
    if (!bytes.ok()) return bytes.status();
    if (ext != ".raw") WVOL_RETURN_IF_ERROR(detail::check_geometry(volume));
    if (ext == ".mha" || ext == ".mhd") return detail::write_metaimage(path, volume, options);
    if (ext == ".nii" || ext == ".nii.gz") return detail::write_nifti(path, volume, options);

    if (ext == ".raw") {
        AtomicFile file;
        WVOL_RETURN_IF_ERROR(file.open(path, options));
        WVOL_RETURN_IF_ERROR(write_voxels(file, volume, *bytes));
        return file.commit();
    }

    if (ext == ".nrrd") {
        const std::string header = detail::nrrd_header(volume, "");
        AtomicFile file;
        WVOL_RETURN_IF_ERROR(file.open(path, options));
        WVOL_RETURN_IF_ERROR(file.write(header.data(), header.size()));
        WVOL_RETURN_IF_ERROR(write_voxels(file, volume, *bytes));
        return file.commit();
    }

    // .nhdr: the data go to <stem>.raw beside the header.
    const std::string data_path = path.substr(0, path.size() - ext.size()) + ".raw";
    const size_t slash = data_path.rfind('/');
    const std::string data_name =
        slash == std::string::npos ? data_path : data_path.substr(slash + 1);
    return detail::write_detached(path, detail::nrrd_header(volume, data_name), data_path, data_name, options,
                                  [&](AtomicFile& data) { return write_voxels(data, volume, *bytes); });
}

}  // namespace wvol::io
