// wvol.render and wvol.camera: the ray caster on an open file, to an (h, w, 4) sRGB image.
#include <memory>
#include <mutex>
#include <string>

#include "bindings.h"
#include "wvol/image_io.h"
#include "wvol/render.h"
#include "wvol/scene.h"

namespace wvol::python {
namespace {

py::tuple vec(const render::Vec3& v) {
    return py::make_tuple(v.x, v.y, v.z);
}

render::Vec3 vec_of(py::handle h, const char* what) {
    auto v = h.cast<std::vector<double>>();
    if (v.size() != 3) throw py::value_error(std::string("camera '") + what + "' needs 3 numbers");
    return {v[0], v[1], v[2]};
}

py::dict camera_dict(const render::Camera& c) {
    py::dict d;
    d["eye"] = vec(c.eye);
    d["at"] = vec(c.at);
    d["up"] = vec(c.up);
    d["orthographic"] = c.orthographic;
    d["fov"] = c.fov_deg;
    d["ortho_half_height"] = c.ortho_half_height;
    return d;
}

render::Camera camera_of(py::dict d) {
    render::Camera c;
    for (auto item : d) {
        const std::string key = py::str(item.first);
        if (key == "eye") c.eye = vec_of(item.second, "eye");
        else if (key == "at") c.at = vec_of(item.second, "at");
        else if (key == "up") c.up = vec_of(item.second, "up");
        else if (key == "orthographic") c.orthographic = item.second.cast<bool>();
        else if (key == "fov") c.fov_deg = item.second.cast<double>();
        else if (key == "ortho_half_height") c.ortho_half_height = item.second.cast<double>();
        else throw py::value_error("camera has no field '" + key + "' (eye, at, up, fov, orthographic, ortho_half_height)");
    }
    return c;
}

// `view` is a side ("front", "left", ...) or (azimuth, elevation) degrees from the front.
render::Camera named_camera(const Volume& v, py::handle view, double fov, bool orthographic) {
    const render::VolumeGeometry geometry(v.file->info());
    if (py::isinstance<py::str>(view))
        return take(render::camera_view(geometry, view.cast<std::string>(), fov, orthographic));
    auto angles = view.cast<std::vector<double>>();
    if (angles.size() != 2) throw py::value_error("view must be a side name or (azimuth, elevation) in degrees");
    return render::camera_orbit(geometry, angles[0], angles[1], fov, orthographic);
}

// A file's renderer kept between frames (its octree, block ranges and per-thread scratch:
// a 256^2 frame of vhm_head 52 ms instead of 95 ms built anew). One frame at a time.
struct Renderer {
    Volume volume;
    std::unique_ptr<render::VolumeRenderer> renderer;
    std::mutex busy;

    explicit Renderer(const Volume& v)
        : volume(v), renderer(std::make_unique<render::VolumeRenderer>(*v.file)) {}
};

py::array_t<uint8_t> render_frame(Renderer& r, const std::string& tf_arg, const std::string& tf_name,
                                  uint32_t width, uint32_t height, py::dict camera_fields, int lod,
                                  double lod_error, double step, int threads) {
    const Volume& v = r.volume;
    const render::TransferFunction tf = take(render::resolve_transfer_function(tf_arg, tf_name), tf_arg);
    if (auto warning = render::scene_warning(*v.file, tf))
        if (PyErr_WarnEx(PyExc_UserWarning, (v.path + ": " + *warning).c_str(), 1) != 0) throw py::error_already_set();
    const render::Camera camera = camera_of(camera_fields);
    render::RenderOptions opt;
    opt.width = width;
    opt.height = height;
    opt.lod = lod;
    opt.lod_error = lod_error;
    opt.step = step;
    opt.threads = threads;
    Result<std::vector<uint8_t>> pixels = [&]() -> Result<std::vector<uint8_t>> {
        py::gil_scoped_release release;  // before the lock: a thread waiting on it holds no GIL
        std::lock_guard<std::mutex> lock(r.busy);
        Result<render::Image> image = r.renderer->render(camera, tf, opt);
        if (!image.ok()) return image.status();
        return io::srgb8_from_linear(image->width, image->height, image->rgba.data());
    }();
    const std::vector<uint8_t> bytes = take(std::move(pixels), v.path);
    py::array_t<uint8_t> out({py::ssize_t(height), py::ssize_t(width), py::ssize_t(4)});
    std::copy(bytes.begin(), bytes.end(), out.mutable_data());
    return out;
}

}  // namespace

void bind_render(py::module_& m) {
    m.def(
        "camera",
        [](const Volume& v, py::handle view, double fov, bool orthographic) {
            return camera_dict(named_camera(v, view, fov, orthographic));
        },
        py::arg("volume"), py::arg("view") = "front", py::arg("fov") = 30.0, py::arg("orthographic") = false,
        "A camera framing the volume from a side ('front', 'back', 'left', 'right', 'top', 'bottom') or "
        "from (azimuth, elevation) degrees about the patient's +z from the front: a dict of eye, at, up "
        "(LPS mm), fov, orthographic and ortho_half_height, which wvol.render takes as `camera`.");
    py::class_<Renderer>(m, "_Renderer")
        .def(py::init<const Volume&>(), py::arg("volume"))
        .def("render", &render_frame, py::arg("tf"), py::arg("tf_name"), py::arg("width"), py::arg("height"),
             py::arg("camera"), py::arg("lod"), py::arg("lod_error"), py::arg("step"), py::arg("threads"));
}

}  // namespace wvol::python
