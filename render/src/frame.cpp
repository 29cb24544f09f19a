#include "frame.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "placement.h"

namespace wvol::render::detail {

Frame::Frame(const Source& source, const Camera& cam, const TransferFunction& tf,
             const RenderOptions& options, const TfTable& table, double step_mm)
    : src(source), opt(options), dt_mm(step_mm), lut(table) {
    for (int k = 0; k < 3; ++k) inv_sp[k] = float(1 / src.spacing[k]);
    shading = Shading(tf.shade, tf.ambient, tf.diffuse, tf.specular, tf.specular_power);
    // The basis is made in the patient frame, where `up` and the handedness of
    // forward x up are the caller's, and then mapped: built in the volume frame, a
    // mirrored direction (det < 0) would mirror the image.
    const Placement place(src.origin, src.direction);
    const V3 eye_p = to_v3(cam.eye);
    const V3 fwd_p = normalize(to_v3(cam.at) - eye_p);
    const V3 right_p = normalize(cross(fwd_p, to_v3(cam.up)));
    const V3 up_p = cross(right_p, fwd_p);
    eye = place.point(cam.eye);
    fwd = place.vector(fwd_p);
    right = place.vector(right_p);
    up = place.vector(up_p);
    depth_axis = place.dual(fwd_p);
    x_axis = place.dual(right_p);
    y_axis = place.dual(up_p);
    ortho = cam.orthographic;
    half_h =
        ortho ? float(cam.ortho_half_height) : float(std::tan(0.5 * cam.fov_deg * std::numbers::pi / 180));
    aspect = float(opt.width) / float(opt.height);
    lim = {float(src.grid.dims.x) - 1, float(src.grid.dims.y) - 1, float(src.grid.dims.z) - 1};
    simd = opt.method == Method::kObjectOrder && opt.kernel != Kernel::kScalar && avx2_kernel_runs() &&
           max_sample_index() < double(int64_t(1) << 30);
}

// A sample's index k is t / dt_mm, t its distance in mm from its ray's origin; a ray's
// samples in the domain lie no farther than the domain's farthest corner from the eye, and
// an orthographic ray starts at most half the view's width and height from it.
double Frame::max_sample_index() const {
    double far = 0;
    for (int c = 0; c < 8; ++c) {
        const double p[3] = {(c & 1 ? lim.x : 0) * src.spacing[0], (c & 2 ? lim.y : 0) * src.spacing[1],
                             (c & 4 ? lim.z : 0) * src.spacing[2]};
        const double d[3] = {p[0] - eye.x, p[1] - eye.y, p[2] - eye.z};
        far = std::max(far, std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]));
    }
    if (ortho)
        far += half_h * (aspect * std::sqrt(double(dot(right, right))) + std::sqrt(double(dot(up, up))));
    return far / dt_mm + 2;  // span()'s slack: one sample each way
}

Status check_frame(const RenderOptions& o, const Camera& c, const TransferFunction& tf, const Source& s) {
    auto invalid = [](const char* message) { return Status(ErrorCode::kInvalidArgument, message); };
    const Dims& d = s.grid.dims;
    if (o.width < 1 || o.height < 1 || o.width > 16384 || o.height > 16384)
        return invalid("image size must be 1..16384 on each side");
    if (o.tile != 16 && o.tile != 32) return invalid("tile size must be 16 or 32");
    if (!(o.step > 0.01 && o.step <= 64)) return invalid("step must be in (0.01, 64] voxels");
    if (!(o.ert_threshold > 0)) return invalid("early ray termination threshold must be > 0");
    if (c.orthographic ? !(c.ortho_half_height > 0) : !(c.fov_deg > 0 && c.fov_deg < 180))
        return invalid("field of view must be in (0, 180) degrees");
    const V3 f = to_v3(c.at) - to_v3(c.eye);
    if (!(dot(f, f) > 0)) return invalid("camera eye and target coincide");
    const V3 side = cross(f, to_v3(c.up));
    if (!(dot(side, side) > 0)) return invalid("camera up is parallel to the view direction");
    if (!kernel_available(o.kernel))
        return Status(ErrorCode::kUnsupported,
                      "the AVX2 kernel needs a CPU with AVX2 and a build with WVOL_SIMD");
    if (o.lod != kLodAuto && (o.lod < 0 || o.lod > 2))
        return invalid("level of detail must be 0, 1, 2 or auto");
    if (!o.lod_blocks.empty()) {
        if (o.lod_blocks.size() != BlockGrid(d).count())
            return invalid("per-block levels of detail must give one level per block");
        if (std::any_of(o.lod_blocks.begin(), o.lod_blocks.end(), [](uint8_t l) { return l > 2; }))
            return invalid("per-block levels of detail must be 0, 1 or 2");
    }
    if ((o.lod != 0 || !o.lod_blocks.empty()) && o.method == Method::kRayOrder)
        return invalid("levels of detail need the object-order renderer (the ray-order reference has none)");
    if (o.lod == kLodAuto && !(o.lod_error > 0 && o.lod_error <= 1e6))
        return invalid("level-of-detail error must be in (0, 1e6] pixels");
    if (!(o.budget_ms >= 0 && o.budget_ms <= 1e7)) return invalid("frame time budget must be in [0, 1e7] ms");
    if (o.budget_ms > 0 && (o.lod != kLodAuto || !o.lod_blocks.empty()))
        return invalid("a frame time budget needs the automatic level of detail");
    if (tf.color.empty() || tf.opacity.empty()) return invalid("transfer function has no points");
    if (d.x < 2 || d.y < 2 || d.z < 2) return invalid("volume must be at least 2 voxels on each axis");
    if (!Placement(s.origin, s.direction).valid())
        return invalid("volume origin and direction must be finite, the direction non-singular");
    return Status::Ok();
}

}  // namespace wvol::render::detail
