// Reader, second stage: the tables that follow the header (formats/wvol.md, "Block index",
// "Chunk table", "Checksums"; decoder validation checks 19-35). Once they pass, every
// record lies inside its chunk and every chunk inside the file.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "read_header.h"

namespace wvol::detail {

struct ChunkEntry {
    uint64_t offset = 0;  // of its stored bytes in the file
    uint32_t stored = 0;  // bytes in the file
    uint32_t raw = 0;     // bytes of its payload, uncompressed
    uint64_t hash = 0;    // XXH64 of the stored bytes
    uint8_t codec = 0;    // ChunkCodec
};

struct FileTables {
    std::vector<ChunkEntry> chunks;
    // Per block: where its record lies in its chunk's payload.
    std::vector<uint32_t> record_offset, record_size;
    // Per block: the min-max header, the decoded range of its in-volume voxels.
    std::vector<float> block_min, block_max;
};

// Checks the file's size, the index checksum (header, block index, chunk table), then the
// chunk table and the block index field by field.
Result<FileTables> read_tables(const uint8_t* data, size_t size, const FileHeader& header);

// Every chunk checksum, before any chunk is inflated: hashing is cheap next to zstd and
// record expansion, so a damaged file is refused at once, naming its first bad chunk.
Status verify_chunk_checksums(const uint8_t* data, const std::vector<ChunkEntry>& chunks, int threads);

}  // namespace wvol::detail
