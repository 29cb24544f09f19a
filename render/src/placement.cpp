// The volume's placement: VolumeGeometry from what a file or a view carries, and the
// maps between the patient frame and the renderer's volume space.
#include "placement.h"

#include <algorithm>
#include <cmath>

namespace wvol::render {

VolumeGeometry::VolumeGeometry(const VolumeInfo& info) : dims(info.dims) {
    std::copy(info.spacing, info.spacing + 3, spacing);
    std::copy(info.origin, info.origin + 3, origin);
    std::copy(info.direction, info.direction + 9, direction);
}

VolumeGeometry::VolumeGeometry(const VolumeView& view) : dims(view.dims) {
    std::copy(view.spacing, view.spacing + 3, spacing);
    std::copy(view.origin, view.origin + 3, origin);
    std::copy(view.direction, view.direction + 9, direction);
}

VolumeGeometry::VolumeGeometry(const Dims& d, const double s[3]) : dims(d) { std::copy(s, s + 3, spacing); }

namespace detail {
namespace {

// m x (or m^T x), leaving out the terms of zero entries: the identity and the other
// signed permutations then map each component exactly, signed zeros included, so a
// volume at the default placement renders the same bits as before placement was applied.
void mul(const double m[9], bool transpose, const double x[3], double out[3]) {
    for (int r = 0; r < 3; ++r) {
        double s = 0;
        bool any = false;
        for (int c = 0; c < 3; ++c) {
            const double e = transpose ? m[3 * c + r] : m[3 * r + c];
            if (e == 0) continue;
            s = any ? s + e * x[c] : e * x[c];
            any = true;
        }
        out[r] = s;
    }
}

V3 to_v3(const double v[3]) { return {float(v[0]), float(v[1]), float(v[2])}; }

}  // namespace

Placement::Placement(const double origin[3], const double direction[9]) {
    std::copy(origin, origin + 3, origin_);
    std::copy(direction, direction + 9, d_);
    const double* d = d_;
    // The inverse as the adjugate over the determinant (exact for signed permutations).
    const double cof[9] = {d[4] * d[8] - d[5] * d[7], d[2] * d[7] - d[1] * d[8], d[1] * d[5] - d[2] * d[4],
                           d[5] * d[6] - d[3] * d[8], d[0] * d[8] - d[2] * d[6], d[2] * d[3] - d[0] * d[5],
                           d[3] * d[7] - d[4] * d[6], d[1] * d[6] - d[0] * d[7], d[0] * d[4] - d[1] * d[3]};
    const double det = d[0] * cof[0] + d[1] * cof[3] + d[2] * cof[6];
    valid_ = std::isfinite(det) && det != 0;
    for (int i = 0; i < 9; ++i) {
        inv_[i] = cof[i] / det;
        valid_ = valid_ && std::isfinite(inv_[i]);
    }
    for (double o : origin_) valid_ = valid_ && std::isfinite(o);
}

V3 Placement::point(Vec3 p) const {
    const double rel[3] = {p.x - origin_[0], p.y - origin_[1], p.z - origin_[2]};
    double v[3];
    mul(inv_, false, rel, v);
    return to_v3(v);
}

V3 Placement::vector(V3 w) const {
    const double x[3] = {w.x, w.y, w.z};
    double v[3];
    mul(inv_, false, x, v);
    return to_v3(v);
}

V3 Placement::dual(V3 w) const {
    const double x[3] = {w.x, w.y, w.z};
    double v[3];
    mul(d_, true, x, v);
    return to_v3(v);
}

Vec3 Placement::patient_point(const double v[3]) const {
    const Vec3 w = patient_vector(v);
    return {origin_[0] + w.x, origin_[1] + w.y, origin_[2] + w.z};
}

Vec3 Placement::patient_vector(const double v[3]) const {
    double p[3];
    mul(d_, false, v, p);
    return {p[0], p[1], p[2]};
}

}  // namespace detail
}  // namespace wvol::render
