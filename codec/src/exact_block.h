// Encoder: blocks coded exactly (formats/wvol.md, "Exact blocks"): a lifting record, or
// the block's voxels verbatim (a stored record) when that is smaller, so that no block
// grows past its raw size plus one byte. Every block of a lossless file is coded so; in a
// lossy file, float32 blocks that cannot be transformed safely and blocks whose coded form
// would outgrow their voxels.
#pragma once

#include <cmath>
#include <cstring>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

#include "block_gather.h"
#include "encoder.h"
#include "layout.h"
#include "write_record.h"

namespace wvol::detail {

// Lossy float32 blocks holding NaN, Inf or magnitudes whose transform sums could
// overflow float32 (at most 8x a voxel per level) are coded exactly instead.
constexpr float kMaxLossyMagnitude = 1e37f;

template <class T>
bool block_needs_exact(const T* src, const BlockGrid& grid, uint64_t b) {
    if constexpr (!std::is_same_v<T, float>) {
        return false;
    } else {
        const Dims ext = grid.extent(b);
        bool needs = false;
        for_each_block_row(src, grid.dims, grid.origin(b), ext, [&](const float* row) {
            for (uint32_t x = 0; x < ext.x; ++x)
                if (!(std::fabs(row[x]) <= kMaxLossyMagnitude)) needs = true;
        });
        return needs;
    }
}

// Whether every in-volume voxel of block b has the same bits. Such a block is coded exactly
// (a lifting constant record, as short as the lossy one): its quantized lossy average
// would decode off the value (a padding of -1200 as -1198), and a user's `v == padding`
// mask would break.
template <class T>
bool block_is_constant(const T* src, const BlockGrid& grid, uint64_t b) {
    const Dims ext = grid.extent(b), d = grid.dims;
    const GridCoord o = grid.origin(b);
    const T first = src[o.x + uint64_t(d.x) * (o.y + uint64_t(d.y) * o.z)];
    for (uint32_t z = 0; z < ext.z; ++z)
        for (uint32_t y = 0; y < ext.y; ++y) {
            const T* row = src + ((uint64_t(o.z) + z) * d.y + o.y + y) * d.x + o.x;
            bool same = true;  // a row at a time, then out at the first that differs
            for (uint32_t x = 0; x < ext.x; ++x) same &= std::memcmp(&row[x], &first, sizeof(T)) == 0;
            if (!same) return false;
        }
    return true;
}

// A stored record: kind, then the block's in-volume voxels, x fastest, little-endian.
template <class T>
void write_stored(const T* src, const BlockGrid& grid, uint64_t b, std::vector<uint8_t>& out) {
    const Dims ext = grid.extent(b);
    out.assign(stored_record_bytes(ext, sizeof(T)), 0);
    out[0] = uint8_t(RecordKind::kStored);
    uint8_t* p = out.data() + 1;
    for_each_block_row(src, grid.dims, grid.origin(b), ext, [&](const T* row) {
        for (uint32_t x = 0; x < ext.x; ++x, p += sizeof(T)) {
            if constexpr (sizeof(T) == 1) {
                *p = uint8_t(row[x]);
            } else if constexpr (sizeof(T) == 2) {
                put_u16(p, uint16_t(row[x]));
            } else {
                put_f32(p, row[x]);
            }
        }
    });
}

// Codes block b exactly: a lifting record (flagged as such when the file is lossy), or a
// stored record when that is smaller. Its min-max header is the range of its voxels.
// `constant`: the block is constant (block_is_constant), so its lifting transform is known
// without running it: every cell average is the value, every detail 0 (edge replication
// fills the padding with it too).
template <class T>
void encode_exact(const T* src, const BlockGrid& grid, uint64_t b, bool lossy_file, BlockOut& bo,
                  bool constant = false) {
    const GridCoord o = grid.origin(b);
    const Dims ext = grid.extent(b);
    static thread_local std::vector<int64_t> q(kBlockVoxels);
    int64_t avg_q[kCellsPerBlock];
    bo.kept = 0;
    const uint8_t flag = lossy_file ? kLiftingRecordFlag : 0;
    if (constant) {
        // What write_record makes of 64 equal averages and no detail: a constant record.
        const T first = src[o.x + uint64_t(grid.dims.x) * (o.y + uint64_t(grid.dims.y) * o.z)];
        bo.record.assign(1, uint8_t(uint8_t(RecordKind::kConstant) | flag));
        put_varint(bo.record, zigzag(lifting_input(first)));
    } else {
        lift_block(src, grid.dims, o, avg_q, q.data());
        write_record(avg_q, q.data(), bo.record, bo.kept, flag);
    }
    bo.stored = bo.record.size() > stored_record_bytes(ext, sizeof(T));
    if (bo.stored) {
        write_stored(src, grid, b, bo.record);
        bo.kept = 0;
    }
    bo.exact = lossy_file || bo.stored;
    block_voxel_range(src, grid.dims, o, ext, bo.min, bo.max);
    if (bo.min > bo.max) bo.min = bo.max = std::numeric_limits<float>::quiet_NaN();  // all NaN
    bo.sum_sq_err = 0;
    bo.max_err = 0;
    bo.dropped = 0;
}

}  // namespace wvol::detail
