// On-disk layout of .wvol (formats/wvol.md is normative; keep them in step).
//
//   file := header(128 | 224 | 232 + scene_size) block_index(16 * n_blocks)
//           chunk_table(32 * n_chunks) index_checksum(8) chunk_payloads...
//
// Every multi-byte field is little-endian and read field by field; no struct is ever
// memcpy'd from the file.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "wvol/block_grid.h"

namespace wvol::detail {

inline constexpr uint8_t kMagic[8] = {0x89, 'W', 'V', 'O', 'L', 0x0D, 0x0A, 0x1A};
// Major 2 adds exact blocks (stored records, lifting records in lossy files); major 3 the
// modelled chunks (chunk codec 2). Writers write the lowest major whose features the file
// uses, so files without them stay readable by older readers.
inline constexpr uint16_t kMajorVersion = 3;
inline constexpr uint16_t kExactMajorVersion = 2;
inline constexpr uint16_t kOldestMajorVersion = 1;
// Minor 1 appends origin and direction to the header. Writers write minor 0 (and its
// 128-byte header) whenever the geometry is the default, so those files are unchanged.
// Minor 2 appends the scene section; writers write it only for a scene.
inline constexpr uint16_t kMinorVersion = 2;
inline constexpr uint32_t kHeaderBytes = 128;        // minor 0
inline constexpr uint32_t kHeaderBytesMinor1 = 224;  // minor 1 and later: at least this
inline constexpr uint32_t kHeaderBytesMinor2 = 232;  // minor 2 and later: plus scene_size
inline constexpr uint32_t kMaxSceneBytes = 65536;    // scene_size
inline constexpr uint32_t kMaxSceneIntervals = 1024;
inline constexpr uint32_t kIndexEntryBytes = 16;
inline constexpr uint32_t kChunkEntryBytes = 32;
inline constexpr uint32_t kChecksumBytes = 8;

// The block grid (kBlockEdge, kBlockVoxels, kCellsPerBlock, blocks_along, BlockGrid) is the
// public one of wvol/block_grid.h; the header's block_log2 field names its edge.
inline constexpr int kBlockLog2 = 4;
static_assert(kBlockEdge == 1u << kBlockLog2);
inline constexpr int kCoefsPerCell = 64;  // 1 average + 7 level-2 + 56 level-1 details
inline constexpr uint64_t kDetailsPerBlock = kCellsPerBlock * (kCoefsPerCell - 1);
// An upper bound on one record's size (formats/wvol.md, "Chunk table"): the kind, 64
// averages and 4032 values as 10-byte varints, the cell mask, 10 significance bytes a cell.
inline constexpr uint64_t kMaxRecordBytes =
    1 + kCellsPerBlock * 10 + 8 + kCellsPerBlock * 10 + kDetailsPerBlock * 10;
static_assert(kMaxRecordBytes == 41609);
// Bounds a chunk to ~42 MB, inside zstd's default decoder window (2^27).
inline constexpr uint32_t kMaxBlocksPerChunk = 1024;
// The largest Window_Size a chunk's zstd frame may declare (formats/wvol.md, "Chunk table").
inline constexpr uint64_t kMaxZstdWindow = uint64_t(1) << 27;

// Header field offsets.
namespace hdr {
inline constexpr size_t kMagicOff = 0;         // 8B
inline constexpr size_t kMajor = 8;            // 2B
inline constexpr size_t kMinor = 10;           // 2B
inline constexpr size_t kHeaderSize = 12;      // 4B
inline constexpr size_t kDimX = 16;            // 4B
inline constexpr size_t kDimY = 20;            // 4B
inline constexpr size_t kDimZ = 24;            // 4B
inline constexpr size_t kVoxelType = 28;       // 1B
inline constexpr size_t kTransform = 29;       // 1B
inline constexpr size_t kBlockLog2Off = 30;    // 1B
inline constexpr size_t kReserved31 = 31;      // 1B, zero
inline constexpr size_t kSpacing = 32;         // 3 x 8B float64
inline constexpr size_t kStepAverage = 56;     // 4B float32
inline constexpr size_t kStepLevel2 = 60;      // 4B float32
inline constexpr size_t kStepLevel1 = 64;      // 4B float32
inline constexpr size_t kKeepPercent = 68;     // 4B float32
inline constexpr size_t kKeptDetails = 72;     // 8B
inline constexpr size_t kBlocksPerChunk = 80;  // 4B
inline constexpr size_t kChunkCount = 84;      // 4B
inline constexpr size_t kPayloadBytes = 88;    // 8B, sum of uncompressed chunk sizes
inline constexpr size_t kFileBytes = 96;       // 8B, total file size
inline constexpr size_t kFlags = 104;          // 4B, zero
inline constexpr size_t kReservedTail = 108;   // 20B, zero (major 1 and 2)
inline constexpr size_t kMaxError = 108;       // major 3: 8B float64, the error bound, 0 for none
inline constexpr size_t kClampMin = 116;       // major 3, flag kFlagClamp: 4B float32
inline constexpr size_t kClampMax = 120;       // major 3, flag kFlagClamp: 4B float32
inline constexpr size_t kReservedTail3 = 124;  // major 3: 4B, zero
inline constexpr size_t kOrigin = 128;         // minor 1: 3 x 8B float64
inline constexpr size_t kDirection = 152;      // minor 1: 9 x 8B float64, row-major
inline constexpr size_t kSceneSize = 224;      // minor 2: 4B, bytes from kScene to header end
inline constexpr size_t kSceneReserved = 228;  // minor 2: 4B, zero
inline constexpr size_t kScene = 232;          // minor 2: the scene section
}  // namespace hdr

// Header flags (major 3). kFlagClamp: transform-1 output is clamped to [clamp_min, clamp_max].
inline constexpr uint32_t kFlagClamp = 1;

// Scene section, at hdr::kScene (offsets relative to it):
//   0  u32 interval_count N (1..1024)   4  u32 reserved, zero
//   8  N x (f64 lo, f64 hi)             8 + 16N  u32 text_bytes, then the text (UTF-8, no NUL)
// then zero padding to a multiple of 8: scene_size.
inline constexpr uint64_t scene_content_bytes(uint64_t intervals, uint64_t text_bytes) {
    return 8 + 16 * intervals + 4 + text_bytes;
}
inline constexpr uint64_t scene_section_bytes(uint64_t intervals, uint64_t text_bytes) {
    return (scene_content_bytes(intervals, text_bytes) + 7) / 8 * 8;
}

enum class Transform : uint8_t {
    kHaarAverage = 1,   // lossy: averaging Haar, quantized details
    kHaarLifting = 2,   // lossless: integer S-transform (lifting)
};

// kModel (major 3): the records coded by record_model.h's context model.
enum class ChunkCodec : uint8_t { kStored = 0, kZstd = 1, kModel = 2 };

// Block record kinds inside an uncompressed chunk payload.
enum class RecordKind : uint8_t {
    kConstant = 0,  // one average, no details
    kGeneral = 1,   // 64 averages, cell mask, significance, values
    kStored = 2,    // major 2: the block's in-volume voxels, verbatim
};
// A stored record's size: the kind byte and the block's in-volume voxels.
inline uint64_t stored_record_bytes(const Dims& extent, uint64_t voxel_bytes) {
    return 1 + extent.count() * voxel_bytes;
}
// Major 2, lossy files: kind bit 7 marks a constant or general record of the integer
// lifting transform, i.e. an exact block.
inline constexpr uint8_t kLiftingRecordFlag = 0x80;

// A direction matrix a file may hold: finite, with a nonzero determinant.
inline bool valid_direction(const double d[9]) {
    for (int i = 0; i < 9; ++i)
        if (!std::isfinite(d[i])) return false;
    const double det = d[0] * (d[4] * d[8] - d[5] * d[7]) - d[1] * (d[3] * d[8] - d[5] * d[6]) +
                       d[2] * (d[3] * d[7] - d[4] * d[6]);
    return std::isfinite(det) && det != 0;
}

// ---- little-endian field I/O ----
inline void put_u8(std::vector<uint8_t>& out, uint8_t v) { out.push_back(v); }
inline void put_u16(uint8_t* p, uint16_t v) { p[0] = uint8_t(v); p[1] = uint8_t(v >> 8); }
inline void put_u32(uint8_t* p, uint32_t v) {
    for (int i = 0; i < 4; ++i) p[i] = uint8_t(v >> (8 * i));
}
inline void put_u64(uint8_t* p, uint64_t v) {
    for (int i = 0; i < 8; ++i) p[i] = uint8_t(v >> (8 * i));
}
inline void put_f32(uint8_t* p, float v) {
    uint32_t u;
    std::memcpy(&u, &v, 4);
    put_u32(p, u);
}
inline void put_f64(uint8_t* p, double v) {
    uint64_t u;
    std::memcpy(&u, &v, 8);
    put_u64(p, u);
}
inline uint16_t get_u16(const uint8_t* p) { return uint16_t(p[0] | (p[1] << 8)); }
inline uint32_t get_u32(const uint8_t* p) {
    return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}
inline uint64_t get_u64(const uint8_t* p) { return uint64_t(get_u32(p)) | uint64_t(get_u32(p + 4)) << 32; }
inline float get_f32(const uint8_t* p) {
    uint32_t u = get_u32(p);
    float v;
    std::memcpy(&v, &u, 4);
    return v;
}
inline double get_f64(const uint8_t* p) {
    uint64_t u = get_u64(p);
    double v;
    std::memcpy(&v, &u, 8);
    return v;
}

// Reserved bytes and padding must be zero.
inline bool all_zero(const uint8_t* p, size_t n) {
    for (size_t i = 0; i < n; ++i)
        if (p[i]) return false;
    return true;
}

// ---- zigzag LEB128 varints (record payloads) ----
inline uint64_t zigzag(int64_t v) { return (uint64_t(v) << 1) ^ uint64_t(v >> 63); }
inline int64_t unzigzag(uint64_t u) { return int64_t(u >> 1) ^ -int64_t(u & 1); }
inline void put_varint(std::vector<uint8_t>& out, uint64_t v) {
    while (v >= 0x80) {
        out.push_back(uint8_t(v | 0x80));
        v >>= 7;
    }
    out.push_back(uint8_t(v));
}

// Bounds-checked reader over one block record. Any overrun sets `bad` and returns 0,
// so a corrupt record cannot read past its end; the caller checks `bad` once.
struct ByteReader {
    const uint8_t* p;
    const uint8_t* end;
    bool bad = false;

    uint8_t u8() {
        if (p >= end) { bad = true; return 0; }
        return *p++;
    }
    uint64_t u64() {
        if (end - p < 8) { bad = true; p = end; return 0; }
        uint64_t v = get_u64(p);
        p += 8;
        return v;
    }
    uint64_t varint() {
        // Most stored values fit one byte; keep that path short.
        if (p < end && !(*p & 0x80)) return *p++;
        uint64_t v = 0;
        for (int shift = 0; shift < 64; shift += 7) {
            if (p >= end) { bad = true; return 0; }
            uint8_t b = *p++;
            v |= uint64_t(b & 0x7F) << shift;
            if (!(b & 0x80)) {
                // Canonical only: no zero high byte, and a tenth byte carries just bit 63.
                if ((shift > 0 && b == 0) || (shift == 63 && b > 1)) bad = true;
                return v;
            }
        }
        bad = true;
        return 0;
    }
    int64_t svarint() { return unzigzag(varint()); }
};

}  // namespace wvol::detail
