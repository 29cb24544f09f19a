// Reader, third stage: a chunk's stored bytes into the random-access form of its blocks
// (decoder validation checks 36-43): inflated by zstd or the record model, then each record
// expanded (expand_record.h). Opening eagerly (open.cpp) runs it on every chunk at open;
// opening lazily (chunk_cache.h) on one chunk when it is first touched.
#pragma once

#include <zstd.h>

#include <cstdint>
#include <memory>

#include "expand_record.h"
#include "read_tables.h"
#include "volume_impl.h"

namespace wvol::detail {

// Where a chunk's blocks go: the entries of its first block, the rest following.
struct ChunkTarget {
    CellEntry* cells;  // 64 a block
    BlockRef* refs;    // payload pointers are left for the caller to set from the offsets
    uint8_t* code;
};

// Chunk ci's `stored` bytes (t.chunks[ci].stored of them, checksum already verified),
// inflated and its records expanded into `target` and `out`. `dctx` is created on first use.
Status expand_chunk(const uint8_t* stored, const FileHeader& h, const FileTables& t, uint64_t ci,
                    ZSTD_DCtx*& dctx, ChunkTarget target, ChunkExpansion& out);

// The volume as far as header and tables describe it (its block ranges moved out of `t`);
// with `eager`, its entries allocated for every block's expansion.
std::shared_ptr<VolumeImpl> new_volume(const FileHeader& h, FileTables& t, bool eager);

}  // namespace wvol::detail
