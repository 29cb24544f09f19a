// A coarse block's brick: the grid of its level's averages with two entries of apron on
// each side (level_grid.h says which field they hold).
#include <algorithm>
#include <bit>
#include <cmath>

#include "brick.h"
#include "level_grid.h"

namespace wvol::render::detail {
namespace {

// A level-1 block's entries pulled towards F_2 by W_2 where a level-2 block is near.
void join_level2(const Source& s, const LodPlan& lod, Worker& w, uint64_t b, float* entries) {
    const Neighbourhood around(s, lod, b);
    if (around.coarsest < 2) return;
    float grid2[8 * 8 * 8], f2[12 * 12 * 12];
    gather_level_grid(s, w, b, 2, 2, grid2);
    level2_at_level1(grid2, f2);
    size_t i = 0;
    for (int z = -2; z < 10; ++z)
        for (int y = -2; y < 10; ++y)
            for (int x = -2; x < 10; ++x, ++i) {
                const float wt = around.weight(2, 2 * float(x) + 0.5f, 2 * float(y) + 0.5f, 2 * float(z) + 0.5f);
                if (wt > 0) entries[i] += wt * (f2[i] - entries[i]);
            }
}

// The visible cells whose samples' values (the entries per q + 1 .. per q + per + 2 on each
// axis around cell q) the transfer function can show: the cell ranges over-cover what
// coarse samples read. Window minima and maxima are taken along x, then y, then z.
uint64_t coarse_cells_that_show(const TfTable& lut, const float* e, int level, uint64_t visible) {
    const int side = coarse_side(level), per = 4 >> level, len = per + 2;
    float mn_x[12 * 12 * 4], mx_x[12 * 12 * 4], mn_y[12 * 4 * 4], mx_y[12 * 4 * 4];
    for (int r = 0; r < side * side; ++r)
        for (int q = 0; q < 4; ++q) {
            const float* v = e + r * side + per * q + 1;
            float mn = v[0], mx = v[0];
            for (int i = 1; i < len; ++i) mn = std::min(mn, v[i]), mx = std::max(mx, v[i]);
            mn_x[r * 4 + q] = mn;
            mx_x[r * 4 + q] = mx;
        }
    for (int z = 0; z < side; ++z)
        for (int qy = 0; qy < 4; ++qy)
            for (int qx = 0; qx < 4; ++qx) {
                float mn = INFINITY, mx = -INFINITY;
                for (int y = per * qy + 1; y < per * qy + 1 + len; ++y) {
                    mn = std::min(mn, mn_x[(z * side + y) * 4 + qx]);
                    mx = std::max(mx, mx_x[(z * side + y) * 4 + qx]);
                }
                mn_y[(z * 4 + qy) * 4 + qx] = mn;
                mx_y[(z * 4 + qy) * 4 + qx] = mx;
            }
    uint64_t shows = 0;
    for (uint64_t v = visible; v; v &= v - 1) {
        const int c = std::countr_zero(v);
        const GridCoord q = cell_in_block(uint32_t(c));
        float mn = INFINITY, mx = -INFINITY;
        for (int z = per * int(q.z) + 1; z < per * int(q.z) + 1 + len; ++z) {
            mn = std::min(mn, mn_y[(z * 4 + int(q.y)) * 4 + int(q.x)]);
            mx = std::max(mx, mx_y[(z * 4 + int(q.y)) * 4 + int(q.x)]);
        }
        if (lut.visible(mn, mx)) shows |= uint64_t(1) << c;
    }
    return shows;
}

}  // namespace

uint32_t make_coarse_brick(const Frame& f, const LodPlan& lod, Worker& w, uint64_t b, uint64_t visible) {
    const auto [line, claimed] = w.bricks.access(b);
    if (!claimed) return line;
    const int level = lod.level[b];
    ++w.stats.blocks_decoded;
    ++w.stats.blocks_at_level[level];
    w.stats.lod_footprint_px = std::max(w.stats.lod_footprint_px, double(lod.voxel_px[b]) * (1 << level));
    float* e = w.bricks.line(line).voxels;
    // At steps over a voxel a ray's last point can lie a coarse voxel past a face: then
    // every neighbour is read.
    gather_level_grid(f.src, w, b, level, 2, e, f.opt.step <= 1 ? visible : ~uint64_t(0));
    if (level == 1) join_level2(f.src, lod, w, b, e);
    BrickTag& tag = w.bricks.tag(line);
    tag.corners_ready = 0;
    tag.shows = coarse_cells_that_show(f.lut, e, level, visible);
    return line;
}

void join_corner_gradients(const Frame& f, const LodPlan& lod, Worker& w, uint64_t b, uint32_t line) {
    const Neighbourhood around(f.src, lod, b);
    if (around.own > 0 || around.coarsest == 0) return;
    Brick& brick = w.bricks.line(line);
    BrickTag& tag = w.bricks.tag(line);
    for (uint64_t c = tag.shows; c; c &= c - 1) fill_cell_corners(brick.voxels, brick.corners, std::countr_zero(c));
    tag.corners_ready = tag.shows;
    constexpr int cs = kCornerSide;
    constexpr size_t plane = size_t(cs) * cs * cs;
    static thread_local float field[3 * plane], weight[plane];
    for (int m = 1; m <= around.coarsest; ++m) {
        if (!around.weights(m, cs, weight)) continue;
        level_gradient_at_corners(f.src, w, b, m, field);
        for (size_t i = 0; i < plane; ++i) {
            const float wt = weight[i];
            if (wt <= 0) continue;
            float* g = brick.corners + i * 4;
            for (int a = 0; a < 3; ++a) g[a] += wt * (field[size_t(a) * plane + i] - g[a]);
        }
    }
}

}  // namespace wvol::render::detail
