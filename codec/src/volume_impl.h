// The in-memory random-access form of a .wvol volume, built once at open (open.cpp) and
// read by every access (access.cpp). A voxel costs two memory reads whose addresses need
// no search: its cell's entry, at an index from x, y, z alone, and the cell's payload,
// whose mask and first values share a cache line.
//
// Memory layout (b: a block's id on info's BlockGrid; c: a cell of it, cell_index();
// offsets and sizes in bytes):
//
//   cells       HugeBuffer<CellEntry>, entry 64 b + c:
//                 +0  avg      4  f32 dequantized average (lossy) | i32 lifting average
//                 +4  offset   4  the cell's payload in its block's, or kNoDetails
//   blocks      vector<BlockRef>, entry b:
//                 +0  payload   8  the block's payload ----------------------------+
//                 +8  cell_mask 8  bit c: cell c has details                       |
//   block_code  vector<u8>, entry b: bits 0-1 w (values are 1 << w bytes wide),    |
//               bit 2 kLiftingBlock (lifting arithmetic: a lossless file, or an    |
//               exact block of a lossy one, stored records included; one of        |
//               averages only is laid out as lossy cells of its exact values)      |
//   block_min, block_max  vector<float>, entry b: the min-max header               |
//   cell_min, cell_max    vector<float>, entry 64 b + c (OpenOptions::cell_ranges) |
//   payloads    HugeBuffer<u64>, the blocks' payloads back to back:                |
//                                                                                  v
//                 +--------+-------------------------+--------+-------------------------+----
//     block b:    | mask 8 | popcount(mask) values   | mask 8 | popcount(mask) values   | ...
//                 +--------+-------------------------+--------+-------------------------+----
//                 ^ payload + offset of the block's first cell with details
//
//     One mask and its values per cell with details, in cell order. Mask bit i: detail i
//     is stored (kernels.h gives the order), its value at rank popcount(mask & ((1 << i) - 1)).
//     Each block's payload is rounded up to whole words, and each chunk's is followed by
//     kArenaPadWords zero words, so load_any may read 8 bytes from any value.
//
// blocks (16 B a block) stays in L2; cells and payloads are on huge pages, where random
// access rarely misses the TLB, which on a VM (nested page tables) costs as much as the
// memory access itself.
#pragma once

#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

#include "buffer.h"
#include "layout.h"
#include "wvol/block_grid.h"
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

// One block's part of the random-access form, wherever it lives (the volume's arrays, or a
// lazily opened volume's chunk cache: chunk_cache.h, with_block).
struct BlockData {
    const CellEntry* cells;  // its 64 entries
    const uint8_t* payload;
    uint8_t code;            // block_code
};

class ChunkCache;

class VolumeImpl {
public:
    VolumeInfo info;
    Transform transform = Transform::kHaarAverage;
    float step_avg = 1, step_l2 = 1, step_l1 = 1;
    // Transform-1 output range (major 3), for integer types already within the type's
    // (output_range), so that lossy output clamps once.
    float clamp_min = -INFINITY, clamp_max = INFINITY;
    BlockGrid grid;
    HugeBuffer<CellEntry> cells;
    std::vector<BlockRef> blocks;
    std::vector<uint8_t> block_code;
    std::vector<float> block_min, block_max;
    std::vector<float> cell_min, cell_max;  // in-volume voxels only
    HugeBuffer<uint64_t> payloads;
    // Lazily opened (OpenOptions::lazy): the blocks' entries come from this cache, and
    // cells, blocks, block_code, payloads and the cell ranges stay empty. Null when eager.
    std::shared_ptr<ChunkCache> lazy;

    bool lossless() const { return transform == Transform::kHaarLifting; }
};

}  // namespace wvol::detail
