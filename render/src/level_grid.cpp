#include "level_grid.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>

namespace wvol::render::detail {
namespace {

// Distance along one axis from block-local coordinate p to the box of the neighbour at
// offset o (-1, 0, 1): [-16, 0], [0, 16] or [16, 32].
float axis_distance(int o, float p) {
    constexpr float e = float(kBlockEdge);
    if (o < 0) return std::max(0.0f, p);
    if (o > 0) return std::max(0.0f, e - p);
    return std::max({0.0f, -p, p - e});
}

// Smoothstep, so that the blended surface bends without a kink at either end of the ramp
// (a kink tilts the shading normal at once: a visible line).
float ramp(int m, float d) {
    const float t = std::clamp((kPlateau[m] + kRamp[m] - d) / kRamp[m], 0.0f, 1.0f);
    return t * t * (3 - 2 * t);
}

// One axis of a separable resampling: output i blends inputs i0[i] and i0[i] + 1, weight
// f[i] on the second.
struct AxisMap {
    int n = 0;
    uint8_t i0[17];
    float f[17];
};

// A side_in^3 grid resampled to m.n^3 along x, then y, then z (lerp3's order).
void resample(const float* in, int side_in, const AxisMap& m, float* out) {
    const int so = m.n;
    float along_x[12 * 12 * 17], along_xy[12 * 17 * 17];
    for (int r = 0; r < side_in * side_in; ++r) {
        const float* row = in + r * side_in;
        for (int x = 0; x < so; ++x) {
            const int i = m.i0[x];
            along_x[r * so + x] = row[i] + m.f[x] * (row[i + 1] - row[i]);
        }
    }
    for (int z = 0; z < side_in; ++z)
        for (int y = 0; y < so; ++y) {
            const float* a = along_x + (z * side_in + m.i0[y]) * so;
            const float* b = a + so;
            float* o = along_xy + (z * so + y) * so;
            for (int x = 0; x < so; ++x) o[x] = a[x] + m.f[y] * (b[x] - a[x]);
        }
    for (int z = 0; z < so; ++z) {
        const float* a = along_xy + m.i0[z] * so * so;
        const float* b = a + so * so;
        float* o = out + z * so * so;
        for (int k = 0; k < so * so; ++k) o[k] = a[k] + m.f[z] * (b[k] - a[k]);
    }
}

// Voxel i of a block lies at (i + 0.5) / 2^l - 0.5 among its level's centres: padded by
// one, entry floor(u) and the next. `corners` maps 0 .. 16, else 0 .. 15.
const AxisMap& voxel_axis(int level, bool corners = false) {
    static const std::array<AxisMap, 4> maps = [] {
        std::array<AxisMap, 4> a{};
        for (int k = 0; k < 4; ++k) {
            const int l = k % 2 + 1;
            AxisMap& m = a[size_t(k)];
            m.n = int(kBlockEdge) + k / 2;
            for (int i = 0; i < m.n; ++i) {
                const float u = (float(i) + 0.5f) / float(1 << l) + 0.5f;
                m.i0[i] = uint8_t(u);
                m.f[i] = u - float(int(u));
            }
        }
        return a;
    }();
    return maps[size_t(level - 1 + (corners ? 2 : 0))];
}

// Level-1 centre j (-2 .. 9) lies at j / 2 - 0.25 among the level-2 centres: padded by two.
const AxisMap& level1_axis() {
    static const AxisMap map = [] {
        AxisMap m;
        m.n = 12;
        for (int j = -2; j < 10; ++j) {
            const float u = float(j) / 2 - 0.25f + 2;
            m.i0[j + 2] = uint8_t(u);
            m.f[j + 2] = u - float(int(u));
        }
        return m;
    }();
    return map;
}

// Block b's averages at `level` (1 or 2), at least those of the cells in `need`, decoded
// once per frame and thread while cached. Level 2 and most of a block at level 1 are
// decoded whole, in one call (a call costs more than a cell's 8 coefficients); a few cells
// at level 1 (a neighbour's face) one by one.
const float* averages(const Source& s, Worker& w, uint64_t b, int level, uint64_t need) {
    const uint32_t line = w.averages.access(2 * b + uint64_t(level - 1)).line;
    float* out = w.averages.line(line).v;
    uint64_t& have = w.averages.tag(line);
    uint64_t missing = need & ~have;
    if (!missing) return out;
    if (level == 2 || std::popcount(missing) > 24) {
        s.coarse_block(b, level, out);
        count_decoded_cells(w.stats, level, uint64_t(std::popcount(~have)));
        have = ~uint64_t(0);
        return out;
    }
    have |= missing;
    count_decoded_cells(w.stats, 1, uint64_t(std::popcount(missing)));
    for (; missing; missing &= missing - 1) s.level1_cell(b, std::countr_zero(missing), out);
    return out;
}

}  // namespace

void count_decoded_cells(RenderStats& st, int level, uint64_t n) {
    st.cells_decoded += n;
    st.cells_at_level[level] += n;
    st.coefficients_decoded += (uint64_t(64) >> (3 * level)) * n;
}

Neighbourhood::Neighbourhood(const Source& s, const LodPlan& lod, uint64_t b) {
    const GridCoord c = s.grid.coords(b);
    if (!lod.level) return;  // every block at level 0
    own = coarsest = lod.level[b];
    for (int oz = -1; oz <= 1; ++oz)
        for (int oy = -1; oy <= 1; ++oy)
            for (int ox = -1; ox <= 1; ++ox) {
                const int64_t x = int64_t(c.x) + ox, y = int64_t(c.y) + oy, z = int64_t(c.z) + oz;
                int8_t& l = level[(oz + 1) * 9 + (oy + 1) * 3 + ox + 1];
                l = -1;
                if (x < 0 || y < 0 || z < 0 || x >= s.grid.nx || y >= s.grid.ny || z >= s.grid.nz) continue;
                l = int8_t(lod.level[s.grid.id(uint32_t(x), uint32_t(y), uint32_t(z))]);
                coarsest = std::max(coarsest, int(l));
            }
}

float Neighbourhood::weight(int m, float x, float y, float z) const {
    if (own >= m) return 1;
    if (coarsest < m) return 0;
    float d = INFINITY;
    for (int i = 0; i < 27; ++i) {
        if (level[i] < m) continue;
        const int ox = i % 3 - 1, oy = i / 3 % 3 - 1, oz = i / 9 - 1;
        d = std::min(d, std::max({axis_distance(ox, x), axis_distance(oy, y), axis_distance(oz, z)}));
    }
    return ramp(m, d);
}

uint64_t Neighbourhood::cells_within(int m) const {
    if (own >= m) return ~uint64_t(0);
    if (coarsest < m) return 0;
    const float reach = kPlateau[m] + kRamp[m];
    uint64_t cells = 0;
    for (int i = 0; i < 27; ++i) {
        if (level[i] < m) continue;
        const int o[3] = {i % 3 - 1, i / 3 % 3 - 1, i / 9 - 1};
        for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
            const GridCoord q = cell_in_block(c);
            const int v[3] = {int(q.x), int(q.y), int(q.z)};
            float d = 0;  // from the cell's nearest voxel
            for (int a = 0; a < 3; ++a)
                d = std::max(d, std::min(axis_distance(o[a], float(4 * v[a])), axis_distance(o[a], float(4 * v[a] + 3))));
            if (d < reach) cells |= uint64_t(1) << c;
        }
    }
    return cells;
}

bool Neighbourhood::weights(int m, int count, float* w) const {
    const size_t total = size_t(count) * count * count;
    if (own >= m) {
        std::fill(w, w + total, 1.0f);
        return true;
    }
    if (coarsest < m) return false;
    // At integer points the distances are integers: the ramp as a table over them.
    constexpr int e = int(kBlockEdge);
    float ramp_at[e + 2];
    for (int d = 0; d <= e + 1; ++d) ramp_at[d] = ramp(m, float(d));
    const int reach = int(std::ceil(kPlateau[m] + kRamp[m]));
    std::fill(w, w + total, 0.0f);
    for (int i = 0; i < 27; ++i) {
        if (level[i] < m) continue;
        const int o[3] = {i % 3 - 1, i / 3 % 3 - 1, i / 9 - 1};
        // Per axis the points within reach of the neighbour's box, and their distances.
        int lo[3], hi[3];
        uint8_t dist[3][kBlockEdge + 1];
        for (int a = 0; a < 3; ++a) {
            lo[a] = count;
            hi[a] = 0;
            for (int v = 0; v < count; ++v) {
                const int d = int(axis_distance(o[a], float(v)));
                dist[a][v] = uint8_t(std::min(d, e + 1));
                if (d < reach) lo[a] = std::min(lo[a], v), hi[a] = v + 1;
            }
        }
        for (int z = lo[2]; z < hi[2]; ++z)
            for (int y = lo[1]; y < hi[1]; ++y) {
                const int dzy = std::max(dist[2][z], dist[1][y]);
                float* row = w + (size_t(z) * count + y) * count;
                for (int x = lo[0]; x < hi[0]; ++x) row[x] = std::max(row[x], ramp_at[std::max(dzy, int(dist[0][x]))]);
            }
    }
    return true;
}

// Which neighbours' averages the samples in `cells` read (offset index + 1 per axis): a cell
// reads the entries per q .. per q + per + 3 around it (level_grid.h's coarse sample, with
// its gradient), so only cells at a face reach across it.
void neighbours_read(uint64_t cells, int level, int pad, bool (&read)[3][3][3]) {
    const int per = 4 >> level, n = int(kBlockEdge >> level);
    for (uint64_t c = cells; c; c &= c - 1) {
        const GridCoord q = cell_in_block(uint32_t(std::countr_zero(c)));
        const int v[3] = {int(q.x), int(q.y), int(q.z)};
        bool side[3][3];
        for (int a = 0; a < 3; ++a) {
            side[a][0] = per * v[a] < pad;
            side[a][1] = true;
            side[a][2] = per * v[a] + per + 3 >= pad + n;
        }
        for (int z = 0; z < 3; ++z)
            for (int y = 0; y < 3; ++y)
                for (int x = 0; x < 3; ++x) read[z][y][x] = read[z][y][x] || (side[2][z] && side[1][y] && side[0][x]);
    }
}

void gather_level_grid(const Source& s, Worker& w, uint64_t b, int level, int pad, float* out, uint64_t cells) {
    const int n = int(kBlockEdge >> level), side = n + 2 * pad, shift = 2 - level;
    const GridCoord g = s.grid.coords(b);
    const uint32_t bc[3] = {g.x, g.y, g.z}, nbk[3] = {s.grid.nx, s.grid.ny, s.grid.nz};
    // Per axis and entry: the neighbour offset (-1, 0, 1) and the average in it, clamped
    // to the volume's blocks; and per offset the cells those averages lie in.
    int8_t nb[3][16], at[3][16];
    int cell_lo[3][3], cell_hi[3][3];
    for (int a = 0; a < 3; ++a) {
        for (int o = 0; o < 3; ++o) cell_lo[a][o] = 4, cell_hi[a][o] = -1;
        for (int i = 0; i < side; ++i) {
            const int c = std::clamp(int(bc[a]) * n + i - pad, 0, int(nbk[a]) * n - 1);
            nb[a][i] = int8_t(c / n - int(bc[a]));
            at[a][i] = int8_t(c % n);
            const int o = nb[a][i] + 1, cell = at[a][i] >> shift;
            cell_lo[a][o] = std::min(cell_lo[a][o], cell);
            cell_hi[a][o] = std::max(cell_hi[a][o], cell);
        }
    }
    bool read[3][3][3] = {};
    neighbours_read(cells, level, pad, read);
    const float* around[3][3][3] = {};
    w.averages.begin_scope();  // the pointers below are read together
    const float* own = averages(s, w, b, level, ~uint64_t(0));
    for (int oz = 0; oz < 3; ++oz)
        for (int oy = 0; oy < 3; ++oy)
            for (int ox = 0; ox < 3; ++ox) {
                if (cell_hi[0][ox] < 0 || cell_hi[1][oy] < 0 || cell_hi[2][oz] < 0) continue;
                // A neighbour no sample reads lends the block's own averages: defined values
                // for a ray's last point past a face, never decoded for.
                around[oz][oy][ox] = own;
                if (!read[oz][oy][ox] || (ox == 1 && oy == 1 && oz == 1)) continue;
                uint64_t need = 0;
                for (int z = cell_lo[2][oz]; z <= cell_hi[2][oz]; ++z)
                    for (int y = cell_lo[1][oy]; y <= cell_hi[1][oy]; ++y)
                        for (int x = cell_lo[0][ox]; x <= cell_hi[0][ox]; ++x)
                            need |= uint64_t(1) << cell_index(uint32_t(x), uint32_t(y), uint32_t(z));
                const uint64_t id = s.grid.id(bc[0] + ox - 1, bc[1] + oy - 1, bc[2] + oz - 1);
                around[oz][oy][ox] = averages(s, w, id, level, need);
            }
    // Rows: the block's own n averages in one copy where x needs no clamping.
    const bool plain_x = nb[0][pad] == 0 && at[0][pad] == 0 && nb[0][pad + n - 1] == 0;
    for (int k = 0; k < side; ++k)
        for (int j = 0; j < side; ++j) {
            const int rz = nb[2][k] + 1, ry = nb[1][j] + 1;
            const int base = (at[2][k] * n + at[1][j]) * n;
            const float* rows[3] = {around[rz][ry][0], around[rz][ry][1], around[rz][ry][2]};
            float* row = out + (k * side + j) * side;
            if (plain_x) {
                for (int i = 0; i < pad; ++i) row[i] = rows[nb[0][i] + 1][base + at[0][i]];
                std::memcpy(row + pad, rows[1] + base, sizeof(float) * size_t(n));
                for (int i = pad + n; i < side; ++i) row[i] = rows[nb[0][i] + 1][base + at[0][i]];
            } else {
                for (int i = 0; i < side; ++i) row[i] = rows[nb[0][i] + 1][base + at[0][i]];
            }
        }
}

void expand_block(const float* padded1, int level, float* block_out) {
    resample(padded1, int(kBlockEdge >> level) + 2, voxel_axis(level), block_out);
}

void level_gradient_at_corners(const Source& s, Worker& w, uint64_t b, int level, float* out) {
    const int n = int(kBlockEdge >> level), side2 = n + 4, side1 = n + 2;
    const float scale = 1.0f / float(1 << level);
    float grid[12 * 12 * 12], diff[10 * 10 * 10];
    gather_level_grid(s, w, b, level, 2, grid);
    const ptrdiff_t stride[3] = {1, side2, ptrdiff_t(side2) * side2};
    for (int a = 0; a < 3; ++a) {
        size_t i = 0;
        for (int z = 1; z <= side1; ++z)
            for (int y = 1; y <= side1; ++y)
                for (int x = 1; x <= side1; ++x, ++i) {
                    const float* v = grid + (ptrdiff_t(z) * side2 + y) * side2 + x;
                    diff[i] = (v[stride[a]] - v[-stride[a]]) * scale;
                }
        resample(diff, side1, voxel_axis(level, true), out + size_t(a) * kCornerSide * kCornerSide * kCornerSide);
    }
}

void level2_at_level1(const float* padded2, float* out12) {
    resample(padded2, 8, level1_axis(), out12);
}

}  // namespace wvol::render::detail
