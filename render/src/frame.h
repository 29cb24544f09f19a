// One frame as its tiles see it (internal to wvol_render): the volume, the options, the
// transfer function's table and the shading, and the camera as a basis in the volume's
// frame (mm, placement.h), from which the pixels' rays come.
//
// Rays and boxes are in voxel units (volume frame / spacing), t along a ray in mm. Sample
// k of a ray lies at t = k * dt_mm and belongs to the block whose half-open box contains
// it (block_box, clipped to the sampled domain [0, dim - 1)); span() finds a box's samples
// with the box planes as given, so adjacent boxes agree on their shared faces to the bit.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "sampling.h"
#include "source.h"
#include "tf_table.h"
#include "v3.h"
#include "wvol/render.h"

namespace wvol::render::detail {

struct Ray {
    V3 o, d, inv;  // in voxel coordinates (volume frame / spacing)
    V3 view;       // unit direction in the volume frame (mm), for shading
};

struct Frame {
    // `lut` is the transfer function's table over the volume's range, for one step; it
    // must outlive the frame.
    Frame(const Source& src, const Camera& cam, const TransferFunction& tf, const RenderOptions& opt,
          const TfTable& lut, double dt_mm);

    // The ray of pixel (px, py).
    Ray ray(uint32_t px, uint32_t py) const {
        const float sx = (2 * (float(px) + 0.5f) / float(opt.width) - 1) * half_h * aspect;
        const float sy = (1 - 2 * (float(py) + 0.5f) / float(opt.height)) * half_h;
        V3 o = eye, d;
        if (ortho) {
            o = eye + right * sx + up * sy;
            d = fwd;
        } else {
            d = normalize(fwd + right * sx + up * sy);
        }
        Ray r;
        r.o = {o.x * inv_sp[0], o.y * inv_sp[1], o.z * inv_sp[2]};
        r.d = {d.x * inv_sp[0], d.y * inv_sp[1], d.z * inv_sp[2]};
        r.inv = {1 / r.d.x, 1 / r.d.y, 1 / r.d.z};
        r.view = d;
        return r;
    }

    // Samples k in [k0, k1) of the ray inside box [lo, hi) (voxel units): slab test with the
    // box planes as given, so adjacent boxes agree on their shared faces to the bit.
    bool span(const Ray& r, V3 lo, V3 hi, int64_t& k0, int64_t& k1) const {
        float t0 = 0, t1 = INFINITY;
        const float o[3] = {r.o.x, r.o.y, r.o.z}, inv[3] = {r.inv.x, r.inv.y, r.inv.z};
        const float l[3] = {lo.x, lo.y, lo.z}, h[3] = {hi.x, hi.y, hi.z};
        for (int a = 0; a < 3; ++a) {
            if (std::isinf(inv[a])) {  // parallel to this slab
                if (o[a] < l[a] || o[a] >= h[a]) return false;
                continue;
            }
            float ta = (l[a] - o[a]) * inv[a], tb = (h[a] - o[a]) * inv[a];
            if (ta > tb) std::swap(ta, tb);
            t0 = std::max(t0, ta);
            t1 = std::min(t1, tb);
        }
        if (!(t0 < t1)) return false;
        // One sample of slack each way: membership is decided by inside() on the sample's
        // position, which is the same number whichever block computes it.
        k0 = std::max<int64_t>(0, int64_t(std::ceil(t0 / float(dt_mm))) - 1);
        k1 = int64_t(std::ceil(t1 / float(dt_mm))) + 1;
        return k0 < k1;
    }

    // An upper bound on any ray's sample index inside the domain (lim, eye and the view set).
    double max_sample_index() const;

    // Position of sample k (voxel units).
    V3 at(const Ray& r, int64_t k) const {
        const float t = float(k) * float(dt_mm);
        return {r.o.x + t * r.d.x, r.o.y + t * r.d.y, r.o.z + t * r.d.z};
    }
    // Half-open membership of the box, for samples at faces computed by rounding.
    static bool inside(V3 p, V3 lo, V3 hi) {
        return p.x >= lo.x && p.x < hi.x && p.y >= lo.y && p.y < hi.y && p.z >= lo.z && p.z < hi.z;
    }

    // The box of block `b` (block coordinates) in voxel units, clipped to the sampled
    // domain [0, dim - 1).
    void block_box(GridCoord b, V3& lo, V3& hi) const {
        lo = {float(b.x * kBlockEdge), float(b.y * kBlockEdge), float(b.z * kBlockEdge)};
        hi = {std::min(float((b.x + 1) * kBlockEdge), lim.x), std::min(float((b.y + 1) * kBlockEdge), lim.y),
              std::min(float((b.z + 1) * kBlockEdge), lim.z)};
    }

    // Pixel-space bounds of a box (voxel units); false when a corner lies behind the eye.
    bool project_box(V3 lo, V3 hi, float& x0, float& y0, float& x1, float& y1) const {
        x0 = y0 = INFINITY;
        x1 = y1 = -INFINITY;
        for (int c = 0; c < 8; ++c) {
            const V3 pv{c & 1 ? hi.x : lo.x, c & 2 ? hi.y : lo.y, c & 4 ? hi.z : lo.z};
            const V3 p{pv.x * float(src.spacing[0]), pv.y * float(src.spacing[1]),
                       pv.z * float(src.spacing[2])};
            const V3 rel = p - eye;
            const float depth = dot(rel, depth_axis);
            float sx = dot(rel, x_axis), sy = dot(rel, y_axis);
            if (!ortho) {
                if (depth <= 1e-6f) return false;
                sx /= depth;
                sy /= depth;
            }
            const float px = (sx / (half_h * aspect) + 1) * 0.5f * float(opt.width);
            const float py = (1 - sy / half_h) * 0.5f * float(opt.height);
            x0 = std::min(x0, px);
            x1 = std::max(x1, px);
            y0 = std::min(y0, py);
            y1 = std::max(y1, py);
        }
        return true;
    }

    const Source& src;
    RenderOptions opt;
    float inv_sp[3];
    double dt_mm;
    const TfTable& lut;
    Shading shading;
    // The camera in the volume frame: the eye, and the patient-frame basis mapped as
    // vectors (D^-1), which the rays are made of.
    V3 eye, fwd, right, up;
    // The same basis's duals (D^T): a volume-frame offset's depth and image coordinates
    // are its dot products with them. Equal to fwd, right and up for an orthonormal
    // direction; for a sheared one, the projection stays that of the rays.
    V3 depth_axis, x_axis, y_axis;
    V3 lim;                  // dims - 1: the sampled domain's far corner
    bool ortho;
    bool simd;               // level-0 blocks march through march_avx2() (its 32-bit sample indices suffice)
    float half_h, aspect;    // half the view's height (at unit depth), width / height
};

// Whether the AVX2 kernel is built in (CMake WVOL_SIMD on x86-64) and the CPU runs it
// (march_avx2.cpp).
bool avx2_kernel_runs();

// Why `o`, `c`, `tf` and the volume `s` cannot make a frame (kInvalidArgument), or Ok.
Status check_frame(const RenderOptions& o, const Camera& c, const TransferFunction& tf, const Source& s);

}  // namespace wvol::render::detail
