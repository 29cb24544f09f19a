// Block geometry and voxel gathering shared by the encoder and the decoder: the decoder
// needs them to rebuild a stored block's lifting coefficients exactly as the encoder
// would have written them.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "kernels.h"
#include "layout.h"
#include "wvol/types.h"

namespace wvol::detail {

struct Grid {
    Dims dims;
    uint32_t nx, ny, nz;
    uint64_t blocks() const { return uint64_t(nx) * ny * nz; }
    explicit Grid(Dims d)
        : dims(d), nx(blocks_along(d.x)), ny(blocks_along(d.y)), nz(blocks_along(d.z)) {}
    void origin(uint64_t b, uint32_t& x0, uint32_t& y0, uint32_t& z0) const {
        x0 = uint32_t(b % nx) * kBlock;
        y0 = uint32_t((b / nx) % ny) * kBlock;
        z0 = uint32_t(b / (uint64_t(nx) * ny)) * kBlock;
    }
};

// Which parts of a block hold real voxels: coefficients whose whole support lies in the
// padding are dropped, since no decoded voxel depends on them.
struct Support {
    bool cell_inside[kCellsPerBlock];
    bool group_inside[kCellsPerBlock][8];
    Support(const Grid& grid, uint32_t x0, uint32_t y0, uint32_t z0) {
        for (int c = 0; c < kCellsPerBlock; ++c) {
            uint32_t cx = x0 + 4 * (c & 3), cy = y0 + 4 * ((c >> 2) & 3), cz = z0 + 4 * (c >> 4);
            cell_inside[c] = cx < grid.dims.x && cy < grid.dims.y && cz < grid.dims.z;
            for (int g = 0; g < 8; ++g)
                group_inside[c][g] = cx + 2 * (g & 1) < grid.dims.x &&
                                     cy + 2 * ((g >> 1) & 1) < grid.dims.y &&
                                     cz + 2 * (g >> 2) < grid.dims.z;
        }
    }
};

// Gathers cell c of the block at (x0, y0, z0) with edge replication, as Acc values.
template <class T, class Acc, class Conv>
void gather_cell(const T* src, const Grid& grid, uint32_t x0, uint32_t y0, uint32_t z0, int c,
                 Acc* out, Conv conv) {
    const Dims& d = grid.dims;
    uint32_t cx = x0 + 4 * (c & 3), cy = y0 + 4 * ((c >> 2) & 3), cz = z0 + 4 * (c >> 4);
    if (cx + 4 <= d.x && cy + 4 <= d.y && cz + 4 <= d.z) {  // interior: no clamping
        for (int z = 0; z < 4; ++z)
            for (int y = 0; y < 4; ++y) {
                const T* row = src + ((uint64_t(cz) + z) * d.y + cy + y) * d.x + cx;
                for (int x = 0; x < 4; ++x) out[x + 4 * y + 16 * z] = conv(row[x]);
            }
        return;
    }
    for (int z = 0; z < 4; ++z) {
        uint64_t zz = std::min(cz + z, d.z - 1);
        for (int y = 0; y < 4; ++y) {
            uint64_t yy = std::min(cy + y, d.y - 1);
            const T* row = src + (zz * d.y + yy) * d.x;
            for (int x = 0; x < 4; ++x) out[x + 4 * y + 16 * z] = conv(row[std::min(cx + x, d.x - 1)]);
        }
    }
}

// The part of cell c (of the block at x0, y0, z0) that lies inside the volume.
struct CellExtent {
    uint32_t cx, cy, cz, nx, ny, nz;
    CellExtent(const Grid& grid, uint32_t x0, uint32_t y0, uint32_t z0, int c)
        : cx(x0 + 4 * (c & 3)), cy(y0 + 4 * ((c >> 2) & 3)), cz(z0 + 4 * (c >> 4)),
          nx(std::min<uint32_t>(4, grid.dims.x - std::min(cx, grid.dims.x))),
          ny(std::min<uint32_t>(4, grid.dims.y - std::min(cy, grid.dims.y))),
          nz(std::min<uint32_t>(4, grid.dims.z - std::min(cz, grid.dims.z))) {}
    template <class T>
    const T* row(const T* src, const Grid& grid, uint32_t y, uint32_t z) const {
        return src + ((uint64_t(cz) + z) * grid.dims.y + cy + y) * grid.dims.x + cx;
    }
};

// The in-volume part of the block at (x0, y0, z0).
struct BlockExtent {
    uint32_t nx, ny, nz;
    uint64_t voxels() const { return uint64_t(nx) * ny * nz; }
};
inline BlockExtent block_extent(const Dims& d, uint32_t x0, uint32_t y0, uint32_t z0) {
    return {std::min<uint32_t>(kBlock, d.x - x0), std::min<uint32_t>(kBlock, d.y - y0),
            std::min<uint32_t>(kBlock, d.z - z0)};
}

// Voxel to lifting input: integers as they are, float32 through the ordered-integer map.
template <class T>
inline int64_t lifting_input(T x) {
    if constexpr (std::is_same_v<T, float>) {
        uint32_t bits;
        std::memcpy(&bits, &x, 4);
        return float_bits_to_ordered(bits);
    } else {
        return int64_t(x);
    }
}

// Integer lifting of the block at (x0, y0, z0): 64 averages and 64 x 64 coefficients
// (index 0 of each cell unused), with the coefficients whose support lies wholly in the
// padding set to 0.
template <class T>
void lift_block(const T* src, const Grid& grid, uint32_t x0, uint32_t y0, uint32_t z0, int64_t* avg_q, int64_t* q) {
    Support sup(grid, x0, y0, z0);
    for (int c = 0; c < kCellsPerBlock; ++c) {
        int64_t v[64];
        int64_t* cq = q + c * kCoefsPerCell;
        gather_cell(src, grid, x0, y0, z0, c, v, [](T x) { return lifting_input(x); });
        forward_lifting_cell(v, cq);
        for (int g = 0; g < 8; ++g)
            if (!sup.group_inside[c][g])
                for (int k = 1; k < 8; ++k) cq[coef_index_l1(g, k)] = 0;
        if (!sup.cell_inside[c])
            for (int k = 1; k < 8; ++k) cq[k] = 0;
        avg_q[c] = cq[0];
    }
}

}  // namespace wvol::detail
