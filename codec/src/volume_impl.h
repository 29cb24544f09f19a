// The in-memory random-access form of a .wvol volume, built once at open.
//
// Locating any cell is O(1): the block's BlockRef, then the cell's bit in cell_mask and
// its rank (popcount), then the coefficient bits and their ranks in coef_mask.
//
// Per block, `data` points at (8-byte aligned):
//   avg[64]            4B each: float (lossy) or int32 (lossless), every cell
//   coef_mask[n]       8B, n = popcount(cell_mask): bit i set <=> coefficient i stored
//   value_start[n]     2B, index of the cell's first value; padded to 8B
//   values[n_values]   (1 << value_log2) bytes each, signed, in cell then index order
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "layout.h"
#include "wvol/wvol.h"

namespace wvol::detail {

struct BlockRef {
    uint64_t cell_mask = 0;
    const uint8_t* data = nullptr;
    uint32_t n_values = 0;
    uint8_t n_cells = 0;
    uint8_t value_log2 = 0;

    const float* avg_f() const { return reinterpret_cast<const float*>(data); }
    const int32_t* avg_i() const { return reinterpret_cast<const int32_t*>(data); }
    const uint64_t* coef_masks() const { return reinterpret_cast<const uint64_t*>(data + 256); }
    const uint16_t* value_starts() const {
        return reinterpret_cast<const uint16_t*>(data + 256 + 8 * size_t(n_cells));
    }
    const uint8_t* values() const {
        return data + 256 + 8 * size_t(n_cells) + ((2 * size_t(n_cells) + 7) & ~size_t(7));
    }
    int64_t value(uint32_t i) const {
        switch (value_log2) {
            case 0: return reinterpret_cast<const int8_t*>(values())[i];
            case 1: return reinterpret_cast<const int16_t*>(values())[i];
            case 2: return reinterpret_cast<const int32_t*>(values())[i];
            default: return reinterpret_cast<const int64_t*>(values())[i];
        }
    }
};

class VolumeImpl {
public:
    VolumeInfo info;
    Transform transform = Transform::kHaarAverage;
    float step_avg = 1, step_l2 = 1, step_l1 = 1;
    uint32_t nbx = 0, nby = 0, nbz = 0;
    std::vector<BlockRef> blocks;
    std::vector<float> block_min, block_max;
    std::vector<std::vector<uint64_t>> arenas;  // one per chunk; BlockRef::data points inside

    uint64_t block_id(uint32_t bx, uint32_t by, uint32_t bz) const {
        return (uint64_t(bz) * nby + by) * nbx + bx;
    }
};

}  // namespace wvol::detail
