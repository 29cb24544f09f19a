// wvol.Volume: an open .wvol file as a read-only numpy-like array in (z, y, x) order.
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "bindings.h"
#include "key.h"
#include "selection.h"
#include "wvol/scene.h"
#include "wvol/slice.h"

namespace wvol::python {
namespace {

using Vec = std::vector<double>;

Dims level_dims(const Volume& v) {
    return v.file->dims_at_level(v.level);
}

py::tuple shape_of(const Volume& v) {
    const Dims d = level_dims(v);
    return py::make_tuple(d.z, d.y, d.x);
}

// Geometry at the volume's level, in numpy's axis order. A level-l value stands for 2^l
// voxels per axis and sits at their centre (as `wvol decode --level` places it).
Vec spacing_zyx(const Volume& v) {
    const VolumeInfo& info = v.file->info();
    const double s = double(1 << v.level);
    return {info.spacing[2] * s, info.spacing[1] * s, info.spacing[0] * s};
}

Vec origin_lps(const Volume& v) {
    const VolumeInfo& info = v.file->info();
    const double shift = (double(1 << v.level) - 1) / 2;
    Vec o(3);
    for (int r = 0; r < 3; ++r) {
        o[r] = info.origin[r];
        for (int c = 0; c < 3; ++c) o[r] += info.direction[3 * r + c] * info.spacing[c] * shift;
    }
    return o;
}

// Column a: the LPS direction of array axis a (0 z, 1 y, 2 x).
py::array_t<double> direction_zyx(const Volume& v) {
    const double* d = v.file->info().direction;
    py::array_t<double> out({3, 3});
    auto m = out.mutable_unchecked<2>();
    for (int r = 0; r < 3; ++r)
        for (int a = 0; a < 3; ++a) m(r, a) = d[3 * r + (2 - a)];
    return out;
}

// nibabel's convention: (z, y, x, 1) indices to RAS+ millimetres.
py::array_t<double> affine_ras(const Volume& v) {
    const Vec s = spacing_zyx(v), o = origin_lps(v);
    const double* d = v.file->info().direction;
    const double flip[3] = {-1, -1, 1};  // LPS -> RAS
    py::array_t<double> out({4, 4});
    auto m = out.mutable_unchecked<2>();
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) m(r, c) = r == c && r == 3 ? 1 : 0;
    for (int r = 0; r < 3; ++r) {
        for (int a = 0; a < 3; ++a) m(r, a) = flip[r] * d[3 * r + (2 - a)] * s[a] + 0.0;  // no -0
        m(r, 3) = flip[r] * o[r] + 0.0;
    }
    return out;
}

py::object scene_of(const Volume& v) {
    const VolumeInfo& info = v.file->info();
    if (info.scene_visible.empty()) return py::none();
    py::list visible;
    for (const ValueInterval& i : info.scene_visible) visible.append(py::make_tuple(i.lo, i.hi));
    py::dict d;
    d["visible"] = visible;
    d["transfer_functions"] = render::scene_names(info.scene_description);
    d["description"] = info.scene_description;
    return d;
}

py::dict info_of(const Volume& v) {
    const VolumeInfo& i = v.file->info();
    py::dict d;
    d["version"] = py::make_tuple(i.version_major, i.version_minor);
    d["dims_xyz"] = py::make_tuple(i.dims.x, i.dims.y, i.dims.z);
    d["file_bytes"] = i.file_bytes;
    d["original_bytes"] = i.original_bytes;
    d["memory_bytes"] = i.memory_bytes;
    d["ratio"] = i.ratio();
    d["bits_per_voxel"] = i.bits_per_voxel();
    d["blocks"] = i.blocks;
    d["constant_blocks"] = i.constant_blocks;
    d["empty_blocks"] = i.empty_blocks;
    d["exact_blocks"] = i.exact_blocks;
    d["kept_details"] = i.kept_details;
    d["detail_slots"] = i.detail_slots;
    d["chunks"] = i.chunks;
    return d;
}

// Whole-level array. The GIL is released while the codec's threads decode.
py::array decode_all(const Volume& v) {
    const Dims d = level_dims(v);
    py::array out(dtype_of(v.file->info().type), {py::ssize_t(d.z), py::ssize_t(d.y), py::ssize_t(d.x)});
    void* data = out.mutable_data();
    const size_t bytes = size_t(out.nbytes());
    const int threads = v.threads;  // read with the GIL: another thread may set it
    Status s;
    {
        py::gil_scoped_release release;
        s = v.file->decode(data, bytes, threads, v.level);
    }
    check(s, v.path);
    return out;
}

py::object scalar(const Volume& v, double value) {
    return dtype_of(v.file->info().type).attr("type")(value);
}

py::object getitem(const Volume& v, py::handle key) {
    const Dims d = level_dims(v);
    const uint32_t shape[3] = {d.z, d.y, d.x};
    const Selection sel = parse_key(key, shape);
    std::vector<py::ssize_t> out_shape;
    for (const AxisSelection& a : sel.axis)
        if (!a.drop) out_shape.push_back(py::ssize_t(a.index.size()));
    if (out_shape.empty())  // one value from its 15 coefficients (fewer at a coarse level): ~70 ns,
                            // less than releasing and retaking the GIL would cost
        return scalar(v, v.file->voxel(sel.axis[2].index[0], sel.axis[1].index[0], sel.axis[0].index[0], v.level));
    py::array out(dtype_of(v.file->info().type), out_shape);
    void* data = out.mutable_data();
    const int threads = v.threads;
    Status s;
    {
        py::gil_scoped_release release;
        s = read_selection(*v.file, v.level, sel, data, threads);
    }
    check(s, v.path);
    if (sel.array_axis >= 0) {
        int from = 0;
        for (int a = 0; a < sel.array_axis; ++a) from += sel.axis[a].drop ? 0 : 1;
        const int to = sel.array_result_axis();
        if (from != to) return py::module_::import("numpy").attr("moveaxis")(out, from, to);
    }
    return out;
}

// For the benchmark of Python's overhead: the seconds each of `repeats` reads of `key`
// take inside C++ (the codec's part of v[key], the output allocated once, no Python).
std::vector<double> time_selection(const Volume& v, py::handle key, int repeats) {
    const Dims d = level_dims(v);
    const uint32_t shape[3] = {d.z, d.y, d.x};
    const Selection sel = parse_key(key, shape);
    const bool one = sel.axis[0].drop && sel.axis[1].drop && sel.axis[2].drop;
    std::vector<uint8_t> out(sel.count() * voxel_size(v.file->info().type));
    std::vector<double> seconds;
    const int threads = v.threads;
    py::gil_scoped_release release;
    volatile double sink = 0;
    for (int r = 0; r < repeats; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        if (one)
            sink = sink + v.file->voxel(sel.axis[2].index[0], sel.axis[1].index[0], sel.axis[0].index[0], v.level);
        else
            check(read_selection(*v.file, v.level, sel, out.data(), threads), v.path);
        seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    return seconds;
}

py::array_t<float> block_ranges(const Volume& v, bool max) {
    const Dims g = v.file->info().block_grid;
    py::array_t<float> out({py::ssize_t(g.z), py::ssize_t(g.y), py::ssize_t(g.x)});
    auto m = out.mutable_unchecked<3>();
    for (uint32_t z = 0; z < g.z; ++z)
        for (uint32_t y = 0; y < g.y; ++y)
            for (uint32_t x = 0; x < g.x; ++x) m(z, y, x) = max ? v.file->block_max(x, y, z) : v.file->block_min(x, y, z);
    return out;
}

py::tuple histogram_of(const Volume& v, uint32_t bins) {
    render::Histogram h;
    const int threads = resolve_threads(v.threads);
    Status s;
    {
        py::gil_scoped_release release;
        auto r = render::histogram(*v.file, bins, threads);
        if (r.ok()) h = std::move(r).value(); else s = r.status();
    }
    check(s, v.path);
    py::array_t<uint64_t> counts(py::ssize_t(h.counts.size()));
    std::copy(h.counts.begin(), h.counts.end(), counts.mutable_data());
    py::array_t<double> edges(py::ssize_t(h.counts.size() + 1));
    double* e = edges.mutable_data();
    for (size_t b = 0; b <= h.counts.size(); ++b) e[b] = h.lo + (h.hi - h.lo) * double(b) / double(h.counts.size());
    return py::make_tuple(counts, edges);
}

std::string repr(const Volume& v) {
    const Dims d = level_dims(v);
    const VolumeInfo& i = v.file->info();
    char keep[32];
    std::snprintf(keep, sizeof keep, "keep=%g%%", i.keep_percent);
    return "<wvol.Volume '" + v.path + "' shape=(" + std::to_string(d.z) + ", " + std::to_string(d.y) + ", " +
           std::to_string(d.x) + ") " + voxel_type_name(i.type) + " " + (i.lossless ? "lossless" : keep) +
           (v.level ? " level " + std::to_string(v.level) : "") + ">";
}

Volume open_volume(const std::string& path, int threads, bool cell_ranges, uint64_t cache_bytes) {
    OpenOptions opt;
    opt.threads = threads;
    opt.cell_ranges = cell_ranges;
    opt.lazy = cache_bytes > 0;
    if (opt.lazy) opt.cache_bytes = cache_bytes;
    Result<CompressedVolume> r = [&] {
        py::gil_scoped_release release;
        return CompressedVolume::open(path, opt);
    }();
    Volume v;
    v.file = std::make_shared<const CompressedVolume>(take(std::move(r), path));
    v.path = path;
    v.threads = threads;
    return v;
}

}  // namespace

void bind_volume(py::module_& m) {
    py::class_<Volume>(m, "Volume",
                       "A .wvol file as a read-only array in numpy's (z, y, x) order. Indexing decodes only "
                       "the cells the selection covers; np.asarray(v) decodes the whole level.")
        .def_property_readonly("shape", &shape_of)
        .def_property_readonly("dtype", [](const Volume& v) { return dtype_of(v.file->info().type); })
        .def_property_readonly("ndim", [](const Volume&) { return 3; })
        .def_property_readonly("size", [](const Volume& v) { return level_dims(v).count(); })
        .def_property_readonly("nbytes",
                               [](const Volume& v) { return level_dims(v).count() * voxel_size(v.file->info().type); })
        .def_property_readonly("spacing", [](const Volume& v) { return py::tuple(py::cast(spacing_zyx(v))); },
                               "Voxel size per array axis (z, y, x), mm, at this level.")
        .def_property_readonly("origin", [](const Volume& v) { return py::tuple(py::cast(origin_lps(v))); },
                               "Patient-frame (LPS) position of v[0, 0, 0], mm, at this level.")
        .def_property_readonly("direction", &direction_zyx,
                               "3x3; column a is the LPS direction of array axis a (z, y, x).")
        .def_property_readonly("affine", &affine_ras,
                               "4x4, as nibabel's: (z, y, x, 1) indices to RAS+ millimetres.")
        .def_property_readonly("keep",
                               [](const Volume& v) -> py::object {
                                   if (v.file->info().lossless) return py::none();
                                   return py::float_(v.file->info().keep_percent);
                               },
                               "Percentage of detail coefficients kept at encode (None when lossless).")
        .def_property_readonly("lossless", [](const Volume& v) { return v.file->info().lossless; })
        .def_property_readonly("scene", &scene_of,
                               "The scene the file was encoded for ({'visible', 'transfer_functions', "
                               "'description'}), or None.")
        .def_property_readonly("info", &info_of, "File facts: version, sizes, ratio, block counts.")
        .def_property_readonly("lod", [](const Volume& v) { return v.level; }, "This array's level (0, 1, 2).")
        .def_property_readonly("path", [](const Volume& v) { return v.path; })
        .def_readwrite("threads", &Volume::threads, "Threads for slicing and np.asarray (0: all cores).")
        .def(
            "level",
            [](const Volume& v, int level) {
                if (level < 0 || level > 2) throw py::value_error("level must be 0, 1 or 2");
                Volume out = v;
                out.level = level;
                return out;
            },
            py::arg("level"),
            "The same file at a coarse level: 1 averages 2^3 voxels, 2 a 4^3 cell; spacing and origin "
            "follow.")
        .def_property_readonly("block_min", [](const Volume& v) { return block_ranges(v, false); },
                               "Decoded minimum of each 16^3 block, over the block grid (z, y, x), from the headers.")
        .def_property_readonly("block_max", [](const Volume& v) { return block_ranges(v, true); },
                               "Decoded maximum of each 16^3 block, over the block grid (z, y, x).")
        .def("histogram", &histogram_of, py::arg("bins") = 256,
             "(counts, edges) as np.histogram gives them, from the block headers (range) and the cell "
             "averages (counts): no full decode, a 4^3-smoothed picture of the values.")
        .def("__getitem__", &getitem)
        .def("__len__", [](const Volume& v) { return level_dims(v).z; })
        .def(
            "__array__",
            [](const Volume& v, py::object dtype, py::object /*copy*/) -> py::object {
                py::array a = decode_all(v);
                if (dtype.is_none()) return a;
                return a.attr("astype")(dtype);
            },
            py::arg("dtype") = py::none(), py::arg("copy") = py::none())
        .def("__repr__", &repr);

    m.def("_time_selection", &time_selection, py::arg("volume"), py::arg("key"), py::arg("repeats"));
    m.def("open", &open_volume, py::arg("path"), py::arg("threads") = 0, py::arg("cell_ranges") = false,
          py::arg("cache_bytes") = 0,
          "Opens a .wvol file (read into memory, every checksum verified). `cell_ranges` adds per-cell "
          "min-max (one decode pass at open) for rendering with finer culling. `cache_bytes` > 0 opens "
          "lazily, for files whose in-memory form does not fit: only the header and tables at open, each "
          "chunk read, checked and expanded when first read, at most cache_bytes of them kept (least "
          "recently used evicted); the same values, and a damaged chunk raises when read.");
    m.def(
        "read",
        [](const std::string& path, int level, int threads) {
            if (level < 0 || level > 2) throw py::value_error("level must be 0, 1 or 2");
            Volume v = open_volume(path, threads, false, 0);
            v.level = level;
            return decode_all(v);
        },
        py::arg("path"), py::arg("level") = 0, py::arg("threads") = 0, "The whole file decoded, (z, y, x).");
}

}  // namespace wvol::python
