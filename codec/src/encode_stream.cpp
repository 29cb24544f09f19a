// Streaming encode (wvol.h, encode_streaming): the in-memory encoder's passes run on one
// layer of blocks at a time. A 16-slice slab is a volume of its own whose blocks are one
// layer of the file's, each coded from its own voxels alone, so that the records are the
// same; what spans layers is gathered between passes: the input's statistics and the
// threshold (pass 1: its first digit, and the other 20 bits of the digits it is likely to
// have, digit_tracker.h; pass 2, over the layers before the digit was tracked, mostly
// none: the rest), and the ties at the threshold, handed out in block order as the layers
// arrive (pass 3, which codes them).
// With a scene, a block's neighbours in the layers above and below decide whether it is
// hidden: the blocks' ranges are gathered in pass 1 (or, with spend_on_visible, whose
// thresholds need them, in a pass 0 that only reads).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <future>
#include <system_error>
#include <cmath>
#include <memory>
#include <new>
#include <numeric>

#include "check.h"
#include "digit_tracker.h"
#include "dispatch.h"
#include "encoder.h"
#include "error_stats.h"
#include "exact_block.h"
#include "lossy_passes.h"
#include "parallel.h"
#include "scene_encode.h"
#include "threshold.h"
#include "wvol/wvol.h"

namespace wvol {
namespace {

using namespace detail;

// One slab's bytes: 16 whole slices.
uint64_t slab_bytes(const VolumeView& shape) {
    return uint64_t(shape.dims.x) * shape.dims.y * kBlockEdge * voxel_size(shape.type);
}

// A group of one: every collective is the identity.
class Solo final : public EncodeGroup {
public:
    int rank() const override { return 0; }
    int size() const override { return 1; }
    Status sum(uint64_t*, size_t) override { return Status::Ok(); }
    Status max(float*, size_t) override { return Status::Ok(); }
    Status min(uint32_t*, size_t) override { return Status::Ok(); }
    Status all_gather(const double* v, size_t n, double* all) override {
        std::copy(v, v + n, all);
        return Status::Ok();
    }
    Status exclusive_sum(uint64_t, uint64_t& below) override {
        below = 0;
        return Status::Ok();
    }
    Status gather_bytes(const std::vector<uint8_t>& mine, std::vector<uint8_t>& all) override {
        all = mine;
        return Status::Ok();
    }
};

template <class T>
class Streamer {
public:
    Streamer(const VolumeView& shape, SlabReader& reader, FileSink& sink, const EncodeOptions& opt,
             EncodeGroup& group)
        : shape_(shape),
          reader_(reader),
          sink_(sink),
          opt_(opt),
          group_(group),
          plan_(plan_file(shape, opt)),
          tracker_(DigitTracker::budget_for(slab_bytes(shape))) {
        // Members take whole units of layers that start on a chunk's first block.
        const uint64_t layer_blocks = uint64_t(plan_.grid.nx) * plan_.grid.ny, bpc = opt.blocks_per_chunk;
        const uint64_t unit = bpc / std::gcd(layer_blocks, bpc), layers = plan_.grid.nz;
        const uint64_t units = (layers + unit - 1) / unit, n = uint64_t(group.size()), r = uint64_t(group.rank());
        l0_ = uint32_t(std::min(layers, units * r / n * unit));
        l1_ = uint32_t(std::min(layers, units * (r + 1) / n * unit));
        const uint64_t here = (l1_ - l0_) * layer_blocks;
        if (group.size() == 1)
            writer_ = std::make_unique<FileWriter>(plan_, opt, sink, plan_.grid.count());
        else
            writer_ = std::make_unique<FileWriter>(opt, part_, plan_.grid.count(), here, 0);
    }

    Result<EncodeStats> run() {
        const auto t0 = std::chrono::steady_clock::now();
        stats_.detail_slots = plan_.grid.count() * kDetailsPerBlock;
        WVOL_RETURN_IF_ERROR(opt_.lossless ? lossless() : lossy());
        if (opt_.lossless) WVOL_RETURN_IF_ERROR(merge_input());
        input_.into(stats_.error);
        WVOL_RETURN_IF_ERROR(merge_tally());
        tally_.finish(uint64_t(input_.count), shape_.bytes(), stats_);
        WVOL_RETURN_IF_ERROR(group_.size() == 1 ? writer_->finish(plan_, shape_, stats_) : finish_part());
        stats_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (opt_.progress) opt_.progress(1.0);
        return stats_;
    }

private:
    // Layer l's slab into `out`, and its grid (a volume of dims.x x dims.y x its slices).
    Status read_slab(uint32_t l, std::vector<T>& out) {
        const uint32_t z0 = l * kBlockEdge, nz = std::min(kBlockEdge, shape_.dims.z - z0);
        try {
            out.resize(uint64_t(shape_.dims.x) * shape_.dims.y * nz);
        } catch (const std::bad_alloc&) {
            return Status(ErrorCode::kOutOfMemory, message("cannot allocate a slab of ", out.size(), " voxels"));
        }
        return reader_.read(z0, nz, out.data());
    }

    // Layer l's slab into buf_ and its grid; the next layer's is read meanwhile, on another
    // thread, while this one is transformed (the reader is used by one thread at a time: a
    // read is waited for before the next starts). A volume larger than the page cache is
    // read from disk at every pass, and the reads would otherwise leave the cores idle.
    Status read_layer(uint32_t l, BlockGrid& lg) {
        const uint32_t z0 = l * kBlockEdge;
        lg = BlockGrid(Dims{shape_.dims.x, shape_.dims.y, std::min(kBlockEdge, shape_.dims.z - z0)});
        Status got;
        if (ahead_.valid()) {
            got = ahead_.get();
            if (ahead_layer_ == l) {
                buf_.swap(ahead_buf_);
            } else {
                got = read_slab(l, buf_);  // a pass that ended early: the read ahead is dropped
            }
        } else {
            got = read_slab(l, buf_);
        }
        if (got.ok() && l + 1 < l1_) {
            try {
                ahead_ = std::async(std::launch::async, [this, l] { return read_slab(l + 1, ahead_buf_); });
                ahead_layer_ = l + 1;
            } catch (const std::system_error&) {
                // No thread (an address-space limit): the next layer is read when asked for.
            }
        }
        return got;
    }

    // read_layer, then its blocks transformed into t_ (with spend, the visible blocks'
    // first digits in t_.hist_visible too).
    Status transform_layer(uint32_t l, BlockGrid& lg) {
        WVOL_RETURN_IF_ERROR(read_layer(l, lg));
        transform_blocks(buf_.data(), lg, layer_hidden(l, lg), spend(), opt_.threads, t_);
        return Status::Ok();
    }

    bool scene() const { return !opt_.scene.visible.empty(); }
    bool spend() const { return scene() && opt_.spend_on_visible; }
    uint64_t layer_blocks() const { return uint64_t(plan_.grid.nx) * plan_.grid.ny; }
    // Layer l's part of hidden_ (empty before it is known, and without a scene).
    std::vector<uint8_t> layer_hidden(uint32_t l, const BlockGrid& lg) const {
        if (hidden_.empty()) return {};
        const auto first = hidden_.begin() + std::ptrdiff_t(l * layer_blocks());
        return std::vector<uint8_t>(first, first + std::ptrdiff_t(lg.count()));
    }

    // The ranges of the slab's blocks, into lo_ and hi_ (those of the other members' stay
    // +inf, -inf).
    void add_ranges(uint32_t l, const BlockGrid& lg) {
        start_ranges();
        const uint64_t first = l * layer_blocks();
        block_ranges(buf_.data(), lg, opt_.threads, lo_.data() + first, hi_.data() + first);
    }

    void start_ranges() {
        if (!lo_.empty()) return;
        lo_.assign(plan_.grid.count(), INFINITY);
        hi_.assign(plan_.grid.count(), -INFINITY);
    }

    // Every member's ranges joined (the others' blocks are +inf, -inf here), then hidden_.
    Status find_hidden() {
        const uint64_t n = plan_.grid.count();
        start_ranges();  // a member without layers
        if (group_.size() > 1) {
            std::vector<float> joined(2 * n);
            for (uint64_t b = 0; b < n; ++b) joined[b] = -lo_[b], joined[n + b] = hi_[b];
            WVOL_RETURN_IF_ERROR(group_.max(joined.data(), joined.size()));
            for (uint64_t b = 0; b < n; ++b) lo_[b] = -joined[b], hi_[b] = joined[n + b];
        }
        hidden_ = hidden_from_ranges(plan_.grid, lo_, hi_, opt_.scene.visible, opt_.threads);
        std::vector<float>().swap(lo_);
        std::vector<float>().swap(hi_);
        return Status::Ok();
    }

    // Pass 0 (spend_on_visible): the ranges alone, so that pass 1 knows the hidden blocks.
    Status range_pass() {
        for (uint32_t l = l0_; l < l1_; ++l) {
            BlockGrid lg;
            WVOL_RETURN_IF_ERROR(read_layer(l, lg));
            add_ranges(l, lg);
        }
        return find_hidden();
    }

    void progress(int pass, int passes, uint32_t l) const {
        if (opt_.progress && l1_ > l0_) opt_.progress(0.98 * (pass + double(l + 1 - l0_) / (l1_ - l0_)) / passes);
    }

    // The layer's blocks to the file, and their statistics.
    Status emit(const std::vector<BlockOut>& out) {
        for (const BlockOut& b : out) tally_.add(b);
        return writer_->add(out.data(), out.size());
    }

    // The members' input statistics, merged in rank order.
    Status merge_input() {
        if (group_.size() == 1) return Status::Ok();
        const double mine[5] = {input_.count, input_.mean, input_.m2, input_.mn, input_.mx};
        std::vector<double> all(5 * size_t(group_.size()));
        WVOL_RETURN_IF_ERROR(group_.all_gather(mine, 5, all.data()));
        RunningStats merged;
        for (size_t r = 0; r < size_t(group_.size()); ++r) {
            const double* p = all.data() + 5 * r;
            if (p[0] > 0) merged.merge(p[0], p[1], p[2], p[3], p[4]);
        }
        input_ = merged;
        return Status::Ok();
    }

    Status merge_tally() {
        if (group_.size() == 1) return Status::Ok();
        const BlockTally& t = tally_;
        const double mine[8] = {t.sum_sq, t.max_err, double(t.exact), double(t.stored), double(t.hidden),
                                double(t.dropped), double(t.limited_cells), double(t.limited_blocks)};
        std::vector<double> all(8 * size_t(group_.size()));
        WVOL_RETURN_IF_ERROR(group_.all_gather(mine, 8, all.data()));
        BlockTally sum;
        for (size_t r = 0; r < size_t(group_.size()); ++r) {
            const double* p = all.data() + 8 * r;
            sum.sum_sq += p[0];
            sum.max_err = std::max(sum.max_err, p[1]);
            sum.exact += uint64_t(p[2]), sum.stored += uint64_t(p[3]), sum.hidden += uint64_t(p[4]);
            sum.dropped += uint64_t(p[5]), sum.limited_cells += uint64_t(p[6]), sum.limited_blocks += uint64_t(p[7]);
        }
        tally_ = sum;
        return Status::Ok();
    }

    // A member's chunks to their place in the file, then rank 0 writes the tables of all.
    Status finish_part() {
        WVOL_RETURN_IF_ERROR(writer_->flush());
        const uint64_t data_start = chunks_start(plan_, plan_.grid.count(), opt_.blocks_per_chunk);
        uint64_t below = 0;
        WVOL_RETURN_IF_ERROR(group_.exclusive_sum(part_.bytes.size(), below));
        if (!part_.bytes.empty())
            WVOL_RETURN_IF_ERROR(sink_.write_at(data_start + below, part_.bytes.data(), part_.bytes.size()));
        writer_->shift_chunks(data_start + below);
        const FileTotals& t = writer_->totals();
        const double mine[5] = {double(t.any_exact), double(t.any_model), double(t.kept), double(t.payload_bytes),
                                double(part_.bytes.size())};
        std::vector<double> all(5 * size_t(group_.size()));
        WVOL_RETURN_IF_ERROR(group_.all_gather(mine, 5, all.data()));
        FileTotals totals;
        uint64_t data_bytes = 0;
        for (size_t r = 0; r < size_t(group_.size()); ++r) {
            const double* p = all.data() + 5 * r;
            FileTotals o;
            o.any_exact = p[0] != 0, o.any_model = p[1] != 0, o.kept = uint64_t(p[2]), o.payload_bytes = uint64_t(p[3]);
            totals.merge(o);
            data_bytes += uint64_t(p[4]);
        }
        totals.chunks = uint32_t(chunk_count(plan_.grid.count(), opt_.blocks_per_chunk));
        totals.file_bytes = data_start + data_bytes;
        stats_.kept_details = totals.kept;
        stats_.file_bytes = totals.file_bytes;
        std::vector<uint8_t> index, chunks;
        WVOL_RETURN_IF_ERROR(group_.gather_bytes(writer_->index(), index));
        WVOL_RETURN_IF_ERROR(group_.gather_bytes(writer_->chunk_table(), chunks));
        if (group_.rank() != 0) return Status::Ok();
        return write_head(plan_, shape_, opt_, sink_, totals, index, chunks);
    }

    Status lossless() {
        for (uint32_t l = l0_; l < l1_; ++l) {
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

    // Pass 1: the input's statistics, the steps' inputs and the threshold's first digit
    // (with spend, the visible blocks' too); with a scene, the blocks' ranges.
    Status first_pass(std::vector<uint64_t>& first_digit, std::vector<uint64_t>& visible_digit,
                      StepInputs& steps) {
        first_digit.assign(kBuckets, 0);
        visible_digit.assign(spend() ? kBuckets : 0, 0);
        for (uint32_t l = l0_; l < l1_; ++l) {
            BlockGrid lg;
            WVOL_RETURN_IF_ERROR(transform_layer(l, lg));
            add_original_stats(buf_.data(), buf_.size(), opt_.threads, input_);
            if (scene() && !spend()) add_ranges(l, lg);
            for (size_t i = 0; i < kBuckets; ++i) first_digit[i] += t_.hist[i];
            for (size_t i = 0; i < visible_digit.size(); ++i) visible_digit[i] += t_.hist_visible[i];
            const double share = double((l + 1 - l0_) * layer_blocks()) / double(plan_.grid.count());
            tracker_.add_layer(l, t_.coefs.data(), lg.count(), first_digit, share, n_keep(), opt_.threads);
            steps.add(t_, lg.count());
            progress(0, 3, l);
        }
        WVOL_RETURN_IF_ERROR(group_.sum(first_digit.data(), kBuckets));
        if (spend()) WVOL_RETURN_IF_ERROR(group_.sum(visible_digit.data(), kBuckets));
        WVOL_RETURN_IF_ERROR(group_.max(steps.gmax, 3));
        WVOL_RETURN_IF_ERROR(group_.min(&steps.smallest_bits, 1));
        if (scene() && !spend()) WVOL_RETURN_IF_ERROR(find_hidden());
        return merge_input();
    }

    uint64_t n_keep() const {
        const double want = std::clamp(opt_.keep_percent, 0.0, 100.0) / 100.0 * double(stats_.detail_slots);
        return uint64_t(std::llround(want));
    }

    // One threshold's search: where pass 1 left it, and the low bits of this member's
    // magnitudes at its first digit, which pass 1 gathered from layer `until` on (the
    // tracker's) and pass 2 gathers from the layers before.
    struct Search {
        ThresholdStart start;
        bool visible_only = false;  // spend's: the hidden blocks' details left out
        std::vector<uint64_t> low;
        uint32_t until = 0;
    };

    // Pass 1's tracked low bits for the search's first digit, if any; else all from pass 2.
    void take_tracked(Search& s) {
        s.until = l1_;
        uint32_t from = l1_;
        if (!s.visible_only && tracker_.take(s.start.first, s.low, from)) s.until = from;
        if (s.low.empty()) s.low.assign(kLowBuckets, 0);
    }

    // Pass 2: the other 20 bits of the magnitudes whose first digit is each unfinished
    // search's, in the layers pass 1 did not gather them from (none, mostly).
    Status second_pass(std::vector<Search*> searches) {
        uint32_t end = l0_;
        for (Search* s : searches) take_tracked(*s), end = std::max(end, s->until);
        const int workers = resolve_threads(opt_.threads);
        for (uint32_t l = l0_; l < end; ++l) {
            BlockGrid lg;
            WVOL_RETURN_IF_ERROR(transform_layer(l, lg));
            const uint64_t first = l * layer_blocks();
            for (Search* s : searches) {
                if (l >= s->until) continue;
                std::vector<std::vector<uint32_t>> found(static_cast<size_t>(workers));
                parallel_for(lg.count(), workers, 16, [&](uint64_t b, int w) {
                    if (s->visible_only && hidden_[first + b]) return;
                    for_each_weighted_bits(t_.coefs.data() + b * kBlockVoxels, [&](uint32_t bits) {
                        if (bits != 0 && (bits >> kDigits[0].shift) == s->start.first)
                            found[size_t(w)].push_back(bits & uint32_t(kLowBuckets - 1));
                    });
                });
                for (const auto& f : found)
                    for (const uint32_t v : f) ++s->low[v];
            }
            progress(1, 3, l);
        }
        return Status::Ok();
    }

    // The search's threshold over the members; `ties_before` the ties at it in the members
    // ranked below this one.
    Status settle(Search& s, uint64_t n_keep, Threshold& th, uint64_t& ties_before) {
        ties_before = 0;
        th = s.start.t;
        if (s.start.final) return Status::Ok();
        std::vector<uint64_t> mine = s.low;
        WVOL_RETURN_IF_ERROR(group_.sum(s.low.data(), kLowBuckets));
        th = threshold_from_low_bits(s.start, s.low.data(), n_keep);
        // Every magnitude equal to the threshold shares its first digit: this member's
        // ties are its own histogram's count there.
        return group_.exclusive_sum(mine[th.bits & (kLowBuckets - 1)], ties_before);
    }

    // With spend: the details the normal threshold `th` would keep in the layer's hidden
    // blocks (ties in block order after `ties_before` others), which the visible blocks are
    // given instead. Then those details are cleared.
    uint64_t drop_hidden(const BlockGrid& lg, const std::vector<uint8_t>& hidden, const Threshold& th,
                         uint64_t& ties_before) {
        const std::vector<uint64_t> kept = kept_per_block(t_.coefs, lg.count(), th, opt_.threads, &ties_before);
        uint64_t dropped = 0;
        for (uint64_t b = 0; b < lg.count(); ++b) {
            if (!hidden[b] || t_.exact[b]) continue;  // an exact block stays exact: not hidden
            dropped += kept[b];
            clear_details(t_.coefs.data() + b * kBlockVoxels);
        }
        return dropped;
    }

    Status lossy() {
        std::vector<uint64_t> first_digit, visible_digit;
        StepInputs steps;
        if (spend()) WVOL_RETURN_IF_ERROR(range_pass());
        WVOL_RETURN_IF_ERROR(first_pass(first_digit, visible_digit, steps));
        const uint64_t n_keep = this->n_keep();
        Search normal;
        normal.start = threshold_from_first_digit(first_digit.data(), n_keep);
        Search visible;  // spend's
        std::vector<Search*> open;
        if (!normal.start.final) open.push_back(&normal);
        if (spend()) {
            visible.start = threshold_from_first_digit(visible_digit.data(), n_keep);
            visible.visible_only = true;
            if (!visible.start.final) open.push_back(&visible);
        }
        if (!open.empty()) WVOL_RETURN_IF_ERROR(second_pass(open));
        // The ties at each threshold in the members ranked below, then in the layers before.
        uint64_t ties_before = 0, normal_ties_before = 0;
        Threshold th, normal_th;
        WVOL_RETURN_IF_ERROR(settle(normal, n_keep, normal_th, normal_ties_before));
        th = normal_th;
        ties_before = normal_ties_before;
        if (spend()) WVOL_RETURN_IF_ERROR(settle(visible, n_keep, th, ties_before));
        choose_steps(steps, th, std::is_same_v<T, float>, opt_.step_ratio, plan_, stats_);
        ErrorStats range;
        input_.into(range);
        const CellLimits limits = cell_limits(opt_, range, uint64_t(input_.count), plan_);
        stats_.keep_percent = opt_.keep_percent;

        // Pass 3: each layer coded, its ties at the threshold after those of the layers before.
        for (uint32_t l = l0_; l < l1_; ++l) {
            BlockGrid lg;
            WVOL_RETURN_IF_ERROR(transform_layer(l, lg));
            const std::vector<uint8_t> hidden = layer_hidden(l, lg);
            if (spend()) tally_.dropped += drop_hidden(lg, hidden, normal_th, normal_ties_before);
            const std::vector<uint64_t> tie_base = tie_bases(t_.coefs, lg.count(), th, opt_.threads);
            Plan layer_plan = plan_;
            layer_plan.grid = lg;
            std::vector<BlockOut> out(lg.count());
            code_blocks_at(buf_.data(), layer_plan, t_, th, tie_base.data(), ties_before, hidden, limits, opt_, out,
                           {}, {});
            ties_before += tie_base[lg.count()];
            WVOL_RETURN_IF_ERROR(emit(out));
            progress(2, 3, l);
        }
        return Status::Ok();
    }

    const VolumeView& shape_;
    SlabReader& reader_;
    FileSink& sink_;
    const EncodeOptions& opt_;
    EncodeGroup& group_;
    Plan plan_;
    uint32_t l0_ = 0, l1_ = 0;  // this member's layers
    MemorySink part_;           // a member's chunks, until their place in the file is known
    std::unique_ptr<FileWriter> writer_;
    std::vector<T> buf_;
    std::vector<T> ahead_buf_;  // the next layer's slab, being read
    std::future<Status> ahead_;
    uint32_t ahead_layer_ = 0;
    Transformed t_;  // one layer's, reused by every layer and pass
    DigitTracker tracker_;
    std::vector<float> lo_, hi_;   // per block, the input's ranges, until hidden_ is known
    std::vector<uint8_t> hidden_;  // per block, with a scene: hidden from it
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
    // Two slabs: the one being coded and the next, being read.
    const uint64_t slab = 2 * slab_bytes(shape);
    // The layer's coefficients, and the second pass's candidates (at most one a detail);
    // its records (at most stored blocks) and bookkeeping; the low-bits histogram.
    const uint64_t coefs =
        opt.lossless ? 0
                     : layer_blocks * kBlockVoxels * 4 * 2 + (kLowBuckets * 8) + DigitTracker::budget_for(slab_bytes(shape));
    const uint64_t records = layer_blocks * (1 + kBlockVoxels * w + 256);
    // With a scene, each block's range and whether it is hidden (over ranks, the ranges
    // joined: 8 bytes more).
    const uint64_t scene = opt.scene.visible.empty() ? 0 : grid.count() * 17;
    const uint64_t tables = grid.count() * kIndexEntryBytes +
                            (grid.count() / opt.blocks_per_chunk + 1) * kChunkEntryBytes + scene;
    const uint64_t pending = opt.blocks_per_chunk * (1 + kBlockVoxels * w + 256);
    return slab + coefs + records + tables + pending + chunk_buffers(shape, opt);
}

Result<EncodeStats> encode_streaming(const VolumeView& shape, SlabReader& reader, FileSink& sink,
                                     const EncodeOptions& opt, EncodeGroup& group) {
    WVOL_RETURN_IF_ERROR(check_options(shape, opt, false));
    WVOL_ERROR_IF(opt.target_rmse > 0 || opt.target_psnr_db > 0 || opt.target_bytes > 0, ErrorCode::kUnsupported,
                  "a quality or size target needs the whole volume: encode it in memory");
    WVOL_ERROR_IF(!opt.lossless && opt.keep_percent == 0, ErrorCode::kUnsupported,
                  "a bound without a keep percentage needs the whole volume: give a keep");
    const uint64_t nchunks = chunk_count(BlockGrid(shape.dims).count(), opt.blocks_per_chunk);
    WVOL_ERROR_IF(nchunks > UINT32_MAX, ErrorCode::kTooLarge, "too many chunks; raise blocks_per_chunk");
    try {
        return by_type(shape.type, [&](auto tag) -> Result<EncodeStats> {
            return Streamer<decltype(tag)>(shape, reader, sink, opt, group).run();
        });
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "out of memory while encoding a slab");
    }
}

Result<EncodeStats> encode_streaming(const VolumeView& shape, SlabReader& reader, FileSink& sink,
                                     const EncodeOptions& opt) {
    Solo solo;
    return encode_streaming(shape, reader, sink, opt, solo);
}

}  // namespace wvol
