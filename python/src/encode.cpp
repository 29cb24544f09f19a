// wvol.encode from numpy arrays, and wvol.metrics (the evaluation library's figures).
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "bindings.h"
#include "wvol/eval/quality.h"
#include "wvol/scene.h"
#include "wvol/volume_io.h"

namespace wvol::python {
namespace {

// A 3-D C-ordered array of a voxel type in native byte order, converting (copying) what
// numpy can convert without changing a value: Fortran order, other strides, byte order.
py::array as_volume_array(py::handle obj, const char* what, VoxelType& type) {
    py::module_ np = py::module_::import("numpy");
    py::array a = np.attr("asarray")(obj);
    if (a.ndim() != 3)
        throw py::value_error(std::string(what) + " must be a 3-D array (z, y, x), got " + std::to_string(a.ndim()) +
                              "-D");
    const char kind = a.dtype().kind();
    const py::ssize_t size = a.dtype().itemsize();
    if (kind == 'u' && size == 1) type = VoxelType::kU8;
    else if (kind == 'i' && size == 2) type = VoxelType::kI16;
    else if (kind == 'u' && size == 2) type = VoxelType::kU16;
    else if (kind == 'f' && size == 4) type = VoxelType::kF32;
    else
        throw py::value_error(std::string(what) + " has dtype " + py::str(a.dtype()).cast<std::string>() +
                              "; wvol stores uint8, int16, uint16 and float32");
    const py::dtype native = dtype_of(type);
    if (!a.dtype().is(native) || !(a.flags() & py::array::c_style))
        a = np.attr("ascontiguousarray")(a, native);
    return a;
}

VolumeView view_of(const py::array& a, VoxelType type) {
    VolumeView v;
    v.data = a.data();
    v.type = type;
    v.dims = {uint32_t(a.shape(2)), uint32_t(a.shape(1)), uint32_t(a.shape(0))};
    return v;
}

// Geometry in numpy's order (spacing and direction columns per array axis z, y, x) into
// the codec's (per index axis x, y, z).
void place(VolumeView& v, const std::vector<double>& spacing, const std::vector<double>& origin,
           const std::vector<double>& direction) {
    if (spacing.size() != 3 || origin.size() != 3 || direction.size() != 9)
        throw py::value_error("spacing and origin need 3 numbers, direction 9 (a 3x3 matrix)");
    for (int a = 0; a < 3; ++a) {
        if (!(spacing[a] > 0) || !std::isfinite(spacing[a])) throw py::value_error("spacing must be positive and finite");
        v.spacing[2 - a] = spacing[a];
        v.origin[a] = origin[a];
        for (int r = 0; r < 3; ++r) v.direction[3 * r + (2 - a)] = direction[3 * r + a];
    }
}

py::dict stats_dict(const EncodeStats& s) {
    py::dict d;
    d["original_bytes"] = s.original_bytes;
    d["file_bytes"] = s.file_bytes;
    d["ratio"] = s.file_bytes ? double(s.original_bytes) / double(s.file_bytes) : 0.0;
    d["kept_details"] = s.kept_details;
    d["detail_slots"] = s.detail_slots;
    d["exact_blocks"] = s.exact_blocks;
    d["hidden_blocks"] = s.hidden_blocks;
    d["seconds"] = s.seconds;
    d["rmse"] = s.error.rmse;
    d["max_abs_error"] = s.error.max_abs_error;
    d["psnr_db"] = s.error.psnr_db;
    d["snr_db"] = s.error.snr_db;
    return d;
}

py::dict encode_array(py::handle array, const std::string& path, double keep, bool lossless,
                      const std::vector<double>& spacing, const std::vector<double>& origin,
                      const std::vector<double>& direction, const std::vector<std::string>& scene,
                      bool spend_on_visible, int threads, int zstd_level, bool overwrite) {
    // Refused before the work (write_file_atomic refuses it again, race-free), and in
    // Python's words rather than the tools' (-f).
    if (!overwrite && std::filesystem::exists(path))
        raise(Status(ErrorCode::kIo, "already exists (pass overwrite=True to replace it)"), path);
    VoxelType type;
    py::array a = as_volume_array(array, "the array", type);
    VolumeView view = view_of(a, type);
    place(view, spacing, origin, direction);
    EncodeOptions opt;
    opt.keep_percent = keep;
    opt.lossless = lossless;
    opt.threads = threads;
    opt.zstd_level = zstd_level;
    opt.spend_on_visible = spend_on_visible;
    if (!scene.empty()) {
        std::vector<render::TransferFunction> tfs;
        for (const std::string& s : scene) tfs.push_back(take(render::resolve_transfer_function(s), s));
        opt.scene = render::make_scene(tfs);
    }
    Result<Encoded> r = [&] {
        py::gil_scoped_release release;
        return encode(view, opt);
    }();
    const Encoded& encoded = take(std::move(r), path);
    Status written;
    {
        py::gil_scoped_release release;
        io::WriteOptions w;
        w.overwrite = overwrite;
        written = io::write_file_atomic(path, encoded.bytes.data(), encoded.bytes.size(), w);
    }
    check(written, path);
    const EncodeStats& stats = encoded.stats;
    return stats_dict(stats);
}

py::dict metrics(py::handle original, py::handle decoded) {
    VoxelType to, td;
    py::array a = as_volume_array(original, "original", to);
    py::array b = as_volume_array(decoded, "decoded", td);
    for (int i = 0; i < 3; ++i)
        if (a.shape(i) != b.shape(i)) throw py::value_error("original and decoded differ in shape");
    if (to != td) throw py::value_error("original and decoded differ in dtype");
    eval::Quality q;
    {
        py::gil_scoped_release release;
        q = eval::measure_quality(view_of(a, to), view_of(b, td));
    }
    py::dict d;
    d["rmse"] = q.rmse;
    d["mse"] = q.mse;
    d["max_abs_error"] = q.max_abs_error;
    d["mean_error"] = q.mean_error;
    d["psnr_db"] = q.psnr_db;
    d["snr_db"] = q.snr_db;
    d["voxels"] = q.voxels;
    d["finite_voxels"] = q.finite_voxels;
    d["original_min"] = q.original_min;
    d["original_max"] = q.original_max;
    d["original_mean"] = q.original_mean;
    d["original_variance"] = q.original_variance;
    d["nonfinite_original"] = q.nonfinite_original;
    d["nonfinite_kept"] = q.nonfinite_kept;
    d["finite_became_nonfinite"] = q.finite_became_nonfinite;
    d["worst_block"] = py::make_tuple(q.worst_block[2], q.worst_block[1], q.worst_block[0]);
    d["worst_block_max_error"] = q.worst_block_max_error;
    d["worst_block_rmse"] = q.worst_block_rmse;
    d["error_histogram"] = py::dict(py::arg("limit") = q.histogram.limit, py::arg("counts") = q.histogram.counts);
    return d;
}

}  // namespace

py::dtype dtype_of(VoxelType type) {
    switch (type) {
        case VoxelType::kU8: return py::dtype::of<uint8_t>();
        case VoxelType::kI16: return py::dtype::of<int16_t>();
        case VoxelType::kU16: return py::dtype::of<uint16_t>();
        case VoxelType::kF32: return py::dtype::of<float>();
    }
    return py::dtype::of<float>();
}

void bind_encode(py::module_& m) {
    m.def("_encode", &encode_array, py::arg("array"), py::arg("path"), py::arg("keep"), py::arg("lossless"),
          py::arg("spacing"), py::arg("origin"), py::arg("direction"), py::arg("scene"), py::arg("spend_on_visible"),
          py::arg("threads"), py::arg("zstd_level"), py::arg("overwrite"));
    m.def("metrics", &metrics, py::arg("original"), py::arg("decoded"),
          "Error of `decoded` against `original` (same shape and dtype; arrays or Volumes) as `wvol report` "
          "measures it: rmse, max_abs_error, psnr_db, snr_db, mean_error, the worst block (z, y, x) ...");
}

}  // namespace wvol::python
