// The named views and the orbit: cameras in the patient frame that frame the whole volume,
// wherever its origin and direction put it.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "placement.h"
#include "wvol/render.h"

namespace wvol::render {
namespace {

struct Framing {
    Vec3 center;    // patient frame
    double radius;  // of the bounding sphere through the outermost voxel centres
};

// The voxel-centre box's centre and the farthest corner from it, mapped to the patient
// frame (for a non-orthogonal direction the box is a parallelepiped, its corners not all
// equally far).
Framing frame(const VolumeGeometry& g) {
    const detail::Placement place(g.origin, g.direction);
    const double half[3] = {(double(g.dims.x) - 1) * g.spacing[0] / 2,
                            (double(g.dims.y) - 1) * g.spacing[1] / 2,
                            (double(g.dims.z) - 1) * g.spacing[2] / 2};
    Framing f{place.patient_point(half), 0};
    for (int c = 0; c < 8; ++c) {
        const double corner[3] = {c & 1 ? -half[0] : half[0], c & 2 ? -half[1] : half[1],
                                  c & 4 ? -half[2] : half[2]};
        const Vec3 r = place.patient_vector(corner);
        f.radius = std::max(f.radius, std::sqrt(r.x * r.x + r.y * r.y + r.z * r.z));
    }
    if (!(f.radius > 0) || !std::isfinite(f.radius)) f.radius = 1;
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

Result<Camera> camera_view(const VolumeGeometry& geometry, std::string_view view, double fov_deg,
                           bool orthographic) {
    const Framing f = frame(geometry);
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

Camera camera_orbit(const VolumeGeometry& geometry, double azimuth_deg, double elevation_deg, double fov_deg,
                    bool orthographic) {
    const Framing f = frame(geometry);
    const double az = azimuth_deg * std::numbers::pi / 180, el = elevation_deg * std::numbers::pi / 180;
    // Front view (+y) turned by the azimuth about +z, then tilted down from above by the elevation.
    const Vec3 dir{std::sin(az) * std::cos(el), std::cos(az) * std::cos(el), -std::sin(el)};
    const Vec3 up{std::sin(az) * std::sin(el), std::cos(az) * std::sin(el), std::cos(el)};
    return place(f, dir, up, fov_deg, orthographic);
}

}  // namespace wvol::render
