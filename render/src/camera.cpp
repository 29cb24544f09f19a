#include <cmath>
#include <numbers>

#include "wvol/render.h"

namespace wvol::render {
namespace {

struct Framing {
    Vec3 center;
    double radius;  // of the bounding sphere through the outermost voxel centres
};

Framing frame(const Dims& d, const double s[3]) {
    const double ex = (double(d.x) - 1) * s[0], ey = (double(d.y) - 1) * s[1], ez = (double(d.z) - 1) * s[2];
    Framing f{{ex / 2, ey / 2, ez / 2}, 0.5 * std::sqrt(ex * ex + ey * ey + ez * ez)};
    if (!(f.radius > 0)) f.radius = 1;
    return f;
}

// The camera looking along `dir` with `up`, far enough that the bounding sphere fits the
// vertical field of view (or the orthographic half height).
Camera place(const Framing& f, Vec3 dir, Vec3 up, double fov_deg, bool ortho) {
    Camera c;
    c.orthographic = ortho;
    c.fov_deg = fov_deg;
    c.ortho_half_height = f.radius;
    const double dist = ortho ? 2 * f.radius : f.radius / std::sin(0.5 * fov_deg * std::numbers::pi / 180);
    c.at = f.center;
    c.eye = {f.center.x - dist * dir.x, f.center.y - dist * dir.y, f.center.z - dist * dir.z};
    c.up = up;
    return c;
}

}  // namespace

Result<Camera> camera_view(const Dims& dims, const double spacing[3], std::string_view view, double fov_deg,
                           bool orthographic) {
    const Framing f = frame(dims, spacing);
    // Directions of sight, in LPS patient axes (+x left, +y posterior, +z superior).
    if (view == "front") return place(f, {0, 1, 0}, {0, 0, 1}, fov_deg, orthographic);
    if (view == "back") return place(f, {0, -1, 0}, {0, 0, 1}, fov_deg, orthographic);
    if (view == "left") return place(f, {-1, 0, 0}, {0, 0, 1}, fov_deg, orthographic);   // from the patient's left
    if (view == "right") return place(f, {1, 0, 0}, {0, 0, 1}, fov_deg, orthographic);
    if (view == "top") return place(f, {0, 0, -1}, {0, -1, 0}, fov_deg, orthographic);   // face towards the image top
    if (view == "bottom") return place(f, {0, 0, 1}, {0, -1, 0}, fov_deg, orthographic);
    return Status(ErrorCode::kInvalidArgument,
                  "unknown view '" + std::string(view) + "' (front, back, left, right, top, bottom)");
}

Camera camera_orbit(const Dims& dims, const double spacing[3], double azimuth_deg, double elevation_deg,
                    double fov_deg, bool orthographic) {
    const Framing f = frame(dims, spacing);
    const double az = azimuth_deg * std::numbers::pi / 180, el = elevation_deg * std::numbers::pi / 180;
    // Front view (+y) turned by the azimuth about +z, then tilted down from above by the elevation.
    const Vec3 dir{std::sin(az) * std::cos(el), std::cos(az) * std::cos(el), -std::sin(el)};
    const Vec3 up{std::sin(az) * std::sin(el), std::cos(az) * std::sin(el), std::cos(el)};
    return place(f, dir, up, fov_deg, orthographic);
}

}  // namespace wvol::render
