// Encoder: the file (encoder.h, write_file; formats/wvol.md, "File layout"): the blocks'
// records gathered into chunks and compressed in parallel, then the header, the block
// index, the chunk table and the chunks, and last the index checksum, which covers the
// header's geometry and scene too.
#include <xxhash.h>
#include <zstd.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <limits>
#include <new>

#include "check.h"
#include "encoder.h"
#include "layout.h"
#include "parallel.h"
#include "record_model.h"
#include "scene_encode.h"

namespace wvol::detail {
namespace {

struct Chunk {
    std::vector<uint8_t> stored;  // the bytes in the file
    uint32_t raw_size = 0;
    ChunkCodec codec = ChunkCodec::kZstd;
    uint64_t hash = 0;
};

// Blocks [0, n) as one chunk: their records concatenated (each one's offset into
// rec_offset when given) and compressed. Keeps the smallest of the model, zstd and the
// records as they are; `try_zstd` false leaves zstd out where the model runs (an estimate:
// zstd only ever shrinks the chunk further). False when zstd fails (out of memory).
bool compress_chunk(const BlockOut* blocks, uint64_t n, const EncodeOptions& opt, bool try_zstd, ZSTD_CCtx*& cctx,
                    Chunk& ch, uint32_t* rec_offset) {
    std::vector<uint8_t> raw;
    std::vector<uint32_t> sizes;
    for (uint64_t b = 0; b < n; ++b) {
        if (rec_offset) rec_offset[b] = uint32_t(raw.size());
        raw.insert(raw.end(), blocks[b].record.begin(), blocks[b].record.end());
        sizes.push_back(uint32_t(blocks[b].record.size()));
    }
    ch.raw_size = uint32_t(raw.size());
    std::vector<uint8_t> modelled;
    bool model_ok = false;  // (an empty stream is a valid one: constant records of 0)
    if (opt.entropy == EntropyStage::kModel) model_ok = model_encode_chunk(raw.data(), sizes, modelled);
    size_t zn = SIZE_MAX;
    std::vector<uint8_t> z;
    if (try_zstd || !model_ok) {
        if (!cctx) cctx = ZSTD_createCCtx();
        z.resize(ZSTD_compressBound(raw.size()));
        zn = cctx ? ZSTD_compressCCtx(cctx, z.data(), z.size(), raw.data(), raw.size(), opt.zstd_level)
                  : size_t(-1);
        if (ZSTD_isError(zn)) return false;
    }
    if (model_ok && modelled.size() < std::min(zn, raw.size())) {
        ch.stored = std::move(modelled);
        ch.codec = ChunkCodec::kModel;
    } else if (zn < raw.size()) {
        z.resize(zn);
        ch.stored = std::move(z);
        ch.codec = ChunkCodec::kZstd;
    } else {
        // Incompressible (noise): store as is, so the file never grows past the raw records.
        ch.stored = std::move(raw);
        ch.codec = ChunkCodec::kStored;
    }
    return true;
}

// Chunks 0, every, 2 every, ... of the nblocks `blocks` compressed in parallel into
// `chunks` (one each; every = 1: all of them). rec_offset, when given, gets each record's
// offset in its chunk.
Status compress_chunks(const BlockOut* blocks, uint64_t nblocks, const EncodeOptions& opt, bool try_zstd,
                       std::vector<Chunk>& chunks, uint32_t* rec_offset, uint32_t every = 1) {
    const uint32_t bpc = opt.blocks_per_chunk;
    std::atomic<bool> failed{false};
    const int workers = resolve_threads(opt.threads);
    std::vector<ZSTD_CCtx*> ctx(size_t(workers), nullptr);
    parallel_for(chunks.size(), workers, 1, [&](uint64_t ci, int w) {
        const uint64_t b0 = ci * every * bpc, b1 = std::min(nblocks, b0 + bpc);
        if (!compress_chunk(blocks + b0, b1 - b0, opt, try_zstd, ctx[size_t(w)], chunks[ci],
                            rec_offset ? rec_offset + b0 : nullptr))
            failed = true;
    });
    for (auto* c : ctx) ZSTD_freeCCtx(c);
    if (failed) return Status(ErrorCode::kOutOfMemory, "zstd compression failed (out of memory)");
    return Status::Ok();
}


// The header at h, all but the index checksum: fields, geometry (minor 1) and scene (minor 2).
void write_header(const Plan& plan, const VolumeView& vol, const EncodeOptions& opt, const FileTotals& totals,
                  uint8_t* h) {
    std::memcpy(h, kMagic, 8);
    put_u16(h + hdr::kMajor, totals.any_model || plan.max_error > 0 || plan.clamp ? kMajorVersion
                             : totals.any_exact ? kExactMajorVersion
                                                : kOldestMajorVersion);
    put_u16(h + hdr::kMinor, plan.minor);
    put_u32(h + hdr::kHeaderSize, plan.header_bytes);
    put_u32(h + hdr::kDimX, plan.grid.dims.x);
    put_u32(h + hdr::kDimY, plan.grid.dims.y);
    put_u32(h + hdr::kDimZ, plan.grid.dims.z);
    h[hdr::kVoxelType] = uint8_t(plan.type);
    h[hdr::kTransform] = uint8_t(plan.transform);
    h[hdr::kBlockLog2Off] = kBlockLog2;
    for (int i = 0; i < 3; ++i) put_f64(h + hdr::kSpacing + 8 * i, vol.spacing[i]);
    put_f32(h + hdr::kStepAverage, plan.step_avg);
    put_f32(h + hdr::kStepLevel2, plan.step_l2);
    put_f32(h + hdr::kStepLevel1, plan.step_l1);
    put_f32(h + hdr::kKeepPercent, plan.keep);
    put_u64(h + hdr::kKeptDetails, totals.kept);
    put_u32(h + hdr::kBlocksPerChunk, opt.blocks_per_chunk);
    put_u32(h + hdr::kChunkCount, totals.chunks);
    put_u64(h + hdr::kPayloadBytes, totals.payload_bytes);
    put_u64(h + hdr::kFileBytes, totals.file_bytes);
    if (plan.max_error > 0) put_f64(h + hdr::kMaxError, plan.max_error);
    if (plan.clamp) {
        put_u32(h + hdr::kFlags, kFlagClamp);
        put_f32(h + hdr::kClampMin, plan.clamp_min);
        put_f32(h + hdr::kClampMax, plan.clamp_max);
    }
    if (plan.minor >= 1) {
        for (int i = 0; i < 3; ++i) put_f64(h + hdr::kOrigin + 8 * i, vol.origin[i]);
        for (int i = 0; i < 9; ++i) put_f64(h + hdr::kDirection + 8 * i, vol.direction[i]);
    }
    if (plan.minor >= 2) write_scene(opt.scene, plan.header_bytes, h);
}

}  // namespace

uint64_t table_end_offset(const Plan& plan, uint64_t nblocks, uint64_t nchunks) {
    return plan.header_bytes + nblocks * kIndexEntryBytes + nchunks * kChunkEntryBytes;
}

Result<uint64_t> estimate_file_bytes(const Plan& plan, const EncodeOptions& opt,
                                     const std::vector<BlockOut>& blocks, uint32_t sample_every) {
    const uint64_t nchunks = chunk_count(blocks.size(), opt.blocks_per_chunk);
    const uint64_t tables = chunks_start(plan, blocks.size(), opt.blocks_per_chunk);
    if (!chunk_sampled(1, nchunks, sample_every)) {
        const uint64_t bpc = opt.blocks_per_chunk;
        std::vector<Chunk> chunks((nchunks + sample_every - 1) / sample_every);
        WVOL_RETURN_IF_ERROR(compress_chunks(blocks.data(), blocks.size(), opt, false, chunks, nullptr, sample_every));
        uint64_t bytes = 0, sampled_blocks = 0;
        for (uint64_t i = 0; i < chunks.size(); ++i) {
            bytes += chunks[i].stored.size();
            const uint64_t b0 = i * sample_every * bpc;
            sampled_blocks += std::min<uint64_t>(blocks.size(), b0 + bpc) - b0;
        }
        return tables + uint64_t(double(bytes) * double(blocks.size()) / double(sampled_blocks));
    }
    std::vector<Chunk> chunks(nchunks);
    WVOL_RETURN_IF_ERROR(compress_chunks(blocks.data(), blocks.size(), opt, false, chunks, nullptr));
    uint64_t bytes = tables;
    for (const Chunk& ch : chunks) bytes += ch.stored.size();
    return bytes;
}

FileWriter::FileWriter(const Plan& plan, const EncodeOptions& opt, FileSink& sink, uint64_t nblocks)
    : FileWriter(opt, sink, nblocks, nblocks, chunks_start(plan, nblocks, opt.blocks_per_chunk)) {}

FileWriter::FileWriter(const EncodeOptions& opt, FileSink& sink, uint64_t nblocks, uint64_t blocks_here,
                       uint64_t data_offset)
    : opt_(opt), sink_(sink), blocks_here_(blocks_here),
      nchunks_(chunk_count(nblocks, opt.blocks_per_chunk)), at_(data_offset) {
    index_.assign(blocks_here * kIndexEntryBytes, 0);
    chunk_table_.assign(chunk_count(blocks_here, opt.blocks_per_chunk) * kChunkEntryBytes, 0);
}

Status FileWriter::flush() {
    if (!pending_.empty()) WVOL_RETURN_IF_ERROR(write_chunks(pending_.data(), pending_.size()));
    pending_.clear();
    if (next_block_ != blocks_here_)
        return Status(ErrorCode::kInvalidArgument,
                      message("the writer was given ", next_block_, " of ", blocks_here_, " blocks"));
    return Status::Ok();
}

void FileWriter::shift_chunks(uint64_t by) {
    for (uint64_t c = 0; c < next_chunk_; ++c) {
        uint8_t* e = chunk_table_.data() + c * kChunkEntryBytes;
        put_u64(e, get_u64(e) + by);
    }
}

void FileTotals::merge(const FileTotals& o) {
    any_exact |= o.any_exact;
    any_model |= o.any_model;
    kept += o.kept;
    payload_bytes += o.payload_bytes;
}

Status write_head(const Plan& plan, const VolumeView& vol, const EncodeOptions& opt, FileSink& sink,
                  const FileTotals& totals, const std::vector<uint8_t>& index,
                  const std::vector<uint8_t>& chunk_table) {
    const uint64_t nblocks = index.size() / kIndexEntryBytes, nchunks = chunk_table.size() / kChunkEntryBytes;
    const uint64_t table_end = table_end_offset(plan, nblocks, nchunks);
    std::vector<uint8_t> head(table_end + kChecksumBytes, 0);
    write_header(plan, vol, opt, totals, head.data());
    std::memcpy(head.data() + plan.header_bytes, index.data(), index.size());
    std::memcpy(head.data() + plan.header_bytes + index.size(), chunk_table.data(), chunk_table.size());
    put_u64(head.data() + table_end, XXH64(head.data(), table_end, 0));
    return sink.write_at(0, head.data(), head.size());
}

Status FileWriter::write_chunks(const BlockOut* blocks, uint64_t n) {
    const uint32_t bpc = opt_.blocks_per_chunk;
    std::vector<Chunk> chunks(chunk_count(n, bpc));
    std::vector<uint32_t> rec_offset(n);
    WVOL_RETURN_IF_ERROR(compress_chunks(blocks, n, opt_, true, chunks, rec_offset.data()));
    for (uint64_t i = 0; i < n; ++i) {
        uint8_t* e = index_.data() + (next_block_ + i) * kIndexEntryBytes;
        put_u32(e, rec_offset[i]);
        put_u32(e + 4, uint32_t(blocks[i].record.size()));
        put_f32(e + 8, blocks[i].min);
        put_f32(e + 12, blocks[i].max);
        totals_.any_exact |= blocks[i].exact;
        totals_.kept += blocks[i].kept;
    }
    next_block_ += n;
    for (const Chunk& ch : chunks) {
        uint8_t* e = chunk_table_.data() + next_chunk_++ * kChunkEntryBytes;
        put_u64(e, at_);
        put_u32(e + 8, uint32_t(ch.stored.size()));
        put_u32(e + 12, ch.raw_size);
        put_u64(e + 16, XXH64(ch.stored.data(), ch.stored.size(), 0));
        e[24] = uint8_t(ch.codec);
        WVOL_RETURN_IF_ERROR(sink_.write_at(at_, ch.stored.data(), ch.stored.size()));
        at_ += ch.stored.size();
        totals_.payload_bytes += ch.raw_size;
        totals_.any_model |= ch.codec == ChunkCodec::kModel;
    }
    return Status::Ok();
}

Status FileWriter::add(const BlockOut* blocks, uint64_t n) {
    const uint32_t bpc = opt_.blocks_per_chunk;
    if (!pending_.empty()) {
        const uint64_t take = std::min<uint64_t>(n, bpc - pending_.size());
        pending_.insert(pending_.end(), blocks, blocks + take);
        blocks += take, n -= take;
        if (pending_.size() < bpc) return Status::Ok();
        WVOL_RETURN_IF_ERROR(write_chunks(pending_.data(), pending_.size()));
        pending_.clear();
    }
    const uint64_t whole = n / bpc * bpc;
    if (whole) WVOL_RETURN_IF_ERROR(write_chunks(blocks, whole));
    pending_.assign(blocks + whole, blocks + n);
    return Status::Ok();
}

Status FileWriter::finish(const Plan& plan, const VolumeView& vol, EncodeStats& stats) {
    WVOL_RETURN_IF_ERROR(flush());
    totals_.chunks = uint32_t(nchunks_);
    totals_.file_bytes = at_;
    stats.kept_details = totals_.kept;
    stats.file_bytes = at_;
    return write_head(plan, vol, opt_, sink_, totals_, index_, chunk_table_);
}

Result<std::vector<uint8_t>> write_file(const Plan& plan, const VolumeView& vol, const EncodeOptions& opt,
                                        const std::vector<BlockOut>& blocks, EncodeStats& stats) {
    const uint64_t nchunks = chunk_count(blocks.size(), opt.blocks_per_chunk);
    if (nchunks > std::numeric_limits<uint32_t>::max())
        return Status(ErrorCode::kTooLarge, "too many chunks; raise blocks_per_chunk");
    MemorySink sink;
    FileWriter w(plan, opt, sink, blocks.size());
    WVOL_RETURN_IF_ERROR(w.add(blocks.data(), blocks.size()));
    WVOL_RETURN_IF_ERROR(w.finish(plan, vol, stats));
    return std::move(sink.bytes);
}

}  // namespace wvol::detail
