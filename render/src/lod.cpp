#include "lod.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace wvol::render::detail {
namespace {

// Level-of-detail expansion, per axis: voxel i of a block at level l lies at (i + 0.5) / 2^l
// - 0.5 in the grid of its level's averages (their centres), between -0.375 and n - 0.625
// for n = 16 >> l. In the padded grid it blends entries i0 and i0 + 1 with weight f on the
// second.
struct LodAxis {
    uint8_t i0[kBlockEdge];
    float f[kBlockEdge];
};

const LodAxis& lod_axis(int level) {
    static const std::array<LodAxis, 2> axes = [] {
        std::array<LodAxis, 2> a{};
        for (int l = 1; l <= 2; ++l)
            for (uint32_t i = 0; i < kBlockEdge; ++i) {
                const float u = (float(i) + 0.5f) / float(1 << l) + 0.5f;  // padded coordinate
                a[size_t(l - 1)].i0[i] = uint8_t(u);
                a[size_t(l - 1)].f[i] = u - float(int(u));
            }
        return a;
    }();
    return axes[size_t(level - 1)];
}

// Cells' widened range: cells (cx, cy, cz) +-1 (cell units), clipped to the grid.
void widened_range(const Source& s, int64_t cx, int64_t cy, int64_t cz, float& mn, float& mx) {
    const int64_t ncx = int64_t(s.grid.nx) * 4, ncy = int64_t(s.grid.ny) * 4, ncz = int64_t(s.grid.nz) * 4;
    mn = INFINITY;
    mx = -INFINITY;
    for (int64_t z = std::max<int64_t>(cz - 1, 0); z <= std::min(cz + 1, ncz - 1); ++z)
        for (int64_t y = std::max<int64_t>(cy - 1, 0); y <= std::min(cy + 1, ncy - 1); ++y)
            for (int64_t x = std::max<int64_t>(cx - 1, 0); x <= std::min(cx + 1, ncx - 1); ++x) {
                const size_t i = size_t(s.grid.cell_id(uint32_t(x), uint32_t(y), uint32_t(z)));
                mn = std::min(mn, s.cmin[i]);
                mx = std::max(mx, s.cmax[i]);
            }
}

}  // namespace

void expand_block(const float* padded, int level, float* block_out) {
    constexpr int e = int(kBlockEdge);
    const LodAxis& ax = lod_axis(level);
    const int m = (e >> level) + 2;
    float along_x[10 * 10 * e], along_xy[10 * e * e];
    for (int r = 0; r < m * m; ++r) {
        const float* row = padded + r * m;
        for (int x = 0; x < e; ++x) {
            const int i = ax.i0[x];
            along_x[r * e + x] = row[i] + ax.f[x] * (row[i + 1] - row[i]);
        }
    }
    for (int z = 0; z < m; ++z)
        for (int y = 0; y < e; ++y) {
            const float* a = along_x + (z * m + ax.i0[y]) * e;
            const float* b = a + e;
            float* o = along_xy + (z * e + y) * e;
            for (int x = 0; x < e; ++x) o[x] = a[x] + ax.f[y] * (b[x] - a[x]);
        }
    for (int z = 0; z < e; ++z) {
        const float* a = along_xy + ax.i0[z] * e * e;
        const float* b = a + e * e;
        float* o = block_out + z * e * e;
        for (int k = 0; k < e * e; ++k) o[k] = a[k] + ax.f[z] * (b[k] - a[k]);
    }
}

bool LodState::plan(const Frame& f) {
    const Source& s = f.src;
    const RenderOptions& opt = f.opt;
    level.assign(s.blocks(), uint8_t(opt.lod > 0 ? opt.lod : 0));
    voxel_px.assign(s.blocks(), 0.0f);
    const double voxel_mm = std::max({s.spacing[0], s.spacing[1], s.spacing[2]});
    // Pixels per mm at unit depth (perspective) or everywhere (orthographic).
    const double px_per_mm = double(opt.height) / (2 * double(f.half_h));
    for (uint64_t b = 0; b < s.blocks(); ++b) {
        V3 lo, hi;
        f.block_box(s.grid.coords(b), lo, hi);
        double depth = INFINITY;
        for (int c = 0; c < 8; ++c) {
            const V3 p{float((c & 1 ? hi.x : lo.x) * s.spacing[0]),
                       float((c & 2 ? hi.y : lo.y) * s.spacing[1]),
                       float((c & 4 ? hi.z : lo.z) * s.spacing[2])};
            depth = std::min(depth, double(dot(p - f.eye, f.fwd)));
        }
        double px = INFINITY;
        if (f.ortho) {
            px = voxel_mm * px_per_mm;
        } else if (depth > 1e-3) {
            px = voxel_mm * px_per_mm / depth;
        }
        voxel_px[b] = float(std::min(px, 1e30));
        // Level 1 is skipped: its averages cost more to decode and expand than the voxels
        // they replace (bench/RESULTS.md, "Levels of detail": 1.1-1.4x level 0's frame time).
        if (opt.lod == kLodAuto) level[b] = px * 4 <= opt.lod_error ? 2 : 0;
    }
    return std::any_of(level.begin(), level.end(), [](uint8_t l) { return l > 0; });
}

void LodState::build_ranges(const Source& s) {
    if (!cmin.empty() || s.blocks() == 0) return;
    cmin.resize(s.cmin.size());
    cmax.resize(s.cmax.size());
    for (uint64_t b = 0; b < s.blocks(); ++b) {
        const GridCoord o = s.grid.coords(b);
        for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
            const GridCoord q = cell_in_block(c);
            widened_range(s, 4 * int64_t(o.x) + q.x, 4 * int64_t(o.y) + q.y, 4 * int64_t(o.z) + q.z,
                          cmin[b * kCellsPerBlock + c], cmax[b * kCellsPerBlock + c]);
        }
    }
    tree.build(s, 1);
}

}  // namespace wvol::render::detail
