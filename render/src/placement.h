// Where the volume lies in the patient frame, and the way back (internal to wvol_render).
//
// A Camera is in patient coordinates p (LPS, mm). The renderer works in volume space
// v = D^-1 (p - origin), D the direction matrix, where voxel (i, j, k) lies at
// spacing * (i, j, k): the volume's own axes, so its blocks stay axis-aligned boxes.
// Points map with the origin, vectors with D^-1 alone; dual() gives the vectors that
// project a volume-space offset onto a patient-space axis (dot(v, dual(w)) = dot(D v, w)),
// which is what depth and image coordinates are. For an orthonormal D, dual() and
// vector() are the same map.
#pragma once

#include "v3.h"
#include "wvol/render.h"

namespace wvol::render::detail {

class Placement {
public:
    // `direction` row-major: column c is the patient direction of index axis c.
    Placement(const double origin[3], const double direction[9]);

    // False when the direction is not finite or not invertible: nothing else is defined.
    bool valid() const { return valid_; }

    V3 point(Vec3 p) const;  // D^-1 (p - origin)
    V3 vector(V3 w) const;   // D^-1 w
    V3 dual(V3 w) const;     // D^T w

    Vec3 patient_point(const double v[3]) const;  // origin + D v
    Vec3 patient_vector(const double v[3]) const;  // D v

private:
    double origin_[3], d_[9], inv_[9];
    bool valid_ = false;
};

}  // namespace wvol::render::detail
