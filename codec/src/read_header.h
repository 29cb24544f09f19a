// Reader, first stage: the header of a .wvol file (formats/wvol.md, "Header" and "Scene";
// decoder validation checks 1-18), read field by field and checked before anything it
// locates is touched.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "layout.h"
#include "wvol/block_grid.h"
#include "wvol/wvol.h"

namespace wvol::detail {

struct FileHeader {
    uint16_t major = 0, minor = 0;
    // Fields reserved at this reader's minor must be zero; a later minor may give them meaning.
    bool check_reserved = false;
    uint64_t header_size = 0;  // bytes; the block index follows
    BlockGrid grid;            // dims and the blocks over them
    VoxelType type = VoxelType::kI16;
    Transform transform = Transform::kHaarAverage;
    double spacing[3] = {1, 1, 1};
    double origin[3] = {0, 0, 0};                       // minor 1 and later
    double direction[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};  // minor 1 and later
    std::vector<ValueInterval> scene_visible;           // minor 2 and later
    std::string scene_description;
    float step_avg = 1, step_l2 = 1, step_l1 = 1;
    float keep_percent = 0;
    double max_error = 0;  // major 3: the recorded error bound; 0 for none
    // Major 3, flag kFlagClamp: the range transform-1 output is clamped to; else none.
    float clamp_min = -INFINITY, clamp_max = INFINITY;
    uint64_t kept_details = 0;
    uint32_t blocks_per_chunk = 0, chunk_count = 0;
    uint64_t payload_bytes = 0;  // sum of the chunks' uncompressed sizes
    uint64_t file_bytes = 0;

    bool lossless() const { return transform == Transform::kHaarLifting; }
};

// Checks the magic, version and every header field of `data` against `size` and the
// limits of `options`; the index checksum, which also covers the header, is checked later
// (read_tables.h), once the header has said where it is.
Result<FileHeader> read_header(const uint8_t* data, size_t size, const OpenOptions& options);

}  // namespace wvol::detail
