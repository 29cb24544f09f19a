#include "lod.h"

#include <algorithm>
#include <cmath>

namespace wvol::render::detail {
namespace {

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
    std::vector<float> cmin(s.cmin.size()), cmax(s.cmax.size());
    for (uint64_t b = 0; b < s.blocks(); ++b) {
        const GridCoord o = s.grid.coords(b);
        for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
            const GridCoord q = cell_in_block(c);
            widened_range(s, 4 * int64_t(o.x) + q.x, 4 * int64_t(o.y) + q.y, 4 * int64_t(o.z) + q.z,
                          cmin[b * kCellsPerBlock + c], cmax[b * kCellsPerBlock + c]);
        }
    }
    join_cell_ranges(s.grid, cmin, cmax, jmin, jmax);
    tree.build(s.grid, jmin, jmax);
}

void join_cell_ranges(const BlockGrid& g, const std::vector<float>& cmin, const std::vector<float>& cmax,
                      std::vector<float>& jmin, std::vector<float>& jmax) {
    jmin.resize(cmin.size());
    jmax.resize(cmax.size());
    const uint32_t ncx = g.nx * 4, ncy = g.ny * 4, ncz = g.nz * 4;
    for (uint64_t b = 0; b < g.count(); ++b) {
        const GridCoord o = g.coords(b);
        for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
            const GridCoord q = cell_in_block(c);
            const uint32_t cx = 4 * o.x + q.x, cy = 4 * o.y + q.y, cz = 4 * o.z + q.z;
            float mn = INFINITY, mx = -INFINITY;
            for (uint32_t z = cz; z < std::min(cz + 2, ncz); ++z)
                for (uint32_t y = cy; y < std::min(cy + 2, ncy); ++y)
                    for (uint32_t x = cx; x < std::min(cx + 2, ncx); ++x) {
                        const size_t i = size_t(g.cell_id(x, y, z));
                        mn = std::min(mn, cmin[i]);
                        mx = std::max(mx, cmax[i]);
                    }
            jmin[b * kCellsPerBlock + c] = mn;
            jmax[b * kCellsPerBlock + c] = mx;
        }
    }
}

}  // namespace wvol::render::detail
