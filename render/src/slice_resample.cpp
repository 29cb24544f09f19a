// Resampled slices: the direction is oblique, so a patient-aligned plane cuts the voxel
// grid at an angle. Each pixel is a trilinear sample at its continuous voxel index. Three
// passes: mark the cells the samples read, decode each marked cell once, then sample.
#include <cmath>
#include <limits>

#include "slice_cells.h"
#include "slice_internal.h"

namespace wvol::render::detail {
namespace {

// A resampled slice's decoded cells, 256 bytes each, are held at once: 2^22 are 1 GiB.
// An oblique plane through a volume of 2^34 voxels (the codec's default limit) reads
// about 2 million.
constexpr uint64_t kMaxCells = uint64_t(1) << 22;

// Samples this close outside the outermost voxel centres (in voxels) count as inside:
// the plane's corners are computed, and a far corner of the volume on a pixel centre
// must not fall out by rounding.
constexpr double kEdge = 1e-7;

// The 2^3 voxels a trilinear sample reads: i0 and i1 along each axis (i1 = i0 + 1, or
// i0 on an axis one voxel long), and the weight f of i1.
struct Footprint {
    uint32_t i0[3], i1[3];
    double f[3];
};

// The footprint of the sample at continuous index q; false outside the volume. Both the
// marking and the sampling pass call this, so they agree on every cell.
bool footprint(const double q[3], const uint32_t dims[3], Footprint& fp) {
    for (int a = 0; a < 3; ++a) {
        const double last = double(dims[a]) - 1;
        if (!(q[a] >= -kEdge && q[a] <= last + kEdge)) return false;
        const double x = std::clamp(q[a], 0.0, last);
        const uint32_t i = std::min(uint32_t(x), dims[a] >= 2 ? dims[a] - 2 : 0);
        fp.i0[a] = i;
        fp.i1[a] = std::min(i + 1, dims[a] - 1);
        fp.f[a] = x - double(i);
    }
    return true;
}

// The cells of a footprint: [c0, c1] along each axis, c1 - c0 at most 1.
struct CellSpan {
    uint32_t c0[3], c1[3];
    bool operator==(const CellSpan&) const = default;
};
CellSpan cell_span(const Footprint& fp) {
    return {{fp.i0[0] >> 2, fp.i0[1] >> 2, fp.i0[2] >> 2}, {fp.i1[0] >> 2, fp.i1[1] >> 2, fp.i1[2] >> 2}};
}

// Continuous index of pixel (u, v) of the slice whose corner pixel is at q0.
void pixel_index(const SliceGeometry& g, const double q0[3], uint32_t u, uint32_t v, double q[3]) {
    for (int a = 0; a < 3; ++a) q[a] = q0[a] + double(u) * g.index_right[a] + double(v) * g.index_down[a];
}

// The cells the plane can read: its corners' index range (an affine image of a
// rectangle reaches its extremes at the corners), widened by a voxel for rounding.
CellBox plane_cells(const SliceGeometry& g, const double q0[3], const uint32_t dims[3]) {
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int k = 0; k < 4; ++k) {
        double q[3];
        pixel_index(g, q0, (k & 1) ? g.width - 1 : 0, (k & 2) ? g.height - 1 : 0, q);
        for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], q[a]), hi[a] = std::max(hi[a], q[a]);
    }
    CellBox box;
    for (int a = 0; a < 3; ++a) {
        const double last = double(dims[a]) - 1;
        const uint32_t i0 = uint32_t(std::clamp(std::floor(lo[a]) - 1, 0.0, last));
        const uint32_t i1 = uint32_t(std::clamp(std::ceil(hi[a]) + 1, 0.0, last));
        box.lo[a] = i0 >> 2;
        box.n[a] = (i1 >> 2) - box.lo[a] + 1;
    }
    return box;
}

// Pass 1: marks the cells every sample of rows [v0, v1) reads.
void mark_rows(const SliceGeometry& g, const double q0[3], const uint32_t dims[3], uint32_t v0, uint32_t v1,
               PlaneCells& cells) {
    for (uint32_t v = v0; v < v1; ++v) {
        CellSpan last{};
        bool have_last = false;
        for (uint32_t u = 0; u < g.width; ++u) {
            double q[3];
            Footprint fp;
            pixel_index(g, q0, u, v, q);
            if (!footprint(q, dims, fp)) continue;
            const CellSpan s = cell_span(fp);
            if (have_last && s == last) continue;  // neighbouring pixels mostly share cells
            last = s;
            have_last = true;
            for (uint32_t cz = s.c0[2]; cz <= s.c1[2]; ++cz)
                for (uint32_t cy = s.c0[1]; cy <= s.c1[1]; ++cy)
                    for (uint32_t cx = s.c0[0]; cx <= s.c1[0]; ++cx) cells.mark(cx, cy, cz);
        }
    }
}

// The values of the (up to 2^3) cells of one span, looked up once per span.
class SpanValues {
public:
    explicit SpanValues(const PlaneCells& cells) : cells_(cells) {}
    void set(const CellSpan& s) {
        if (valid_ && s == span_) return;
        span_ = s;
        valid_ = true;
        for (uint32_t dz = 0; dz <= s.c1[2] - s.c0[2]; ++dz)
            for (uint32_t dy = 0; dy <= s.c1[1] - s.c0[1]; ++dy)
                for (uint32_t dx = 0; dx <= s.c1[0] - s.c0[0]; ++dx)
                    cell_[dz][dy][dx] = cells_.values(s.c0[0] + dx, s.c0[1] + dy, s.c0[2] + dz);
    }
    // Voxel (x, y, z), which lies in the span.
    double at(uint32_t x, uint32_t y, uint32_t z) const {
        const float* c = cell_[(z >> 2) - span_.c0[2]][(y >> 2) - span_.c0[1]][(x >> 2) - span_.c0[0]];
        return c[(x & 3) + 4 * (y & 3) + 16 * (z & 3)];
    }

private:
    const PlaneCells& cells_;
    CellSpan span_{};
    bool valid_ = false;
    const float* cell_[2][2][2] = {};
};

double lerp(double a, double b, double f) { return a + (b - a) * f; }

double trilinear(const SpanValues& s, const Footprint& fp) {
    const uint32_t *i0 = fp.i0, *i1 = fp.i1;
    const double c00 = lerp(s.at(i0[0], i0[1], i0[2]), s.at(i1[0], i0[1], i0[2]), fp.f[0]);
    const double c10 = lerp(s.at(i0[0], i1[1], i0[2]), s.at(i1[0], i1[1], i0[2]), fp.f[0]);
    const double c01 = lerp(s.at(i0[0], i0[1], i1[2]), s.at(i1[0], i0[1], i1[2]), fp.f[0]);
    const double c11 = lerp(s.at(i0[0], i1[1], i1[2]), s.at(i1[0], i1[1], i1[2]), fp.f[0]);
    return lerp(lerp(c00, c10, fp.f[1]), lerp(c01, c11, fp.f[1]), fp.f[2]);
}

// Pass 3: samples rows [v0, v1) into the image.
void sample_rows(const SliceGeometry& g, const double q0[3], const uint32_t dims[3], uint32_t v0, uint32_t v1,
                 const PlaneCells& cells, float* image) {
    SpanValues span(cells);
    for (uint32_t v = v0; v < v1; ++v) {
        float* out = image + uint64_t(v) * g.width;
        for (uint32_t u = 0; u < g.width; ++u) {
            double q[3];
            Footprint fp;
            pixel_index(g, q0, u, v, q);
            if (!footprint(q, dims, fp)) {
                out[u] = std::numeric_limits<float>::quiet_NaN();
                continue;
            }
            span.set(cell_span(fp));
            out[u] = float(trilinear(span, fp));
        }
    }
}

}  // namespace

Result<SliceImage> resampled_slice(const CompressedVolume& v, const SliceGeometry& g, uint32_t index, int threads) {
    const Dims& d = v.info().dims;
    const uint32_t dims[3] = {d.x, d.y, d.z};
    double q0[3];  // continuous index of pixel (0, 0) of this slice
    for (int a = 0; a < 3; ++a) q0[a] = g.index_corner[a] + double(index) * g.index_normal[a];
    PlaneCells cells(plane_cells(g, q0, dims));
    // Rows in parts of at least 16: a row costs microseconds, a thread's start about ten.
    parallel_ranges(g.height, threads, 16, [&](uint64_t v0, uint64_t v1) {
        mark_rows(g, q0, dims, uint32_t(v0), uint32_t(v1), cells);
    });
    WVOL_RETURN_IF_ERROR(cells.decode(v, kMaxCells, threads));
    SliceImage img;
    img.width = g.width;
    img.height = g.height;
    img.values.resize(uint64_t(g.width) * g.height);
    parallel_ranges(g.height, threads, 16, [&](uint64_t v0, uint64_t v1) {
        sample_rows(g, q0, dims, uint32_t(v0), uint32_t(v1), cells, img.values.data());
    });
    img.cells_decoded = cells.size();
    return img;
}

}  // namespace wvol::render::detail
