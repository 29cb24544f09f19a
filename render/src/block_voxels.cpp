#include "block_voxels.h"

#include <algorithm>
#include <bit>

#include "level_grid.h"

namespace wvol::render::detail {
namespace {

// F_level at block b's voxels.
void expand(const Source& s, Worker& w, uint64_t b, int level, float* out) {
    float grid[10 * 10 * 10];
    gather_level_grid(s, w, b, level, 1, grid);
    expand_block(grid, level, out);
}

// `dst`'s voxels in the cells of `cells` pulled towards F_m by W_m, m from the block's
// level + 1 up (level_grid.h's V).
void join_coarser(const Source& s, Worker& w, uint64_t b, const Neighbourhood& around, uint64_t cells,
                  float* dst) {
    constexpr int e = int(kBlockEdge);
    float field[kBlockVoxels], weight[kBlockVoxels];
    for (int m = around.own + 1; m <= around.coarsest; ++m) {
        const uint64_t near = cells & around.cells_within(m);
        if (!near || !around.weights(m, int(kBlockEdge), weight)) continue;
        expand(s, w, b, m, field);
        for (uint64_t c = near; c; c &= c - 1) {
            const GridCoord q = cell_in_block(uint32_t(std::countr_zero(c)));
            for (uint32_t z = 4 * q.z; z < 4 * q.z + 4; ++z)
                for (uint32_t y = 4 * q.y; y < 4 * q.y + 4; ++y)
                    for (uint32_t x = 4 * q.x; x < 4 * q.x + 4; ++x) {
                        const size_t i = (size_t(z) * e + y) * e + x;
                        dst[i] += weight[i] * (field[i] - dst[i]);
                    }
        }
    }
}

void count_block(Worker& w) {
    ++w.stats.blocks_decoded;
    ++w.stats.blocks_at_level[0];
}

}  // namespace

const float* block_voxels(const Frame& f, const LodPlan& lod, Worker& w, uint64_t b, uint64_t need) {
    const Source& s = f.src;
    const auto [line, claimed] = w.voxels.access(b);
    float* dst = w.voxels.line(line).v;
    uint64_t& have = w.voxels.tag(line);
    uint64_t missing = need & ~have;
    if (!missing) return dst;
    const Neighbourhood around(s, lod, b);
    if (around.own > 0) {
        // A coarse block lends its voxels to finer neighbours' bricks: V at its voxels
        // (its averages are counted, the block where its brick is made).
        expand(s, w, b, around.own, dst);
        join_coarser(s, w, b, around, ~uint64_t(0), dst);
        have = ~uint64_t(0);
        return dst;
    }
    if (claimed && s.bmin[b] == s.bmax[b]) {
        std::fill(dst, dst + kBlockVoxels, s.bmin[b]);
        missing = ~uint64_t(0);
    } else {
        if (have == 0) count_block(w);
        count_decoded_cells(w.stats, 0, uint64_t(std::popcount(missing)));
        s.cells(b, missing, dst);
    }
    have |= missing;
    if (around.coarsest > 0) join_coarser(s, w, b, around, missing, dst);
    return dst;
}

}  // namespace wvol::render::detail
