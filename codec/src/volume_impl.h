// The in-memory random-access form of a .wvol volume, built once at open.
//
// A voxel costs two memory reads whose addresses need no search:
//   1. cells[64 b + c] (8 B, address from x, y, z alone): the cell average, and the offset
//      of the cell's payload inside its block's payload (kNoDetails when it has none);
//   2. the payload: the cell's 64-bit coefficient mask followed by its stored values, so
//      the mask and the first values share a cache line.
// Inside the payload, coefficient i's value is at rank popcount(mask & ((1 << i) - 1)).
// blocks[b] (16 B, small enough to stay in L2) gives the payload base; block_code[b] its
// value width and whether it decodes with the lifting transform (exact blocks of a lossy
// file: stored records and lifting records decode through the same in-memory form).
#pragma once

#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

#include "buffer.h"
#include "layout.h"
#include "wvol/wvol.h"

namespace wvol::detail {

inline constexpr uint32_t kNoDetails = 0xFFFFFFFFu;
inline constexpr uint8_t kValueWidthMask = 3;  // block_code bits 0-1: log2 of value bytes
inline constexpr uint8_t kLiftingBlock = 4;    // block_code bit 2

struct CellEntry {
    union {
        float avg_f;    // lossy: dequantized cell average
        int32_t avg_i;  // lossless: lifting average
    };
    uint32_t offset;    // payload offset within the block, or kNoDetails
};
static_assert(sizeof(CellEntry) == 8);

struct BlockRef {
    const uint8_t* payload = nullptr;  // [u64 mask][values] per detail cell
    uint64_t cell_mask = 0;            // cells that have details
};

inline uint64_t load_mask(const uint8_t* p) {
    uint64_t m;
    std::memcpy(&m, p, 8);
    return m;
}

// Chunk arenas end with this many zero words, so load_any may read 8 bytes from any value.
inline constexpr size_t kArenaPadWords = 1;

// Value i of a payload whose values are (1 << wl) bytes wide, sign-extended, without a
// branch on the width: one unaligned 8-byte load, then shifts.
inline int64_t load_any(const uint8_t* values, uint32_t i, int wl) {
    uint64_t raw;
    std::memcpy(&raw, values + (size_t(i) << wl), 8);
    const int sh = 64 - (8 << wl);
    return int64_t(raw << sh) >> sh;
}

template <class V>
inline V load_value(const uint8_t* values, uint32_t i) {
    V v;
    std::memcpy(&v, values + sizeof(V) * i, sizeof(V));
    return v;
}

class VolumeImpl {
public:
    VolumeInfo info;
    Transform transform = Transform::kHaarAverage;
    float step_avg = 1, step_l2 = 1, step_l1 = 1;
    uint32_t nbx = 0, nby = 0, nbz = 0;
    HugeBuffer<CellEntry> cells;      // 64 per block, block-major
    std::vector<BlockRef> blocks;
    std::vector<uint8_t> block_code;  // per block: kValueWidthMask | kLiftingBlock
    std::vector<float> block_min, block_max;
    std::vector<float> cell_min, cell_max;       // per cell, decoded, in-volume voxels only
    // All payloads, on huge pages: random access then rarely misses the TLB, which on a
    // VM (nested page tables) costs as much as the memory access itself.
    HugeBuffer<uint64_t> payloads;

    bool lossless() const { return transform == Transform::kHaarLifting; }
    uint64_t block_id(uint32_t bx, uint32_t by, uint32_t bz) const {
        return (uint64_t(bz) * nby + by) * nbx + bx;
    }
};

}  // namespace wvol::detail
