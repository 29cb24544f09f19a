#include "brick.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

#include "block_voxels.h"

namespace wvol::render::detail {
namespace {

// Cells needed around the block, local cell coordinates -1 .. 4 (index + 1): the visible
// ones dilated by one upwards.
struct NeededCells {
    bool at[6][6][6] = {};
    explicit NeededCells(uint64_t visible) {
        for (uint64_t v = visible; v; v &= v - 1) {
            const GridCoord c = cell_in_block(uint32_t(std::countr_zero(v)));
            for (uint32_t z = c.z; z <= c.z + 2; ++z)
                for (uint32_t y = c.y; y <= c.y + 2; ++y)
                    for (uint32_t x = c.x; x <= c.x + 2; ++x) at[z][y][x] = true;
        }
    }
    // Those inside the neighbour at offset o (each -1, 0 or 1), as its cell mask.
    uint64_t in_neighbour(const int o[3]) const {
        int lo[3], hi[3];
        for (int a = 0; a < 3; ++a) {
            lo[a] = o[a] < 0 ? 3 : 0;
            hi[a] = o[a] > 0 ? 0 : 3;
        }
        uint64_t mask = 0;
        for (int z = lo[2]; z <= hi[2]; ++z)
            for (int y = lo[1]; y <= hi[1]; ++y)
                for (int x = lo[0]; x <= hi[0]; ++x)
                    if (at[z + 4 * o[2] + 1][y + 4 * o[1] + 1][x + 4 * o[0] + 1])
                        mask |= uint64_t(1) << cell_index(uint32_t(x), uint32_t(y), uint32_t(z));
        return mask;
    }
};

// Per axis, for brick index i: the block offset (-1, 0, 1) and the voxel in that block,
// after clamping to the volume (beyond its edges the edge voxels repeat).
struct ApronMap {
    int8_t nb[3][kBrick], vox[3][kBrick];
    ApronMap(GridCoord origin, const Dims& d) {
        constexpr int e = int(kBlockEdge);
        const uint32_t base[3] = {origin.x, origin.y, origin.z}, dim[3] = {d.x, d.y, d.z};
        for (int a = 0; a < 3; ++a)
            for (int i = 0; i < kBrick; ++i) {
                const int g = std::clamp(int(base[a]) + i - kApronLo, 0, int(dim[a]) - 1);
                nb[a][i] = int8_t(g / e - int(base[a]) / e);
                vox[a][i] = int8_t(g % e);
            }
    }
};

// The 27 neighbours' voxels (null where none is needed or the volume ends).
using Neighbours = const float* [3][3][3];

void decode_neighbours(const Frame& f, const LodPlan& lod, Worker& w, GridCoord bc, const NeededCells& need,
                       Neighbours& blocks) {
    const BlockGrid& g = f.src.grid;
    const uint32_t nbk[3] = {g.nx, g.ny, g.nz}, c[3] = {bc.x, bc.y, bc.z};
    w.voxels.begin_scope();  // the 27 pointers below are read together
    for (int oz = -1; oz <= 1; ++oz)
        for (int oy = -1; oy <= 1; ++oy)
            for (int ox = -1; ox <= 1; ++ox) {
                const int o[3] = {ox, oy, oz};
                bool inside = true;
                for (int a = 0; a < 3; ++a)
                    inside = inside && int(c[a]) + o[a] >= 0 && int(c[a]) + o[a] < int(nbk[a]);
                blocks[oz + 1][oy + 1][ox + 1] = nullptr;
                if (!inside) continue;
                const uint64_t mask = need.in_neighbour(o);
                if (mask)
                    blocks[oz + 1][oy + 1][ox + 1] =
                        block_voxels(f, lod, w, g.id(bc.x + ox, bc.y + oy, bc.z + oz), mask);
            }
}

// The brick's rows: the middle 16 voxels from one block where no clamping applies.
void assemble(const ApronMap& m, const Neighbours& blocks, float* brick) {
    constexpr int e = int(kBlockEdge);
    static const float kZeros[kBlockVoxels] = {};
    const bool plain_x = m.nb[0][1] == 0 && m.vox[0][1] == 0 && m.nb[0][e] == 0 && m.vox[0][e] == e - 1;
    for (int k = 0; k < kBrick; ++k)
        for (int j = 0; j < kBrick; ++j) {
            const float* rows[3];
            for (int ox = 0; ox < 3; ++ox) {
                const float* blk = blocks[m.nb[2][k] + 1][m.nb[1][j] + 1][ox];
                rows[ox] = (blk ? blk : kZeros) + (size_t(m.vox[2][k]) * e + size_t(m.vox[1][j])) * e;
            }
            float* row = brick + (size_t(k) * kBrick + j) * kBrick;
            if (plain_x) {
                row[0] = rows[m.nb[0][0] + 1][m.vox[0][0]];
                std::memcpy(row + 1, rows[1], e * sizeof(float));
                for (int i = e + 1; i < kBrick; ++i) row[i] = rows[m.nb[0][i] + 1][m.vox[0][i]];
            } else {
                for (int i = 0; i < kBrick; ++i) row[i] = rows[m.nb[0][i] + 1][m.vox[0][i]];
            }
        }
}

// The cell ranges over-cover what a cell's samples read (eight cells for 5^3 voxels);
// the decoded voxels settle it for the candidates.
uint64_t cells_that_show(const TfTable& lut, const float* brick, uint64_t visible) {
    uint64_t shows = 0;
    for (uint64_t v = visible; v; v &= v - 1) {
        const int c = std::countr_zero(v);
        const GridCoord q = cell_in_block(uint32_t(c));
        const int cx = kApronLo + 4 * int(q.x), cy = kApronLo + 4 * int(q.y), cz = kApronLo + 4 * int(q.z);
        float mn = INFINITY, mx = -INFINITY;
        for (int z = cz; z < cz + 5; ++z)
            for (int y = cy; y < cy + 5; ++y) {
                const float* row = brick + (size_t(z) * kBrick + y) * kBrick + cx;
                for (int x = 0; x < 5; ++x) {
                    mn = std::min(mn, row[x]);
                    mx = std::max(mx, row[x]);
                }
            }
        if (lut.visible(mn, mx)) shows |= uint64_t(1) << c;
    }
    return shows;
}

}  // namespace

// Four corners at a time: their four differences as vectors along x, transposed into
// (dx, dy, dz, value) quads.
void fill_cell_corners(const float* brick, float* corners, int c) {
    const GridCoord q = cell_in_block(uint32_t(c));
    const int cx = 4 * int(q.x), cy = 4 * int(q.y), cz = 4 * int(q.z);
    constexpr ptrdiff_t sy = kBrick, sz = ptrdiff_t(kBrick) * kBrick;
    for (int z = cz; z <= cz + 4; ++z)
        for (int y = cy; y <= cy + 4; ++y) {
            const float* v = brick + ((z + kApronLo) * sz + (y + kApronLo) * sy + kApronLo) + cx;
            float* g = corners + ((size_t(z) * kCornerSide + y) * kCornerSide + cx) * 4;
            const F4 dx = load4(v + 1) - load4(v - 1), dy = load4(v + sy) - load4(v - sy);
            const F4 dz = load4(v + sz) - load4(v - sz), val = load4(v);
            const F4 t0 = __builtin_shufflevector(dx, dy, 0, 4, 1, 5),
                     t1 = __builtin_shufflevector(dx, dy, 2, 6, 3, 7);
            const F4 t2 = __builtin_shufflevector(dz, val, 0, 4, 1, 5),
                     t3 = __builtin_shufflevector(dz, val, 2, 6, 3, 7);
            const F4 out[4] = {
                __builtin_shufflevector(t0, t2, 0, 1, 4, 5), __builtin_shufflevector(t0, t2, 2, 3, 6, 7),
                __builtin_shufflevector(t1, t3, 0, 1, 4, 5), __builtin_shufflevector(t1, t3, 2, 3, 6, 7)};
            std::memcpy(g, out, sizeof out);
            const F4 last = {v[5] - v[3], v[4 + sy] - v[4 - sy], v[4 + sz] - v[4 - sz], v[4]};
            std::memcpy(g + 16, &last, sizeof last);
        }
}

uint32_t make_brick(const Frame& f, const LodPlan& lod, Worker& w, uint64_t b, uint64_t visible) {
    const auto [line, claimed] = w.bricks.access(b);
    if (!claimed) return line;
    float* brick = w.bricks.line(line).voxels;
    const BlockGrid& g = f.src.grid;
    Neighbours blocks;
    decode_neighbours(f, lod, w, g.coords(b), NeededCells(visible), blocks);
    assemble(ApronMap(g.origin(b), g.dims), blocks, brick);
    w.bricks.tag(line).shows = cells_that_show(f.lut, brick, visible);
    if (lod.level) join_corner_gradients(f, lod, w, b, line);
    return line;
}

}  // namespace wvol::render::detail
