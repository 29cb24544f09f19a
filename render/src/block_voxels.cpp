#include "block_voxels.h"

#include <algorithm>
#include <bit>

namespace wvol::render::detail {
namespace {

// Decode work: n cells at `level`, of 64, 8 or 1 coefficients each.
void count_cells(RenderStats& st, int level, uint64_t n) {
    st.cells_decoded += n;
    st.cells_at_level[level] += n;
    st.coefficients_decoded += (uint64_t(64) >> (3 * level)) * n;
}

// decode(c) for each cell c in `missing`, lowest first, counted at `level`.
template <class Decode>
void decode_cells(RenderStats& st, int level, uint64_t missing, Decode decode) {
    count_cells(st, level, uint64_t(std::popcount(missing)));
    for (; missing; missing &= missing - 1) decode(std::countr_zero(missing));
}

// Block b's averages at `level` (1 or 2), at least those of the cells in `need`, decoded
// once per frame and thread while cached. Level 2 decodes the whole block (64
// coefficients); level 1 the cells asked for (8 each), as a neighbour lends only a face.
const float* averages(const Source& s, Worker& w, uint64_t b, int level, uint64_t need) {
    const uint32_t line = w.averages.access(2 * b + uint64_t(level - 1)).line;
    float* out = w.averages.line(line).v;
    uint64_t& have = w.averages.tag(line);
    uint64_t missing = need & ~have;
    if (!missing) return out;
    if (level == 2) {
        s.coarse_block(b, 2, out);
        have = ~uint64_t(0);
        count_cells(w.stats, 2, kCellsPerBlock);
        return out;
    }
    have |= missing;
    decode_cells(w.stats, 1, missing, [&](int c) { s.level1_cell(b, c, out); });
    return out;
}

// The cells of a block at the face, edge or corner it shares with its neighbour at
// offset o (each -1, 0 or 1).
uint64_t cells_facing(const int o[3]) {
    uint64_t cells = 0;
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        const GridCoord g = cell_in_block(c);
        const int q[3] = {int(g.x), int(g.y), int(g.z)};
        bool near = true;
        for (int a = 0; a < 3; ++a) near = near && (o[a] == 0 || q[a] == (o[a] < 0 ? 3 : 0));
        if (near) cells |= uint64_t(1) << c;
    }
    return cells;
}

// Block b at `level` into `dst`: its averages padded with its neighbours' (at the same
// level), so the blend runs on across faces as over one grid of averages, with no flat
// rim at faces.
void expand_coarse(const Source& s, Worker& w, uint64_t b, int level, float* dst) {
    const int n = int(kBlockEdge >> level), m = n + 2;
    const GridCoord g = s.grid.coords(b);
    const uint32_t bc[3] = {g.x, g.y, g.z}, nbk[3] = {s.grid.nx, s.grid.ny, s.grid.nz};
    // Per axis and padded index: the neighbour offset (-1, 0, 1) and the average in
    // it, clamped to the volume's blocks (beyond them the edge averages repeat).
    int8_t nb[3][10], at[3][10];
    for (int a = 0; a < 3; ++a)
        for (int i = 0; i < m; ++i) {
            const int c = std::clamp(int(bc[a]) * n + i - 1, 0, int(nbk[a]) * n - 1);
            nb[a][i] = int8_t(c / n - int(bc[a]));
            at[a][i] = int8_t(c % n);
        }
    const float* around[3][3][3] = {};
    w.averages.begin_scope();  // the 27 pointers below are read together
    for (int oz = -1; oz <= 1; ++oz)
        for (int oy = -1; oy <= 1; ++oy)
            for (int ox = -1; ox <= 1; ++ox) {
                const int64_t x = int64_t(bc[0]) + ox, y = int64_t(bc[1]) + oy, z = int64_t(bc[2]) + oz;
                if (x < 0 || y < 0 || z < 0 || x >= nbk[0] || y >= nbk[1] || z >= nbk[2]) continue;
                const int o[3] = {ox, oy, oz};
                around[oz + 1][oy + 1][ox + 1] =
                    averages(s, w, s.grid.id(uint32_t(x), uint32_t(y), uint32_t(z)), level, cells_facing(o));
            }
    float padded[10 * 10 * 10];
    for (int k = 0; k < m; ++k)
        for (int j = 0; j < m; ++j)
            for (int i = 0; i < m; ++i)
                padded[(k * m + j) * m + i] = around[nb[2][k] + 1][nb[1][j] + 1][nb[0][i] + 1]
                                                    [(at[2][k] * n + at[1][j]) * n + at[0][i]];
    expand_block(padded, level, dst);
}

}  // namespace

const float* block_voxels(const Frame& f, const LodPlan& lod, Worker& w, uint64_t b, uint64_t need) {
    const Source& s = f.src;
    const auto [line, claimed] = w.voxels.access(b);
    float* dst = w.voxels.line(line).v;
    uint64_t& have = w.voxels.tag(line);
    if (claimed && s.bmin[b] == s.bmax[b]) {
        std::fill(dst, dst + kBlockVoxels, s.bmin[b]);
        have = ~uint64_t(0);
    }
    uint64_t missing = need & ~have;
    if (!missing) return dst;
    const int level = lod.level ? lod.level[b] : 0;
    if (have == 0) {
        ++w.stats.blocks_decoded;
        ++w.stats.blocks_at_level[level];
        if (level > 0)
            w.stats.lod_footprint_px =
                std::max(w.stats.lod_footprint_px, double(lod.voxel_px[b]) * (1 << level));
    }
    if (level > 0) {
        expand_coarse(s, w, b, level, dst);
        have = ~uint64_t(0);
        return dst;
    }
    have |= missing;
    decode_cells(w.stats, 0, missing, [&](int c) { s.cell(b, c, dst); });
    return dst;
}

}  // namespace wvol::render::detail
