// Where the slices of each axis lie in the patient frame and in voxel index, from the
// header alone (wvol/slice.h has the display convention).
#include <array>
#include <cmath>
#include <optional>
#include <string>

#include "wvol/slice.h"

namespace wvol::render {
namespace {

// A signed patient axis: +x, -z, ...
struct SignedAxis {
    int axis = 0;
    double sign = 1;
};

// The display's right, down and normal, in this order (the table in wvol/slice.h).
std::array<SignedAxis, 3> display_axes(SliceAxis a) {
    switch (a) {
        case SliceAxis::kAxial: return {{{0, 1}, {1, 1}, {2, 1}}};
        case SliceAxis::kCoronal: return {{{0, 1}, {2, -1}, {1, 1}}};
        case SliceAxis::kSagittal: return {{{1, 1}, {2, -1}, {0, 1}}};
    }
    return {};
}

// For each index axis, the patient axis its direction column lies along, when the
// direction is a signed permutation within kTolerance; nullopt when it is oblique.
std::optional<std::array<SignedAxis, 3>> signed_permutation(const double d[9]) {
    constexpr double kTolerance = 1e-6;
    std::array<SignedAxis, 3> perm;
    bool taken[3] = {false, false, false};
    for (int c = 0; c < 3; ++c) {
        int row = -1;
        for (int r = 0; r < 3; ++r) {
            const double a = std::abs(d[3 * r + c]);
            if (std::abs(a - 1) <= kTolerance && row < 0) row = r;
            else if (a > kTolerance) return std::nullopt;
        }
        if (row < 0 || taken[row]) return std::nullopt;
        taken[row] = true;
        perm[c] = {row, d[3 * row + c] > 0 ? 1.0 : -1.0};
    }
    return perm;
}

Status too_large(const char* what, double n) {
    return {ErrorCode::kTooLarge, std::string("a slice ") + what + " of " + std::to_string(uint64_t(n)) +
                                      " is above the limit"};
}

// The checks both cases share: extents fit uint32 and a slice fits kMaxSlicePixels.
Status check_size(const double extent[3]) {
    for (int i = 0; i < 3; ++i)
        if (!(extent[i] <= double(UINT32_MAX))) return too_large("extent", extent[i]);
    if (extent[0] * extent[1] > double(kMaxSlicePixels)) return too_large("pixel count", extent[0] * extent[1]);
    return Status::Ok();
}

void set_sizes(SliceGeometry& g, const double extent[3]) {
    g.width = uint32_t(extent[0]);
    g.height = uint32_t(extent[1]);
    g.count = uint32_t(extent[2]);
}

// Index planes: each display direction runs along one index axis, forwards or backwards.
Result<SliceGeometry> exact_geometry(const VolumeInfo& info, SliceAxis axis, const std::array<SignedAxis, 3>& perm) {
    SliceGeometry g;
    g.axis = axis;
    const uint32_t dims[3] = {info.dims.x, info.dims.y, info.dims.z};
    double* patient[3] = {g.right, g.down, g.normal};
    double* index[3] = {g.index_right, g.index_down, g.index_normal};
    double extent[3];
    const std::array<SignedAxis, 3> shown = display_axes(axis);
    for (int i = 0; i < 3; ++i) {
        int c = 0;
        while (perm[c].axis != shown[i].axis) ++c;
        const double step = shown[i].sign * perm[c].sign;  // +1: index c grows along the display
        extent[i] = dims[c];
        index[i][c] = step;
        g.index_corner[c] = step > 0 ? 0 : double(dims[c]) - 1;
        patient[i][shown[i].axis] = shown[i].sign * info.spacing[c];
    }
    WVOL_RETURN_IF_ERROR(check_size(extent));
    set_sizes(g, extent);
    for (int a = 0; a < 3; ++a) g.corner[a] = info.origin[a];
    for (int c = 0; c < 3; ++c) g.corner[perm[c].axis] += perm[c].sign * info.spacing[c] * g.index_corner[c];
    return g;
}

// The inverse of m (row-major 3x3), or nullopt when it is singular for its scale.
std::optional<std::array<double, 9>> inverse(const double m[9]) {
    const double c00 = m[4] * m[8] - m[5] * m[7], c01 = m[5] * m[6] - m[3] * m[8], c02 = m[3] * m[7] - m[4] * m[6];
    const double det = m[0] * c00 + m[1] * c01 + m[2] * c02;
    double scale = 1;
    for (int c = 0; c < 3; ++c) scale *= std::hypot(m[c], m[3 + c], m[6 + c]);
    if (!std::isfinite(det) || !(std::abs(det) > 1e-12 * scale)) return std::nullopt;
    const double k = 1 / det;
    return std::array<double, 9>{c00 * k, (m[2] * m[7] - m[1] * m[8]) * k, (m[1] * m[5] - m[2] * m[4]) * k,
                                 c01 * k, (m[0] * m[8] - m[2] * m[6]) * k, (m[2] * m[3] - m[0] * m[5]) * k,
                                 c02 * k, (m[1] * m[6] - m[0] * m[7]) * k, (m[0] * m[4] - m[1] * m[3]) * k};
}

void apply(const std::array<double, 9>& m, const double in[3], double out[3]) {
    for (int r = 0; r < 3; ++r) out[r] = m[3 * r] * in[0] + m[3 * r + 1] * in[1] + m[3 * r + 2] * in[2];
}

// Patient-aligned planes over the bounding box of the corner voxel centres, pixels and
// slice steps of the smallest spacing (finer would only interpolate more).
Result<SliceGeometry> resampled_geometry(const VolumeInfo& info, SliceAxis axis) {
    double m[9];  // index to patient, less the origin: direction * diag(spacing)
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) m[3 * r + c] = info.direction[3 * r + c] * info.spacing[c];
    const std::optional<std::array<double, 9>> inv = inverse(m);
    if (!inv) return Status(ErrorCode::kInvalidArgument, "the direction is singular");
    const uint32_t dims[3] = {info.dims.x, info.dims.y, info.dims.z};
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int k = 0; k < 8; ++k)
        for (int r = 0; r < 3; ++r) {
            double p = 0;
            for (int c = 0; c < 3; ++c) p += m[3 * r + c] * ((k >> c & 1) ? double(dims[c]) - 1 : 0);
            lo[r] = std::min(lo[r], p);
            hi[r] = std::max(hi[r], p);
        }
    const double h = std::min({info.spacing[0], info.spacing[1], info.spacing[2]});
    SliceGeometry g;
    g.axis = axis;
    g.resampled = true;
    double* patient[3] = {g.right, g.down, g.normal};
    double* index[3] = {g.index_right, g.index_down, g.index_normal};
    double extent[3];
    double corner[3] = {0, 0, 0};  // relative to the origin
    const std::array<SignedAxis, 3> shown = display_axes(axis);
    for (int i = 0; i < 3; ++i) {
        const int a = shown[i].axis;
        // The relative slack keeps a far corner that lies on the last pixel's centre.
        extent[i] = std::floor((hi[a] - lo[a]) / h * (1 + 1e-12)) + 1;
        corner[a] = shown[i].sign > 0 ? lo[a] : hi[a];
        patient[i][a] = shown[i].sign * h;
        apply(*inv, patient[i], index[i]);
    }
    WVOL_RETURN_IF_ERROR(check_size(extent));
    set_sizes(g, extent);
    apply(*inv, corner, g.index_corner);
    for (int a = 0; a < 3; ++a) g.corner[a] = info.origin[a] + corner[a];
    return g;
}

}  // namespace

const char* slice_axis_name(SliceAxis axis) {
    switch (axis) {
        case SliceAxis::kAxial: return "axial";
        case SliceAxis::kCoronal: return "coronal";
        case SliceAxis::kSagittal: return "sagittal";
    }
    return "?";
}

Result<SliceGeometry> slice_geometry(const VolumeInfo& info, SliceAxis axis) {
    if (uint8_t(axis) > 2) return Status(ErrorCode::kInvalidArgument, "unknown slice axis");
    for (double s : info.spacing)
        if (!(s > 0) || !std::isfinite(s))
            return Status(ErrorCode::kInvalidArgument, "spacing is not finite and positive");
    if (info.dims.count() == 0) return Status(ErrorCode::kInvalidArgument, "the volume is empty");
    const std::optional<std::array<SignedAxis, 3>> perm = signed_permutation(info.direction);
    return perm ? exact_geometry(info, axis, *perm) : resampled_geometry(info, axis);
}

}  // namespace wvol::render
