// Streaming encode (wvol.h, encode_streaming): the in-memory encoder's passes run on one
// layer of blocks at a time. A 16-slice slab is a volume of its own whose blocks are one
// layer of the file's, each coded from its own voxels alone, so that the records are the
// same; what spans layers is gathered between passes: the input's statistics and the
// threshold (pass 1: its first digit; pass 2: its other 20 bits), and the ties at the
// threshold, handed out in block order as the layers arrive (pass 3, which codes them).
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
#include "lossy_passes.h"
#include "parallel.h"
#include "threshold.h"
#include "wvol/wvol.h"

namespace wvol {
namespace {

using namespace detail;

template <class T>
class Streamer {
public:
    Streamer(const VolumeView& shape, SlabReader& reader, FileSink& sink, const EncodeOptions& opt)
        : shape_(shape), reader_(reader), opt_(opt), plan_(plan_file(shape, opt)),
          writer_(plan_, opt, sink, plan_.grid.count()) {}

    Result<EncodeStats> run() {
        const auto t0 = std::chrono::steady_clock::now();
        stats_.detail_slots = plan_.grid.count() * kDetailsPerBlock;
        WVOL_RETURN_IF_ERROR(opt_.lossless ? lossless() : lossy());
        input_.into(stats_.error);
        tally_.finish(uint64_t(input_.count), shape_.bytes(), stats_);
        WVOL_RETURN_IF_ERROR(writer_.finish(plan_, shape_, stats_));
        stats_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (opt_.progress) opt_.progress(1.0);
        return stats_;
    }

private:
    uint32_t layers() const { return plan_.grid.nz; }

    // Layer l's slab into buf_, and its grid (a volume of dims.x x dims.y x its slices).
    Status read_layer(uint32_t l, BlockGrid& lg) {
        const uint32_t z0 = l * kBlockEdge, nz = std::min(kBlockEdge, shape_.dims.z - z0);
        lg = BlockGrid(Dims{shape_.dims.x, shape_.dims.y, nz});
        try {
            buf_.resize(lg.dims.count());
        } catch (const std::bad_alloc&) {
            return Status(ErrorCode::kOutOfMemory, message("cannot allocate a slab of ", lg.dims.count(), " voxels"));
        }
        return reader_.read(z0, nz, buf_.data());
    }

    void progress(int pass, int passes, uint32_t l) const {
        if (opt_.progress) opt_.progress(0.98 * (pass + double(l + 1) / layers()) / passes);
    }

    // The layer's blocks to the file, and their statistics.
    Status emit(const std::vector<BlockOut>& out) {
        for (const BlockOut& b : out) tally_.add(b);
        return writer_.add(out.data(), out.size());
    }

    Status lossless() {
        for (uint32_t l = 0; l < layers(); ++l) {
            BlockGrid lg;
            WVOL_RETURN_IF_ERROR(read_layer(l, lg));
            add_original_stats(buf_.data(), buf_.size(), opt_.threads, input_);
            std::vector<BlockOut> out(lg.count());
            parallel_for(lg.count(), opt_.threads, 4, [&](uint64_t b, int) {
                encode_exact(buf_.data(), lg, b, false, out[b], block_is_constant(buf_.data(), lg, b));
            });
            WVOL_RETURN_IF_ERROR(emit(out));
            progress(0, 1, l);
        }
        return Status::Ok();
    }

    // Pass 1: the input's statistics, the steps' inputs and the threshold's first digit.
    Status first_pass(std::vector<uint64_t>& first_digit, StepInputs& steps) {
        first_digit.assign(kBuckets, 0);
        for (uint32_t l = 0; l < layers(); ++l) {
            BlockGrid lg;
            WVOL_RETURN_IF_ERROR(read_layer(l, lg));
            add_original_stats(buf_.data(), buf_.size(), opt_.threads, input_);
            const Transformed t = transform_blocks(buf_.data(), lg, {}, false, opt_.threads);
            for (size_t i = 0; i < kBuckets; ++i) first_digit[i] += t.hist[i];
            steps.add(t, lg.count());
            progress(0, 3, l);
        }
        return Status::Ok();
    }

    // Pass 2: the other 20 bits of the magnitudes whose first digit is start.first.
    Status second_pass(const ThresholdStart& start, std::vector<uint64_t>& low) {
        low.assign(kLowBuckets, 0);
        const int workers = resolve_threads(opt_.threads);
        for (uint32_t l = 0; l < layers(); ++l) {
            BlockGrid lg;
            WVOL_RETURN_IF_ERROR(read_layer(l, lg));
            const Transformed t = transform_blocks(buf_.data(), lg, {}, false, opt_.threads);
            std::vector<std::vector<uint32_t>> found(static_cast<size_t>(workers));
            parallel_for(lg.count(), workers, 16, [&](uint64_t b, int w) {
                for_each_weighted_bits(t.coefs.data() + b * kBlockVoxels, [&](uint32_t bits) {
                    if (bits != 0 && (bits >> kDigits[0].shift) == start.first)
                        found[size_t(w)].push_back(bits & uint32_t(kLowBuckets - 1));
                });
            });
            for (const auto& f : found)
                for (const uint32_t v : f) ++low[v];
            progress(1, 3, l);
        }
        return Status::Ok();
    }

    Status lossy() {
        std::vector<uint64_t> first_digit, low;
        StepInputs steps;
        WVOL_RETURN_IF_ERROR(first_pass(first_digit, steps));
        const double want = std::clamp(opt_.keep_percent, 0.0, 100.0) / 100.0 * double(stats_.detail_slots);
        const uint64_t n_keep = uint64_t(std::llround(want));
        const ThresholdStart start = threshold_from_first_digit(first_digit.data(), n_keep);
        if (!start.final) WVOL_RETURN_IF_ERROR(second_pass(start, low));
        const Threshold th = threshold_from_low_bits(start, low.data(), n_keep);
        choose_steps(steps, th, std::is_same_v<T, float>, opt_.step_ratio, plan_, stats_);
        ErrorStats range;
        input_.into(range);
        const CellLimits limits = cell_limits(opt_, range, uint64_t(input_.count), plan_);
        stats_.keep_percent = opt_.keep_percent;

        // Pass 3: each layer coded, its ties at the threshold after those of the layers before.
        uint64_t ties_before = 0;
        for (uint32_t l = 0; l < layers(); ++l) {
            BlockGrid lg;
            WVOL_RETURN_IF_ERROR(read_layer(l, lg));
            Transformed t = transform_blocks(buf_.data(), lg, {}, false, opt_.threads);
            const std::vector<uint64_t> tie_base = tie_bases(t.coefs, lg.count(), th, opt_.threads);
            Plan layer_plan = plan_;
            layer_plan.grid = lg;
            std::vector<BlockOut> out(lg.count());
            code_blocks_at(buf_.data(), layer_plan, t, th, tie_base.data(), ties_before, {}, limits, opt_, out, {},
                           {});
            ties_before += tie_base[lg.count()];
            WVOL_RETURN_IF_ERROR(emit(out));
            progress(2, 3, l);
        }
        return Status::Ok();
    }

    const VolumeView& shape_;
    SlabReader& reader_;
    const EncodeOptions& opt_;
    Plan plan_;
    FileWriter writer_;
    std::vector<T> buf_;
    RunningStats input_;
    BlockTally tally_;
    EncodeStats stats_;
};

}  // namespace

namespace {

// Per thread: a chunk's records (each at most a stored block's), its zstd bound and its
// modelled form, and the model's contexts.
uint64_t chunk_buffers(const VolumeView& shape, const EncodeOptions& opt) {
    const uint64_t stored = 1 + uint64_t(kBlockVoxels) * voxel_size(shape.type);
    return uint64_t(resolve_threads(opt.threads)) * (3 * opt.blocks_per_chunk * stored + (1u << 20));
}

}  // namespace

uint64_t encode_memory_bound(const VolumeView& shape, const EncodeOptions& opt) {
    const uint64_t voxels = shape.dims.count(), bytes = voxels * voxel_size(shape.type);
    const uint64_t blocks = BlockGrid(shape.dims).count();
    // Coefficients (lossy); records and the file, each at most the voxels plus 17 bytes a
    // block; 64 bytes of per-block bookkeeping.
    const uint64_t coefs = opt.lossless ? 0 : blocks * kBlockVoxels * 4;
    return coefs + 2 * (bytes + 17 * blocks) + 64 * blocks + chunk_buffers(shape, opt);
}

uint64_t encode_streaming_memory_bound(const VolumeView& shape, const EncodeOptions& opt) {
    const BlockGrid grid(shape.dims);
    const uint64_t layer_blocks = uint64_t(grid.nx) * grid.ny;
    const uint64_t w = voxel_size(shape.type);
    const uint64_t slab = uint64_t(shape.dims.x) * shape.dims.y * kBlockEdge * w;
    // The layer's coefficients, and the second pass's candidates (at most one a detail);
    // its records (at most stored blocks) and bookkeeping; the low-bits histogram.
    const uint64_t coefs = opt.lossless ? 0 : layer_blocks * kBlockVoxels * 4 * 2 + (kLowBuckets * 8);
    const uint64_t records = layer_blocks * (1 + kBlockVoxels * w + 256);
    const uint64_t tables = grid.count() * kIndexEntryBytes +
                            (grid.count() / opt.blocks_per_chunk + 1) * kChunkEntryBytes;
    const uint64_t pending = opt.blocks_per_chunk * (1 + kBlockVoxels * w + 256);
    return slab + coefs + records + tables + pending + chunk_buffers(shape, opt);
}

Result<EncodeStats> encode_streaming(const VolumeView& shape, SlabReader& reader, FileSink& sink,
                                     const EncodeOptions& opt) {
    WVOL_RETURN_IF_ERROR(check_options(shape, opt, false));
    WVOL_ERROR_IF(opt.target_rmse > 0 || opt.target_psnr_db > 0 || opt.target_bytes > 0, ErrorCode::kUnsupported,
                  "a quality or size target needs the whole volume: encode it in memory");
    WVOL_ERROR_IF(!opt.lossless && opt.keep_percent == 0, ErrorCode::kUnsupported,
                  "a bound without a keep percentage needs the whole volume: give a keep");
    WVOL_ERROR_IF(!opt.scene.visible.empty(), ErrorCode::kUnsupported,
                  "a scene needs the whole volume: encode it in memory");
    const uint64_t nchunks = (BlockGrid(shape.dims).count() + opt.blocks_per_chunk - 1) / opt.blocks_per_chunk;
    WVOL_ERROR_IF(nchunks > UINT32_MAX, ErrorCode::kTooLarge, "too many chunks; raise blocks_per_chunk");
    try {
        return by_type(shape.type, [&](auto tag) -> Result<EncodeStats> {
            return Streamer<decltype(tag)>(shape, reader, sink, opt).run();
        });
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "out of memory while encoding a slab");
    }
}

}  // namespace wvol
