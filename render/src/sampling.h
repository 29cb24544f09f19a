// Sampling and compositing, shared by both renderers (internal to wvol_render): trilinear
// samples, central-difference gradients, Phong shading with a headlight, and
// front-to-back compositing. One arithmetic order for every renderer, so object order
// and ray order take the same samples and blend them the same way.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#if defined(__SSE__)
#include <xmmintrin.h>
#endif

#include "tf_table.h"
#include "v3.h"

namespace wvol::render::detail {

// Premultiplied (r, g, b, a).
using Pixel = F4;

struct Shading {
    static constexpr int kSpecularSteps = 2048;
    bool on = false;
    float ambient = 0, diffuse = 0;
    // specular * (i / steps)^power: the nearest entry is within 0.5 / steps * power *
    // specular of the exact term (0.0005 for the presets' 0.2 and 10), a load instead of
    // a pow() per visible sample.
    std::vector<float> specular_table;

    Shading() = default;
    Shading(bool shade, double ka, double kd, double ks, double power)
        : on(shade), ambient(float(ka)), diffuse(float(kd)), specular_table(kSpecularSteps + 1) {
        for (int i = 0; i <= kSpecularSteps; ++i)
            specular_table[size_t(i)] = float(ks * std::pow(double(i) / kSpecularSteps, power));
    }
    // nl in [0, 1].
    float specular_at(float nl) const { return specular_table[size_t(nl * kSpecularSteps + 0.5f)]; }
};

// Voxel access around a sample: c(dx, dy, dz) is the voxel at the sample's base corner
// (floor of its position) plus (dx, dy, dz), for dx, dy, dz in -1 .. 2.
template <class Fetch>
struct Corners {
    const Fetch& fetch;
    int ix, iy, iz;
    float operator()(int dx, int dy, int dz) const { return fetch(ix + dx, iy + dy, iz + dz); }
};

// Trilinear blend of eight corner values with weights (a, b, c); one arithmetic order
// for every renderer, so object order and ray order agree to the bit.
inline float lerp3(float c000, float c100, float c010, float c110, float c001, float c101, float c011,
                   float c111, float a, float b, float c) {
    const float x00 = c000 + a * (c100 - c000), x10 = c010 + a * (c110 - c010);
    const float x01 = c001 + a * (c101 - c001), x11 = c011 + a * (c111 - c011);
    const float y0 = x00 + b * (x10 - x00), y1 = x01 + b * (x11 - x01);
    return y0 + c * (y1 - y0);
}

inline F4 lerp4(F4 x, F4 y, float t) { return x + t * (y - x); }
inline F4 load4(const float* p) {
    F4 v;
    std::memcpy(&v, p, sizeof v);
    return v;
}

template <class C>
inline float trilinear_c(const C& v, float a, float b, float c) {
    return lerp3(v(0, 0, 0), v(1, 0, 0), v(0, 1, 0), v(1, 1, 0), v(0, 0, 1), v(1, 0, 1), v(0, 1, 1),
                 v(1, 1, 1), a, b, c);
}

// The gradient at the sample: central differences at the eight corner voxels, blended
// trilinearly with the sample's weights (per voxel unit; scaled to mm by the caller).
template <class C>
inline V3 gradient_c(const C& v, float a, float b, float c) {
    float gx[8], gy[8], gz[8];
    for (int k = 0; k < 8; ++k) {
        const int i = k & 1, j = (k >> 1) & 1, l = k >> 2;
        gx[k] = v(i + 1, j, l) - v(i - 1, j, l);
        gy[k] = v(i, j + 1, l) - v(i, j - 1, l);
        gz[k] = v(i, j, l + 1) - v(i, j, l - 1);
    }
    return {lerp3(gx[0], gx[1], gx[2], gx[3], gx[4], gx[5], gx[6], gx[7], a, b, c),
            lerp3(gy[0], gy[1], gy[2], gy[3], gy[4], gy[5], gy[6], gy[7], a, b, c),
            lerp3(gz[0], gz[1], gz[2], gz[3], gz[4], gz[5], gz[6], gz[7], a, b, c)};
}

// 1 / sqrt(x) for x > 0 to about 2^-22 relative: the hardware estimate and one Newton
// step, a few cycles where sqrt and a divide take tens.
inline float inv_sqrt(float x) {
#if defined(__SSE__)
    const float y = _mm_cvtss_f32(_mm_rsqrt_ss(_mm_set_ss(x)));
    return y * (1.5f - 0.5f * x * y * y);
#else
    return 1 / std::sqrt(x);
#endif
}

// Shading and front-to-back compositing of a sample with TF entry `e` (r, g, b, a) and
// central-difference gradient `dg` in voxel units (not yet halved).
inline void shade_composite(F4 e, const Shading& sh, V3 dg, const float inv_sp[3], V3 view, Pixel& px) {
    F4 c = e;
    if (sh.on) {
        // The gradient in mm; only its direction matters (two-sided lighting).
        const V3 grad{dg.x * 0.5f * inv_sp[0], dg.y * 0.5f * inv_sp[1], dg.z * 0.5f * inv_sp[2]};
        const float gg = dot(grad, grad);
        float lit = sh.ambient + sh.diffuse, spec = 0;
        if (gg > 1e-12f) {
            // Headlight: the light comes from the eye; two-sided, as VTK's default.
            const float nl = std::min(1.0f, std::fabs(dot(grad, view)) * inv_sqrt(gg));
            lit = sh.ambient + sh.diffuse * nl;
            spec = sh.specular_at(nl);
        }
        c = c * lit + spec;
    }
    c[3] = 1;
    px += ((1 - px[3]) * e[3]) * c;
}

// One sample of the reference: trilinear value, TF lookup, and the gradient only when
// the sample shows. Whether it did (opacity > 0).
template <class Fetch>
bool composite(const TfTable& lut, const Shading& sh, const Fetch& fetch, float u, float v, float w,
               const float inv_sp[3], V3 view, Pixel& px) {
    const float fu = std::floor(u), fv = std::floor(v), fw = std::floor(w);
    const float wa = u - fu, wb = v - fv, wc = w - fw;
    const Corners<Fetch> corner{fetch, int(fu), int(fv), int(fw)};
    const F4 e = lut.at_linear4(trilinear_c(corner, wa, wb, wc));
    if (e[3] <= 0) return false;
    shade_composite(e, sh, sh.on ? gradient_c(corner, wa, wb, wc) : V3{0, 0, 0}, inv_sp, view, px);
    return true;
}

}  // namespace wvol::render::detail
