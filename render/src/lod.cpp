#include "lod.h"

#include <algorithm>
#include <cmath>

namespace wvol::render::detail {

bool LodState::plan(const Frame& f) {
    const Source& s = f.src;
    const RenderOptions& opt = f.opt;
    if (!opt.lod_blocks.empty())
        level = opt.lod_blocks;
    else
        level.assign(s.blocks(), uint8_t(opt.lod > 0 ? opt.lod : 0));
    voxel_px.assign(s.blocks(), 0.0f);
    const double voxel_mm = std::max({s.spacing[0], s.spacing[1], s.spacing[2]});
    // Pixels per mm at unit depth (perspective) or everywhere (orthographic).
    const double px_per_mm = double(opt.height) / (2 * double(f.half_h));
    const bool choose = opt.lod == kLodAuto && opt.lod_blocks.empty();
    if (!choose || opt.budget_ms <= 0) bias = 1, gain = 1, last_dir = 0;
    error_px = opt.lod_error * bias;
    double largest = 0, smallest = INFINITY;
    for (uint64_t b = 0; b < s.blocks(); ++b) {
        V3 lo, hi;
        f.block_box(s.grid.coords(b), lo, hi);
        double depth = INFINITY;
        for (int c = 0; c < 8; ++c) {
            const V3 p{float((c & 1 ? hi.x : lo.x) * s.spacing[0]),
                       float((c & 2 ? hi.y : lo.y) * s.spacing[1]),
                       float((c & 4 ? hi.z : lo.z) * s.spacing[2])};
            depth = std::min(depth, double(dot(p - f.eye, f.depth_axis)));
        }
        double px = INFINITY;
        if (f.ortho) {
            px = voxel_mm * px_per_mm;
        } else if (depth > 1e-3) {
            px = voxel_mm * px_per_mm / depth;
        }
        voxel_px[b] = float(std::min(px, 1e30));
        if (std::isfinite(px)) largest = std::max(largest, px), smallest = std::min(smallest, px);
        // The coarsest level whose averaged voxel (2^l voxels) stays within the budget.
        if (choose) level[b] = px * 4 <= error_px ? 2 : px * 2 <= error_px ? 1 : 0;
    }
    // Past this bias every block that can be is at level 2: coarsening further buys nothing.
    max_bias = std::max(1.0, 4 * largest / opt.lod_error * 1.01);
    // Below this bias no block is coarse: coarsening starts from here.
    min_bias = std::clamp(2 * smallest / opt.lod_error, 1.0, max_bias);
    return std::any_of(level.begin(), level.end(), [](uint8_t l) { return l > 0; });
}

void LodState::frame_took(const RenderOptions& opt, double seconds) {
    if (opt.lod != kLodAuto || !opt.lod_blocks.empty() || opt.budget_ms <= 0) return;
    // Aim a little under the budget and leave the bias alone over a wide band below the aim:
    // where blocks' footprints are alike (a front view) the plan changes for most of them at
    // once, and a narrow band would flip it between a frame too slow and one too fast.
    const double aim = 0.85 * opt.budget_ms / 1000, r = seconds / aim;
    const int dir = r > 1.15 ? 1 : r < 0.6 ? -1 : 0;
    if (dir == 0) return;
    // A multiplicative step, its exponent halved each time the direction turns (a
    // bisection in log bias) and grown back while it holds.
    gain = dir == -last_dir ? std::max(gain / 2, 0.125) : std::min(gain * 1.5, 1.0);
    last_dir = dir;
    bias = std::clamp(bias * std::pow(std::clamp(r, 0.25, 4.0), gain), 1.0, max_bias);
    // Below min_bias every block is at level 0, as at 1: coarsening starts at min_bias, and
    // refining past it lands on lod_error itself.
    if (dir > 0) bias = std::max(bias, min_bias);
    if (dir < 0 && bias < min_bias) bias = 1;
}

void LodState::build_ranges(const Source& s) {
    if (!jmin.empty() || s.blocks() == 0) return;
    // The widened ranges (+-1 around), joined like the plain ones.
    std::vector<float> wmin, wmax;
    join_ranges(s.grid, s.range_shift, s.cmin, s.cmax, 1, wmin, wmax);
    join_ranges(s.grid, s.range_shift, wmin, wmax, 0, jmin, jmax);
    range_shift = s.range_shift;
    tree.build(s.grid, range_shift, jmin, jmax);
}

void join_ranges(const BlockGrid& g, int range_shift, const std::vector<float>& cmin,
                 const std::vector<float>& cmax, int below, std::vector<float>& jmin, std::vector<float>& jmax) {
    jmin.resize(cmin.size());
    jmax.resize(cmax.size());
    // Units: cells (4 a block) or blocks.
    const uint32_t per = range_shift ? 4 : 1;
    const int64_t nx = int64_t(g.nx) * per, ny = int64_t(g.ny) * per, nz = int64_t(g.nz) * per;
    auto index = [&](int64_t x, int64_t y, int64_t z) {
        return range_shift ? size_t(g.cell_id(uint32_t(x), uint32_t(y), uint32_t(z)))
                           : size_t(g.id(uint32_t(x), uint32_t(y), uint32_t(z)));
    };
    for (uint64_t b = 0; b < g.count(); ++b) {
        const GridCoord o = g.coords(b);
        for (uint32_t c = 0; c < (range_shift ? kCellsPerBlock : 1u); ++c) {
            const GridCoord q = range_shift ? cell_in_block(c) : GridCoord{0, 0, 0};
            const int64_t cx = int64_t(per) * o.x + q.x, cy = int64_t(per) * o.y + q.y, cz = int64_t(per) * o.z + q.z;
            float mn = INFINITY, mx = -INFINITY;
            for (int64_t z = std::max<int64_t>(cz - below, 0); z <= std::min(cz + 1, nz - 1); ++z)
                for (int64_t y = std::max<int64_t>(cy - below, 0); y <= std::min(cy + 1, ny - 1); ++y)
                    for (int64_t x = std::max<int64_t>(cx - below, 0); x <= std::min(cx + 1, nx - 1); ++x) {
                        const size_t i = index(x, y, z);
                        mn = std::min(mn, cmin[i]);
                        mx = std::max(mx, cmax[i]);
                    }
            jmin[(b << range_shift) + c] = mn;
            jmax[(b << range_shift) + c] = mx;
        }
    }
}

}  // namespace wvol::render::detail
