// Reader, third stage (read_chunks.h): one chunk into the random-access form.
#define ZSTD_STATIC_LINKING_ONLY  // ZSTD_getFrameHeader, for the frame's window size
#include "read_chunks.h"

#include <algorithm>

#include "check.h"
#include "dispatch.h"
#include "kernels.h"
#include "record_model.h"

namespace wvol::detail {
namespace {

// Checks 36-37 and the window limit: a zstd chunk is one frame of the declared sizes,
// inflated into `raw`.
Status inflate_chunk(const uint8_t* stored, const ChunkEntry& c, uint64_t ci, ZSTD_DCtx*& dctx,
                     std::vector<uint8_t>& raw) {
    const unsigned long long fcs = ZSTD_getFrameContentSize(stored, c.stored);
    ZSTD_frameHeader frame;
    WVOL_CORRUPT_IF(fcs != c.raw || ZSTD_findFrameCompressedSize(stored, c.stored) != c.stored ||
                        ZSTD_getFrameHeader(&frame, stored, c.stored) != 0,
                    "chunk ", ci, " is not one zstd frame of the declared size");
    // The one-shot decoder does not apply the window limit that streaming decoders keep,
    // so the spec's limit is checked here.
    WVOL_CORRUPT_IF(frame.windowSize > kMaxZstdWindow, "chunk ", ci, " declares a zstd window of ",
                    frame.windowSize, " bytes, above the limit of ", kMaxZstdWindow);
    raw.resize(c.raw);
    if (!dctx) dctx = ZSTD_createDCtx();
    WVOL_ERROR_IF(!dctx, ErrorCode::kOutOfMemory, "out of memory for a zstd context");
    const size_t n = ZSTD_decompressDCtx(dctx, raw.data(), raw.size(), stored, c.stored);
    WVOL_CORRUPT_IF(ZSTD_isError(n) || n != c.raw, "chunk ", ci, " does not decompress");
    return Status::Ok();
}

}  // namespace

Status expand_chunk(const uint8_t* stored, const FileHeader& h, const FileTables& t, uint64_t ci,
                    ZSTD_DCtx*& dctx, ChunkTarget target, ChunkExpansion& out) {
    const ChunkEntry& c = t.chunks[ci];
    const uint8_t* payload = stored;
    std::vector<uint8_t> raw;
    const uint64_t b0 = ci * h.blocks_per_chunk, b1 = std::min(h.grid.count(), b0 + h.blocks_per_chunk);
    if (c.codec == uint8_t(ChunkCodec::kZstd)) {
        WVOL_RETURN_IF_ERROR(inflate_chunk(stored, c, ci, dctx, raw));
        payload = raw.data();
    } else if (c.codec == uint8_t(ChunkCodec::kModel)) {
        const std::vector<uint32_t> sizes(t.record_size.begin() + b0, t.record_size.begin() + b1);
        std::vector<uint32_t> stored_sizes;
        for (uint64_t b = b0; b < b1; ++b)
            stored_sizes.push_back(uint32_t(stored_record_bytes(h.grid.extent(b), voxel_size(h.type))));
        const Status s = model_decode_chunk(stored, c.stored, sizes, stored_sizes, raw);
        if (!s.ok()) return Status(s.code(), message("chunk ", ci, ": ", s.message()));
        payload = raw.data();
    }
    out.offsets.reserve(b1 - b0);
    RecordContext ctx{h.lossless(), h.major >= 2, h.type, {}, h.step_avg, h.clamp_min, h.clamp_max};
    for (uint64_t b = b0; b < b1; ++b) {
        ctx.extent = h.grid.extent(b);
        const uint64_t i = b - b0;
        const BlockSlot slot{target.cells + i * kCellsPerBlock, target.refs[i], target.code[i]};
        const Status s = expand_record(payload + t.record_offset[b], t.record_size[b], ctx, slot, out);
        if (!s.ok()) return Status(s.code(), message("block ", b, ": ", s.message()));
    }
    // Readers load 8 bytes at a time past a cell's last value: keep that in bounds.
    out.arena.resize(out.arena.size() + kArenaPadWords, 0);
    return Status::Ok();
}

std::shared_ptr<VolumeImpl> new_volume(const FileHeader& h, FileTables& t, bool eager) {
    auto vol = std::make_shared<VolumeImpl>();
    VolumeInfo& info = vol->info;
    const uint64_t nblocks = h.grid.count();
    info.version_major = h.major;
    info.version_minor = h.minor;
    info.dims = h.grid.dims;
    info.type = h.type;
    std::copy(h.spacing, h.spacing + 3, info.spacing);
    std::copy(h.origin, h.origin + 3, info.origin);
    std::copy(h.direction, h.direction + 9, info.direction);
    info.scene_visible = h.scene_visible;
    info.scene_description = h.scene_description;
    info.lossless = h.lossless();
    info.keep_percent = h.keep_percent;
    info.max_error = h.max_error;
    info.kept_details = h.kept_details;
    info.detail_slots = nblocks * kDetailsPerBlock;
    info.block_grid = {h.grid.nx, h.grid.ny, h.grid.nz};
    info.blocks = nblocks;
    vol->transform = h.transform;
    vol->step_avg = h.step_avg;
    vol->step_l2 = h.step_l2;
    vol->step_l1 = h.step_l1;
    vol->clamp_min = h.clamp_min;
    vol->clamp_max = h.clamp_max;
    // Within the type's range: LossyArith::out clamps once.
    by_type(h.type, [&](auto tag) { range_within_type<decltype(tag)>(vol->clamp_min, vol->clamp_max); });
    vol->grid = h.grid;
    if (eager) {
        vol->cells = HugeBuffer<CellEntry>(nblocks * kCellsPerBlock);
        vol->blocks.resize(nblocks);
        vol->block_code.resize(nblocks);
    }
    vol->block_min = std::move(t.block_min);
    vol->block_max = std::move(t.block_max);
    return vol;
}

}  // namespace wvol::detail
