#include "wvol/eval/slices.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "wvol/eval/files.h"
#include "wvol/image_io.h"

namespace wvol::eval {
namespace {

constexpr const char* kPlaneNames[kSlicePlanes] = {"axial", "coronal", "sagittal"};
constexpr char kFixedAxes[kSlicePlanes] = {'z', 'y', 'x'};

constexpr uint8_t kNonFiniteRgb[3] = {255, 0, 255};  // NaN or Inf: magenta in every panel
constexpr uint8_t kGapRgb[3] = {96, 96, 96};
constexpr uint32_t kGap = 4;
constexpr uint32_t kMaxSide = 4096;

double value_at(const VolumeView& v, uint64_t i) {
    switch (v.type) {
        case VoxelType::kU8:
            return static_cast<const uint8_t*>(v.data)[i];
        case VoxelType::kI16:
            return static_cast<const int16_t*>(v.data)[i];
        case VoxelType::kU16:
            return static_cast<const uint16_t*>(v.data)[i];
        case VoxelType::kF32:
            return static_cast<const float*>(v.data)[i];
    }
    return 0;
}

// Signed error t in [-1, 1] -> blue (ColorBrewer RdBu ends), white at 0, red.
void diverging(double t, uint8_t* rgb) {
    t = std::clamp(t, -1.0, 1.0);
    static constexpr double kBlue[3] = {33, 102, 172}, kRed[3] = {178, 24, 43};
    const double* end = t < 0 ? kBlue : kRed;
    const double a = std::fabs(t);
    for (int c = 0; c < 3; ++c) rgb[c] = uint8_t(std::lround(255 * (1 - a) + end[c] * a));
}

double sane_spacing(double s) {
    return std::isfinite(s) && s > 0 ? s : 1;
}

// A slice as (u, v) = image columns and rows: voxel index base + u * su + v * sv.
struct Plane {
    uint32_t nu = 0, nv = 0, fixed = 0;
    uint64_t base = 0, su = 0, sv = 0;
    double du = 1, dv = 1;  // mm per column and row
    bool flip_v = false;    // z runs upwards in the coronal and sagittal views
    uint64_t index(uint32_t u, uint32_t v) const { return base + u * su + v * sv; }
};

Plane plane_of(int plane, const VolumeView& vol) {
    const Dims d = vol.dims;
    const uint64_t sx = 1, sy = d.x, sz = uint64_t(d.x) * d.y;
    Plane p;
    if (plane == 0) {
        p.fixed = d.z / 2;
        p.base = p.fixed * sz;
        p.nu = d.x, p.su = sx, p.du = vol.spacing[0];
        p.nv = d.y, p.sv = sy, p.dv = vol.spacing[1];
    } else if (plane == 1) {
        p.fixed = d.y / 2;
        p.base = p.fixed * sy;
        p.nu = d.x, p.su = sx, p.du = vol.spacing[0];
        p.nv = d.z, p.sv = sz, p.dv = vol.spacing[2];
        p.flip_v = true;
    } else {
        p.fixed = d.x / 2;
        p.base = p.fixed * sx;
        p.nu = d.y, p.su = sy, p.du = vol.spacing[1];
        p.nv = d.z, p.sv = sz, p.dv = vol.spacing[2];
        p.flip_v = true;
    }
    p.du = sane_spacing(p.du);
    p.dv = sane_spacing(p.dv);
    return p;
}

// One panel's size in pixels: square pixels in mm, at most kMaxSide on a side.
void panel_size(const Plane& p, uint32_t& width, uint32_t& height) {
    const double pixel = std::min(p.du, p.dv);
    double w = std::max(1.0, std::round(p.nu * p.du / pixel)),
           h = std::max(1.0, std::round(p.nv * p.dv / pixel));
    if (std::max(w, h) > kMaxSide) {
        const double f = kMaxSide / std::max(w, h);
        w = std::max(1.0, std::round(w * f));
        h = std::max(1.0, std::round(h * f));
    }
    width = uint32_t(w);
    height = uint32_t(h);
}

double slice_max_error(const Plane& p, const VolumeView& orig, const VolumeView& dec) {
    double max_err = 0;
    for (uint32_t v = 0; v < p.nv; ++v)
        for (uint32_t u = 0; u < p.nu; ++u) {
            const uint64_t i = p.index(u, v);
            const double e = value_at(dec, i) - value_at(orig, i);
            if (std::isfinite(e)) max_err = std::max(max_err, std::fabs(e));
        }
    return max_err;
}

// The three panels side by side, kGap grey pixels apart, as RGB.
std::vector<uint8_t> paint(const Plane& p, const Slice& s, uint32_t W, const VolumeView& orig,
                           const VolumeView& dec, double lo, double hi) {
    std::vector<uint8_t> img(size_t(s.width) * s.height * 3);
    for (size_t i = 0; i < img.size(); i += 3) std::memcpy(&img[i], kGapRgb, 3);
    auto grey = [&](double value, uint8_t* rgb) {
        if (!std::isfinite(value)) return (void)std::memcpy(rgb, kNonFiniteRgb, 3);
        const double t = hi > lo ? (value - lo) / (hi - lo) : 0.5;
        rgb[0] = rgb[1] = rgb[2] = uint8_t(std::lround(255 * std::clamp(t, 0.0, 1.0)));
    };
    for (uint32_t row = 0; row < s.height; ++row) {
        uint32_t v = std::min(p.nv - 1, uint32_t((row + 0.5) * p.nv / s.height));
        if (p.flip_v) v = p.nv - 1 - v;
        uint8_t* line = &img[size_t(row) * s.width * 3];
        for (uint32_t col = 0; col < W; ++col) {
            const uint32_t u = std::min(p.nu - 1, uint32_t((col + 0.5) * p.nu / W));
            const uint64_t i = p.index(u, v);
            const double o = value_at(orig, i), r = value_at(dec, i);
            grey(o, line + 3 * col);
            grey(r, line + 3 * (W + kGap + col));
            uint8_t* e = line + 3 * (2 * (W + kGap) + col);
            if (std::isfinite(o) && std::isfinite(r))
                diverging((r - o) / s.error_scale, e);
            else
                std::memcpy(e, kNonFiniteRgb, 3);
        }
    }
    return img;
}

}  // namespace

const char* slice_plane_name(int plane) {
    return kPlaneNames[plane];
}

char slice_fixed_axis(int plane) {
    return kFixedAxes[plane];
}

std::string slice_path(const std::string& dir, int plane) {
    return join_path(dir, std::string(kPlaneNames[plane]) + ".png");
}

Result<Slice> write_slice(const std::string& path, int plane, const VolumeView& original,
                          const VolumeView& decoded, double lo, double hi, bool force) {
    const Plane p = plane_of(plane, original);
    uint32_t W = 0, H = 0;
    panel_size(p, W, H);
    Slice s;
    s.plane = plane;
    s.index = p.fixed;
    s.width = 3 * W + 2 * kGap;
    s.height = H;
    s.path = path;
    const double max_err = slice_max_error(p, original, decoded);
    s.error_scale = max_err > 0 ? max_err : 1;
    const std::vector<uint8_t> img = paint(p, s, W, original, decoded, lo, hi);
    Status st = io::write_png(path, s.width, s.height, 3, img.data(), force);
    if (!st.ok()) return st;
    return s;
}

}  // namespace wvol::eval
