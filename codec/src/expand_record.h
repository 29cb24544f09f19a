// Reader, third stage: one compact block record (formats/wvol.md, "Block records";
// decoder validation checks 38-43) into the random-access form (volume_impl.h).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "volume_impl.h"

namespace wvol::detail {

// What a record's parser needs to know about its file and block.
struct RecordContext {
    bool file_lossless = false;
    bool major2 = false;  // stored and lifting-flagged records are allowed
    VoxelType type = VoxelType::kI16;
    Dims extent{};       // in-volume part of the block
    float step_avg = 1;  // lossy averages are stored dequantized
    // The output range (major 3), which lossy cells clamp to and exact blocks do not.
    float clamp_min = -INFINITY, clamp_max = INFINITY;
};

// Where a file's record bytes go (before zstd), for VolumeInfo.
struct RecordBytes {
    uint64_t averages = 0, significance = 0, values = 0, stored = 0;
    uint64_t exact_blocks = 0;  // stored records, and lifting records of a lossy file
};

// What one chunk's records expand to, in block order.
struct ChunkExpansion {
    std::vector<uint64_t> arena;  // the payloads, in 8-byte words
    std::vector<size_t> offsets;  // per block, its payload's first word in `arena`
    uint64_t values = 0;          // coded detail values, which kept_details counts
    RecordBytes bytes;
};

// One block's entries in the random-access form.
struct BlockSlot {
    CellEntry* cells;  // its 64 cell entries
    BlockRef& ref;     // cell_mask; the payload pointer is set once the arenas are gathered
    uint8_t& code;     // value width (bits 0-1) and kLiftingBlock
};

// Parses the `size` bytes at `rec`, fills `slot` and appends the block's payload (per detail
// cell, its 64-bit mask then its values at the block's width) to `chunk`.
Status expand_record(const uint8_t* rec, size_t size, const RecordContext& ctx, BlockSlot slot,
                     ChunkExpansion& chunk);

}  // namespace wvol::detail
