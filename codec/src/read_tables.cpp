// Reader, second stage: the chunk table, the block index and the checksums (read_tables.h).
#include "read_tables.h"

#include <xxhash.h>

#include <algorithm>
#include <cmath>

#include "check.h"
#include "parallel.h"

namespace wvol::detail {
namespace {

// Where the index checksum is stored: the header, block index and chunk table lie before it.
uint64_t index_end(const FileHeader& h) {
    return h.header_size + h.grid.count() * kIndexEntryBytes + uint64_t(h.chunk_count) * kChunkEntryBytes;
}

// Checks 19-23: the file is as long as the header says and holds the whole index, whose
// checksum matches; the payload size is plausible.
Status check_size_and_index(const uint8_t* data, size_t size, const FileHeader& h) {
    const uint64_t end = index_end(h);
    if (h.file_bytes != size) {
        WVOL_ERROR_IF(size < h.file_bytes, ErrorCode::kTruncated, "file is truncated: ", size, " of ",
                      h.file_bytes, " bytes");
        return Status::Corrupt(message("file has ", size - h.file_bytes, " trailing bytes"));
    }
    WVOL_ERROR_IF(size < end + kChecksumBytes, ErrorCode::kTruncated,
                  "file is truncated inside the block index");
    WVOL_ERROR_IF(XXH64(data, end, 0) != get_u64(data + end), ErrorCode::kChecksumMismatch,
                  "header or index checksum mismatch");
    WVOL_CORRUPT_IF(h.payload_bytes > h.grid.count() * kMaxRecordBytes, "payload size is implausible");
    return Status::Ok();
}

// Checks 24-31: chunks lie back to back from the index checksum to the end of the file,
// each of a plausible size and a known codec.
Status read_chunk_table(const uint8_t* data, size_t size, const FileHeader& h,
                        std::vector<ChunkEntry>& chunks) {
    const uint64_t nblocks = h.grid.count();
    const uint32_t bpc = h.blocks_per_chunk;
    const uint8_t* table = data + h.header_size + nblocks * kIndexEntryBytes;
    chunks.resize(h.chunk_count);
    uint64_t at = index_end(h) + kChecksumBytes, raw_total = 0;
    for (uint32_t ci = 0; ci < h.chunk_count; ++ci) {
        const uint8_t* e = table + uint64_t(ci) * kChunkEntryBytes;
        ChunkEntry& c = chunks[ci];
        c = {get_u64(e), get_u32(e + 8), get_u32(e + 12), get_u64(e + 16), e[24]};
        WVOL_CORRUPT_IF(c.offset != at, "chunk ", ci, " is not where the table says");
        WVOL_ERROR_IF(c.stored > size - at, ErrorCode::kTruncated, "chunk ", ci,
                      " runs past the end of the file");
        const uint64_t blocks_here = std::min<uint64_t>(bpc, nblocks - uint64_t(ci) * bpc);
        WVOL_CORRUPT_IF(c.raw > blocks_here * kMaxRecordBytes, "chunk ", ci, " claims an implausible size");
        WVOL_CORRUPT_IF(c.codec > uint8_t(h.major >= 3 ? ChunkCodec::kModel : ChunkCodec::kZstd), "chunk ", ci,
                        " has unknown codec ", c.codec);
        WVOL_CORRUPT_IF(c.codec == uint8_t(ChunkCodec::kStored) && c.stored != c.raw, "stored chunk ", ci,
                        " sizes differ");
        WVOL_CORRUPT_IF(h.check_reserved && !all_zero(e + 25, 7), "reserved chunk-table bytes are not zero");
        at += c.stored;
        raw_total += c.raw;
    }
    WVOL_CORRUPT_IF(at != size, "chunks do not end at the end of the file");
    WVOL_CORRUPT_IF(raw_total != h.payload_bytes, "chunk sizes do not add up to the payload size");
    return Status::Ok();
}

// A min-max header a block of `type` may hold: float ranges ordered or both NaN (every voxel
// NaN); integer ranges ordered, whole and inside the type.
bool valid_range(VoxelType type, float mn, float mx) {
    double lo = 0, hi = 0;
    switch (type) {
        case VoxelType::kU8: hi = 255; break;
        case VoxelType::kI16:
            lo = -32768;
            hi = 32767;
            break;
        case VoxelType::kU16: hi = 65535; break;
        case VoxelType::kF32: return mn <= mx || (std::isnan(mn) && std::isnan(mx));
    }
    return mn <= mx && mn >= lo && mx <= hi && mn == std::floor(mn) && mx == std::floor(mx);
}

// Checks 32-34: each chunk's records lie back to back, in block order, and fill it; every
// min-max header is well formed.
Status read_block_index(const uint8_t* data, const FileHeader& h, const std::vector<ChunkEntry>& chunks,
                        FileTables& t) {
    const uint64_t nblocks = h.grid.count();
    const uint32_t bpc = h.blocks_per_chunk;
    const uint8_t* index = data + h.header_size;
    t.record_offset.resize(nblocks);
    t.record_size.resize(nblocks);
    t.block_min.resize(nblocks);
    t.block_max.resize(nblocks);
    for (uint64_t b = 0; b < nblocks; ++b) {
        const uint8_t* e = index + b * kIndexEntryBytes;
        const uint32_t off = t.record_offset[b] = get_u32(e);
        const uint32_t rec_size = t.record_size[b] = get_u32(e + 4);
        const float mn = get_f32(e + 8), mx = get_f32(e + 12);
        const uint64_t ci = b / bpc;
        const uint32_t expect = (b % bpc == 0) ? 0 : t.record_offset[b - 1] + t.record_size[b - 1];
        WVOL_CORRUPT_IF(off != expect || rec_size == 0 || uint64_t(off) + rec_size > chunks[ci].raw, "block ",
                        b, " record lies outside its chunk");
        const bool last_in_chunk = (b + 1) % bpc == 0 || b + 1 == nblocks;
        WVOL_CORRUPT_IF(last_in_chunk && off + rec_size != chunks[ci].raw, "chunk ", ci,
                        " has bytes outside any block record");
        WVOL_CORRUPT_IF(!valid_range(h.type, mn, mx), "block ", b, " has an invalid min-max header");
        t.block_min[b] = mn;
        t.block_max[b] = mx;
    }
    return Status::Ok();
}

}  // namespace

Result<FileTables> read_tables(const uint8_t* data, size_t size, const FileHeader& header) {
    WVOL_RETURN_IF_ERROR(check_size_and_index(data, size, header));
    FileTables t;
    WVOL_RETURN_IF_ERROR(read_chunk_table(data, size, header, t.chunks));
    WVOL_RETURN_IF_ERROR(read_block_index(data, header, t.chunks, t));
    return t;
}

Status verify_chunk_checksums(const uint8_t* data, const std::vector<ChunkEntry>& chunks, int threads) {
    std::vector<uint8_t> damaged(chunks.size(), 0);
    parallel_for(chunks.size(), threads, 8, [&](uint64_t ci, int) {
        const ChunkEntry& c = chunks[ci];
        damaged[ci] = XXH64(data + c.offset, c.stored, 0) != c.hash;
    });
    for (size_t ci = 0; ci < chunks.size(); ++ci)
        WVOL_ERROR_IF(damaged[ci], ErrorCode::kChecksumMismatch, "chunk ", ci, " checksum mismatch");
    return Status::Ok();
}

}  // namespace wvol::detail
