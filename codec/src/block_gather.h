// Block geometry and voxel gathering shared by the encoder and the decoder: the decoder
// needs them to rebuild a stored block's lifting coefficients exactly as the encoder
// would have written them. Blocks are located on the public wvol::BlockGrid; here a block
// is given by its first voxel `o` inside a volume of dims `d`.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

#include "kernels.h"
#include "layout.h"
#include "wvol/block_grid.h"
#include "wvol/types.h"

namespace wvol::detail {

// The first voxel of cell c of the block whose first voxel is `o`.
inline GridCoord cell_origin(GridCoord o, uint32_t c) {
    const GridCoord k = cell_in_block(c);
    return {o.x + kCellEdge * k.x, o.y + kCellEdge * k.y, o.z + kCellEdge * k.z};
}

// Which parts of a block hold real voxels: coefficients whose whole support lies in the
// padding are dropped, since no decoded voxel depends on them.
struct Support {
    bool cell_inside[kCellsPerBlock];
    bool group_inside[kCellsPerBlock][8];
    Support(const Dims& d, GridCoord o) {
        for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
            const GridCoord k = cell_origin(o, c);
            cell_inside[c] = k.x < d.x && k.y < d.y && k.z < d.z;
            for (uint32_t g = 0; g < 8; ++g)
                group_inside[c][g] =
                    k.x + 2 * (g & 1) < d.x && k.y + 2 * ((g >> 1) & 1) < d.y && k.z + 2 * (g >> 2) < d.z;
        }
    }
    // Sets cell c's details that lie wholly in the padding (of its 64 coefficients) to 0.
    template <class V>
    void drop_padding(uint32_t c, V* coef) const {
        for (int g = 0; g < 8; ++g)
            if (!group_inside[c][g])
                for (int k = 1; k < 8; ++k) coef[coef_index_l1(g, k)] = 0;
        if (!cell_inside[c])
            for (int k = 1; k < 8; ++k) coef[k] = 0;
    }
};

// Gathers cell c of the block at `o` with edge replication, as Acc values.
template <class T, class Acc, class Conv>
void gather_cell(const T* src, const Dims& d, GridCoord o, uint32_t c, Acc* out, Conv conv) {
    const GridCoord k = cell_origin(o, c);
    if (k.x + 4 <= d.x && k.y + 4 <= d.y && k.z + 4 <= d.z) {  // interior: no clamping
        for (int z = 0; z < 4; ++z)
            for (int y = 0; y < 4; ++y) {
                const T* row = src + ((uint64_t(k.z) + z) * d.y + k.y + y) * d.x + k.x;
                for (int x = 0; x < 4; ++x) out[x + 4 * y + 16 * z] = conv(row[x]);
            }
        return;
    }
    for (uint32_t z = 0; z < 4; ++z) {
        const uint64_t zz = std::min(k.z + z, d.z - 1);
        for (uint32_t y = 0; y < 4; ++y) {
            const uint64_t yy = std::min(k.y + y, d.y - 1);
            const T* row = src + (zz * d.y + yy) * d.x;
            for (uint32_t x = 0; x < 4; ++x) out[x + 4 * y + 16 * z] = conv(row[std::min(k.x + x, d.x - 1)]);
        }
    }
}

// Calls fn(row) for each row of `ext`, the in-volume part of the block at `o`: row points
// at the row's first voxel, and ext.x voxels follow it.
template <class T, class Fn>
void for_each_block_row(const T* src, const Dims& d, GridCoord o, const Dims& ext, Fn&& fn) {
    for (uint32_t z = 0; z < ext.z; ++z)
        for (uint32_t y = 0; y < ext.y; ++y) fn(src + ((uint64_t(o.z) + z) * d.y + o.y + y) * d.x + o.x);
}

// Min and max (as float) of the in-volume voxels of the block at `o`; NaN is left out, so
// both stay infinite when every voxel is NaN.
template <class T>
void block_voxel_range(const T* src, const Dims& d, GridCoord o, const Dims& ext, float& mn, float& mx) {
    float lo = std::numeric_limits<float>::infinity(), hi = -lo;  // locals: float voxels may alias mn, mx
    for_each_block_row(src, d, o, ext, [&](const T* row) {
        for (uint32_t x = 0; x < ext.x; ++x) {
            const float f = float(row[x]);  // NaN compares false: left out
            if (f < lo) lo = f;
            if (f > hi) hi = f;
        }
    });
    mn = lo;
    mx = hi;
}

// The part of cell c (of the block at `o`) that lies inside the volume.
struct CellExtent {
    uint32_t cx, cy, cz, nx, ny, nz;
    CellExtent(const Dims& d, GridCoord o, uint32_t c) {
        const GridCoord k = cell_origin(o, c);
        cx = k.x, cy = k.y, cz = k.z;
        nx = std::min<uint32_t>(4, d.x - std::min(cx, d.x));
        ny = std::min<uint32_t>(4, d.y - std::min(cy, d.y));
        nz = std::min<uint32_t>(4, d.z - std::min(cz, d.z));
    }
    template <class T>
    const T* row(const T* src, const Dims& d, uint32_t y, uint32_t z) const {
        return src + ((uint64_t(cz) + z) * d.y + cy + y) * d.x + cx;
    }
};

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

// Integer lifting of the block at `o`: 64 averages and 64 x 64 coefficients (index 0 of
// each cell unused), with the coefficients whose support lies wholly in the padding set to 0.
template <class T>
void lift_block(const T* src, const Dims& d, GridCoord o, int64_t* avg_q, int64_t* q) {
    const Support sup(d, o);
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        int64_t v[64];
        int64_t* cq = q + c * kCoefsPerCell;
        gather_cell(src, d, o, c, v, [](T x) { return lifting_input(x); });
        forward_lifting_cell(v, cq);
        sup.drop_padding(c, cq);
        avg_q[c] = cq[0];
    }
}

}  // namespace wvol::detail
