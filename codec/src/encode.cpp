// Encoder (wvol.h, encode): the options checked, every block coded (the lossy path in
// encode_lossy.cpp, the lossless one block by block as exact blocks), the file written
// (write_file.cpp), and the error measured. Its parts are listed in encoder.h.
#include <zstd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <new>

#include "check.h"
#include "dispatch.h"
#include "encoder.h"
#include "error_stats.h"
#include "exact_block.h"
#include "layout.h"
#include "parallel.h"
#include "scene_encode.h"
#include "wvol/wvol.h"

namespace wvol {
namespace detail {

Status check_options(const VolumeView& vol, const EncodeOptions& opt, bool need_data) {
    WVOL_ERROR_IF(need_data && !vol.data, ErrorCode::kInvalidArgument, "no voxel data");
    WVOL_ERROR_IF(vol.dims.x < 1 || vol.dims.y < 1 || vol.dims.z < 1, ErrorCode::kInvalidArgument,
                  "dimensions must be at least 1 on each axis");
    WVOL_ERROR_IF(vol.dims.count() > opt.max_voxels, ErrorCode::kTooLarge, vol.dims.count(),
                  " voxels exceed the limit of ", opt.max_voxels);
    const int targets = (opt.target_rmse != 0) + (opt.target_psnr_db != 0) + (opt.target_bytes != 0);
    const bool chosen_keep = targets || (opt.max_error > 0 && opt.keep_percent == 0);
    WVOL_ERROR_IF(!opt.lossless && !chosen_keep && !(opt.keep_percent > 0 && opt.keep_percent <= 100),
                  ErrorCode::kInvalidArgument, "keep percentage must be in (0, 100]");
    WVOL_ERROR_IF(!(opt.target_rmse >= 0 && std::isfinite(opt.target_rmse)) ||
                      !(opt.target_psnr_db >= 0 && std::isfinite(opt.target_psnr_db)),
                  ErrorCode::kInvalidArgument, "quality targets must be finite and positive");
    WVOL_ERROR_IF(!(opt.max_error >= 0 && std::isfinite(opt.max_error)), ErrorCode::kInvalidArgument,
                  "the maximum error must be finite and positive");
    WVOL_ERROR_IF(targets > 1, ErrorCode::kInvalidArgument, "give one target: an RMSE, a PSNR or a size");
    WVOL_ERROR_IF((targets || opt.max_error > 0) && opt.lossless, ErrorCode::kInvalidArgument,
                  "a lossless encode is exact: it takes no target or error bound");
    WVOL_ERROR_IF(targets && opt.spend_on_visible, ErrorCode::kInvalidArgument,
                  "a target cannot be combined with spend_on_visible");
    WVOL_ERROR_IF(opt.zstd_level < 1 || opt.zstd_level > ZSTD_maxCLevel(), ErrorCode::kInvalidArgument,
                  "zstd level must be in 1..", ZSTD_maxCLevel());
    WVOL_ERROR_IF(opt.blocks_per_chunk < 1 || opt.blocks_per_chunk > kMaxBlocksPerChunk,
                  ErrorCode::kInvalidArgument, "blocks per chunk must be in 1..", kMaxBlocksPerChunk);
    WVOL_ERROR_IF(!(opt.step_ratio > 0 && opt.step_ratio <= 16), ErrorCode::kInvalidArgument,
                  "step ratio must be in (0, 16]");
    WVOL_RETURN_IF_ERROR(check_scene(opt));
    for (double s : vol.spacing)
        WVOL_ERROR_IF(!(s > 0) || !std::isfinite(s), ErrorCode::kInvalidArgument,
                      "spacing must be finite and positive");
    for (double o : vol.origin)
        WVOL_ERROR_IF(!std::isfinite(o), ErrorCode::kInvalidArgument, "origin must be finite");
    WVOL_ERROR_IF(!valid_direction(vol.direction), ErrorCode::kInvalidArgument,
                  "direction must be finite and non-singular");
    WVOL_ERROR_IF(!voxel_size(vol.type), ErrorCode::kUnsupported, "unsupported voxel type");
    return Status::Ok();
}

Plan plan_file(const VolumeView& vol, const EncodeOptions& opt) {
    Plan plan;
    plan.grid = BlockGrid(vol.dims);
    plan.type = vol.type;
    plan.transform = opt.lossless ? Transform::kHaarLifting : Transform::kHaarAverage;
    plan.keep = opt.lossless ? 0.0f : float(opt.keep_percent);
    const Scene& scene = opt.scene;
    if (!scene.visible.empty()) {
        plan.minor = 2;
        plan.header_bytes = kHeaderBytesMinor2 +
                            uint32_t(scene_section_bytes(scene.visible.size(), scene.description.size()));
    } else if (!is_default_placement(vol.origin, vol.direction)) {
        plan.minor = 1;
        plan.header_bytes = kHeaderBytesMinor1;
    }
    return plan;
}

void BlockTally::add(const BlockOut& b) {
    sum_sq += b.sum_sq_err;
    max_err = std::max(max_err, b.max_err);
    exact += b.exact;
    stored += b.stored;
    hidden += b.hidden;
    dropped += b.dropped;
    limited_cells += b.limited_cells;
    limited_blocks += b.limited_exact;
}

void BlockTally::finish(uint64_t finite, uint64_t original_bytes, EncodeStats& stats) const {
    stats.exact_blocks += exact;
    stats.stored_blocks += stored;
    stats.hidden_blocks += hidden;
    stats.dropped_details += dropped;
    stats.limited_cells += limited_cells;
    stats.limited_blocks += limited_blocks;
    finish_error_stats(stats.error, sum_sq, max_err, finite);
    stats.original_bytes = original_bytes;
}

}  // namespace detail

namespace {

using namespace detail;

// Every block of a lossless file, coded exactly.
template <class T>
std::vector<BlockOut> encode_lossless(const T* src, const Plan& plan, const EncodeOptions& opt,
                                      EncodeStats& stats) {
    const BlockGrid& grid = plan.grid;
    const uint64_t nblocks = grid.count();
    stats.detail_slots = nblocks * kDetailsPerBlock;
    std::vector<BlockOut> out(nblocks);
    std::atomic<uint64_t> done{0};
    parallel_for(nblocks, opt.threads, 4, [&](uint64_t b, int worker) {
        encode_exact(src, grid, b, false, out[b], block_is_constant(src, grid, b));
        const uint64_t d = ++done;
        if (worker == 0 && opt.progress && (d & 255) == 0) opt.progress(0.9 * double(d) / double(nblocks));
    });
    return out;
}

template <class T>
Result<Encoded> encode_typed(const VolumeView& vol, const EncodeOptions& opt) {
    const auto t0 = std::chrono::steady_clock::now();
    const T* src = static_cast<const T*>(vol.data);
    Plan plan = plan_file(vol, opt);
    Encoded enc;
    EncodeStats& stats = enc.stats;
    std::vector<BlockOut> blocks;
    // The input's range, variance and finite count: for PSNR, the output range and targets.
    const uint64_t finite = original_stats(src, vol.dims.count(), opt.threads, stats.error);
    try {
        if (opt.lossless) {
            blocks = encode_lossless(src, plan, opt, stats);
        } else {
            auto lossy = encode_lossy(src, plan, opt, finite, stats);
            if (!lossy.ok()) return lossy.status();
            blocks = std::move(lossy).value();
        }
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "out of memory while transforming");
    }
    auto bytes = write_file(plan, vol, opt, blocks, stats);
    if (!bytes.ok()) return bytes.status();
    enc.bytes = std::move(bytes).value();
    BlockTally tally;
    for (const BlockOut& b : blocks) tally.add(b);
    tally.finish(finite, vol.bytes(), stats);
    stats.file_bytes = enc.bytes.size();
    stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (opt.progress) opt.progress(1.0);
    return enc;
}

}  // namespace

Result<Encoded> encode(const VolumeView& vol, const EncodeOptions& opt) {
    WVOL_RETURN_IF_ERROR(check_options(vol, opt, true));
    return by_type(vol.type, [&](auto tag) { return encode_typed<decltype(tag)>(vol, opt); });
}

}  // namespace wvol
