// VolumeStream (volume_io.h): raw, NRRD, MetaImage, NIfTI and DICOM voxels read a slab of
// slices at a time.
#include <algorithm>
#include <memory>
#include <optional>

#include "endian.h"
#include "inflate.h"
#include "voxel_data.h"
#include "wvol/volume_io.h"

namespace wvol::io {

struct VolumeStream::Impl {
    Volume shape;
    detail::VolumeLayout layout;
    detail::StreamSource src;
    std::unique_ptr<detail::Inflater> gzip;  // the pass under way (gzip or zlib)
    std::unique_ptr<detail::SlabSource> slabs;  // NIfTI and DICOM: read their slabs themselves
    std::optional<DicomReport> dicom;
    uint32_t next_z = 0;

    uint64_t slice_bytes() const { return uint64_t(shape.dims.x) * shape.dims.y * voxel_size(shape.type); }

    // Compressed: inflates on from the last read; a read before it starts from the top
    // again, one past it skips what lies between.
    Status inflate(uint32_t z0, uint8_t* out, uint64_t n) {
        if (!gzip || z0 < next_z) {
            gzip = std::make_unique<detail::Inflater>(*src.voxels.file, src.offset, src.inflate);
            WVOL_RETURN_IF_ERROR(gzip->start());
            auto skipped = gzip->skip(src.skip);
            if (!skipped.ok()) return skipped.status();
            if (*skipped < src.skip) return short_data(0);
            next_z = 0;
        }
        if (z0 > next_z) {
            const uint64_t gap = uint64_t(z0 - next_z) * slice_bytes();
            auto skipped = gzip->skip(gap);
            if (!skipped.ok()) return skipped.status();
            if (*skipped < gap) return short_data(next_z * slice_bytes() + *skipped);
        }
        auto got = gzip->read(out, n);
        if (!got.ok()) return got.status();
        if (*got < n) return short_data(z0 * slice_bytes() + *got);
        return Status::Ok();
    }
    Status short_data(uint64_t have) const {
        return Status(ErrorCode::kTruncated, src.voxels.what + " decompresses to " + std::to_string(have) +
                                                 " bytes, the header needs " + std::to_string(layout.bytes));
    }
};

VolumeStream::VolumeStream(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
VolumeStream::~VolumeStream() = default;

const Volume& VolumeStream::shape() const { return impl_->shape; }

const DicomReport* VolumeStream::dicom_report() const { return impl_->dicom ? &*impl_->dicom : nullptr; }

Result<std::unique_ptr<VolumeStream>> VolumeStream::open(const std::string& path,
                                                         const std::optional<RawLayout>& raw,
                                                         const ReadLimits& limits, const DicomOptions& dicom_options) {
    auto impl = std::make_unique<Impl>();
    // read_volume's choice of format: by extension, else a directory or a DICOM file.
    const std::string ext = detail::extension(path);
    auto from_slabs = [&](Result<std::unique_ptr<detail::SlabSource>> slabs) -> Result<std::unique_ptr<VolumeStream>> {
        if (!slabs.ok()) return slabs.status();
        impl->slabs = std::move(slabs).value();
        return std::unique_ptr<VolumeStream>(new VolumeStream(std::move(impl)));
    };
    const bool named = ext == ".nrrd" || ext == ".nhdr" || ext == ".mha" || ext == ".mhd";
    if (!raw && (ext == ".nii" || ext == ".nii.gz")) return from_slabs(detail::open_nifti_stream(path, limits, impl->shape));
    if (!raw && !named && (detail::is_directory(path) || is_dicom_file(path))) {
        impl->dicom.emplace();
        return from_slabs(detail::open_dicom_stream(path, dicom_options, limits, impl->shape, *impl->dicom));
    }
    if (!raw && (ext == ".nrrd" || ext == ".nhdr")) {
        WVOL_RETURN_IF_ERROR(detail::open_nrrd_stream(path, limits, impl->layout, impl->src));
    } else if (!raw && (ext == ".mha" || ext == ".mhd")) {
        WVOL_RETURN_IF_ERROR(detail::open_metaimage_stream(path, limits, impl->layout, impl->src));
    } else if (raw) {
        const RawLayout& r = *raw;
        if (!voxel_size(r.type)) return Status(ErrorCode::kUnsupported, "unsupported voxel type");
        if (r.dims.x < 1 || r.dims.y < 1 || r.dims.z < 1) return Status(ErrorCode::kInvalidArgument, "dimensions must be at least 1");
        if (r.dims.count() > limits.max_voxels)
            return Status(ErrorCode::kTooLarge, std::to_string(r.dims.count()) + " voxels exceed the limit of " +
                                                    std::to_string(limits.max_voxels));
        WVOL_RETURN_IF_ERROR(impl->src.header_file.open(path));
        impl->src.voxels.file = &impl->src.header_file;
        impl->src.voxels.what = "raw data";
        impl->layout.type = r.type;
        impl->layout.sizes[0] = r.dims.x, impl->layout.sizes[1] = r.dims.y, impl->layout.sizes[2] = r.dims.z;
        impl->layout.bytes = size_t(r.dims.count() * voxel_size(r.type));
        impl->layout.big_endian = r.big_endian;
        const uint64_t size = impl->src.header_file.size();
        if (impl->src.header_file.regular() && size != impl->layout.bytes)
            return Status(ErrorCode::kInvalidArgument, "file has " + std::to_string(size) + " bytes, " +
                                                           std::to_string(r.dims.x) + "x" + std::to_string(r.dims.y) +
                                                           "x" + std::to_string(r.dims.z) + " needs " +
                                                           std::to_string(impl->layout.bytes));
    } else {
        return Status(ErrorCode::kUnsupported, "streaming reads raw, NRRD, MetaImage, NIfTI and DICOM input");
    }
    impl->shape = detail::empty_volume(impl->layout);
    return std::unique_ptr<VolumeStream>(new VolumeStream(std::move(impl)));
}

Status VolumeStream::read(uint32_t z0, uint32_t nz, void* out) {
    Impl& m = *impl_;
    const Dims d = m.shape.dims;
    if (nz == 0 || z0 > d.z || nz > d.z - z0)
        return Status(ErrorCode::kInvalidArgument, "slices past the volume's end");
    if (m.slabs) {
        WVOL_RETURN_IF_ERROR(m.slabs->read(z0, nz, out));
        m.next_z = z0 + nz;
        return Status::Ok();
    }
    const uint64_t n = uint64_t(nz) * m.slice_bytes();
    auto* bytes = static_cast<uint8_t*>(out);
    if (m.src.compressed) {
        WVOL_RETURN_IF_ERROR(m.inflate(z0, bytes, n));
    } else {
        auto got = m.src.voxels.file->read_at(m.src.offset + uint64_t(z0) * m.slice_bytes(), bytes, n);
        if (!got.ok()) return got.status();
        if (*got < n)
            return Status(ErrorCode::kTruncated, m.src.voxels.what + " ends at slice " +
                                                     std::to_string(z0 + *got / m.slice_bytes()) + " of " +
                                                     std::to_string(d.z) + " (the file shrank)");
    }
    const size_t width = voxel_size(m.shape.type);
    if (m.layout.big_endian != detail::kHostBigEndian) detail::swap_bytes(bytes, n / width, width);
    m.next_z = z0 + nz;
    return Status::Ok();
}

}  // namespace wvol::io
