// A coarse block's brick: the grid of its level's averages with two entries of apron on
// each side (level_grid.h says which field they hold).
#include <algorithm>
#include <bit>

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
    // No refinement from the entries, as level-0 bricks do from their voxels: it cost more
    // than the segments it saved (128² and 256², skin and bone).
    tag.shows = visible;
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
