// The 4^3 cells a resampled slice reads, and their decoded voxels (internal to
// wvol_render). Marked first (from any number of threads), then decoded once each, then
// looked up by cell coordinates in O(1): a bit per cell of the plane's bounding box of
// cells, and the count of set bits before each 64-bit word for a cell's slot.
#pragma once

#include <atomic>
#include <bit>
#include <cstdint>
#include <vector>

#include "wvol/wvol.h"

namespace wvol::render::detail {

// Cells [lo, lo + n) along each axis, in cell units (4 voxels).
struct CellBox {
    uint32_t lo[3] = {0, 0, 0}, n[3] = {0, 0, 0};
};

class PlaneCells {
public:
    explicit PlaneCells(const CellBox& box);

    // Marks cell (cx, cy, cz), which must lie in the box. Safe from many threads at once.
    void mark(uint32_t cx, uint32_t cy, uint32_t cz) {
        const uint64_t i = local(cx, cy, cz);
        bits_[i >> 6].fetch_or(uint64_t(1) << (i & 63), std::memory_order_relaxed);
    }

    // After every mark: counts the marked cells and, unless there are more than
    // max_cells, decodes each (kTooLarge otherwise, before allocating their values).
    Status decode(const CompressedVolume& v, uint64_t max_cells, int threads);

    uint64_t size() const { return cells_; }

    // The 64 values (x fastest) of a marked cell, after decode().
    const float* values(uint32_t cx, uint32_t cy, uint32_t cz) const {
        const uint64_t i = local(cx, cy, cz);
        const uint64_t below = bits_[i >> 6].load(std::memory_order_relaxed) & ((uint64_t(1) << (i & 63)) - 1);
        return values_.data() + 64 * (before_[i >> 6] + uint64_t(std::popcount(below)));
    }

private:
    uint64_t local(uint32_t cx, uint32_t cy, uint32_t cz) const {
        return (uint64_t(cz - box_.lo[2]) * box_.n[1] + (cy - box_.lo[1])) * box_.n[0] + (cx - box_.lo[0]);
    }
    void decode_words(const CompressedVolume& v, uint64_t w0, uint64_t w1);

    CellBox box_;
    std::vector<std::atomic<uint64_t>> bits_;
    std::vector<uint64_t> before_;  // marked cells in the words before each word
    std::vector<float> values_;     // 64 per marked cell, in the order of their bits
    uint64_t cells_ = 0;
};

}  // namespace wvol::render::detail
