// wvol: the grid of 16^3 unit blocks over a volume, and the index arithmetic on it.
//
// Blocks are numbered x fastest, then y, then z (formats/wvol.md, "Block index"); cells
// inside a block likewise, 4^3 cells of 4^3 voxels. Every part of wvol that turns a block
// or cell number into coordinates, or back, does it here.
#pragma once

#include <algorithm>
#include <cstdint>

#include "wvol/types.h"

namespace wvol {

inline constexpr uint32_t kBlockEdge = 16;  // voxels along a unit block's edge
inline constexpr uint32_t kCellEdge = 4;    // voxels along a cell's edge
inline constexpr uint32_t kCellsPerBlock = 64;
inline constexpr uint32_t kBlockVoxels = kBlockEdge * kBlockEdge * kBlockEdge;

// A position on one of the grids (blocks, cells or voxels).
struct GridCoord {
    uint32_t x = 0, y = 0, z = 0;
    bool operator==(const GridCoord&) const = default;
};

// Cell c of a block, as cell offsets 0..3 along each axis, and back.
inline constexpr GridCoord cell_in_block(uint32_t c) { return {c & 3, (c >> 2) & 3, c >> 4}; }
inline constexpr uint32_t cell_index(uint32_t cx, uint32_t cy, uint32_t cz) {
    return (cx & 3) | (cy & 3) << 2 | (cz & 3) << 4;
}

// Blocks along an axis of `n` voxels; 64-bit so that n near 2^32 cannot wrap.
inline constexpr uint32_t blocks_along(uint32_t n) {
    return uint32_t((uint64_t(n) + kBlockEdge - 1) / kBlockEdge);
}

struct BlockGrid {
    Dims dims;                    // the volume, in voxels
    uint32_t nx = 0, ny = 0, nz = 0;  // blocks along each axis

    BlockGrid() = default;
    explicit BlockGrid(Dims d) : dims(d), nx(blocks_along(d.x)), ny(blocks_along(d.y)), nz(blocks_along(d.z)) {}

    uint64_t count() const { return uint64_t(nx) * ny * nz; }
    uint64_t id(uint32_t bx, uint32_t by, uint32_t bz) const { return (uint64_t(bz) * ny + by) * nx + bx; }
    GridCoord coords(uint64_t b) const {
        return {uint32_t(b % nx), uint32_t(b / nx % ny), uint32_t(b / (uint64_t(nx) * ny))};
    }
    // First voxel of block b.
    GridCoord origin(uint64_t b) const {
        const GridCoord c = coords(b);
        return {c.x * kBlockEdge, c.y * kBlockEdge, c.z * kBlockEdge};
    }
    // Voxels of block b inside the volume along each axis (1..16; less than 16 at the far edges).
    Dims extent(uint64_t b) const {
        const GridCoord o = origin(b);
        return {std::min(kBlockEdge, dims.x - o.x), std::min(kBlockEdge, dims.y - o.y), std::min(kBlockEdge, dims.z - o.z)};
    }
    // Voxels of cell (cx, cy, cz) (cell units, inside the cell grid) inside the volume
    // along each axis (1..4; less than 4 at the far edges).
    Dims cell_extent(uint32_t cx, uint32_t cy, uint32_t cz) const {
        return {std::min(kCellEdge, dims.x - kCellEdge * cx), std::min(kCellEdge, dims.y - kCellEdge * cy),
                std::min(kCellEdge, dims.z - kCellEdge * cz)};
    }
    // The global index of cell (cx, cy, cz) (cell units): its block's id times 64 plus its
    // place in the block.
    uint64_t cell_id(uint32_t cx, uint32_t cy, uint32_t cz) const {
        return id(cx >> 2, cy >> 2, cz >> 2) * kCellsPerBlock + cell_index(cx, cy, cz);
    }
};

}  // namespace wvol
