// Encoder: the lossy path (encoder.h, encode_lossy), in four passes over the blocks:
//   1. transform every block (averaging Haar) and histogram its weighted detail magnitudes;
//   2. choose the one global threshold (threshold.h), with a scene over the blocks it shows;
//   3. choose the quantization steps from the threshold;
//   4. quantize each block, decode it as the decoder will (for its min-max header and its
//      error) and write its record, or code it exactly (exact_block.h) when that is smaller.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>

#include "block_gather.h"
#include "buffer.h"
#include "encoder.h"
#include "error_stats.h"
#include "exact_block.h"
#include "kernels.h"
#include "parallel.h"
#include "scene_encode.h"
#include "threshold.h"
#include "write_record.h"

namespace wvol::detail {
namespace {

// What the transform pass leaves for the others.
struct Transformed {
    HugeBuffer<float> coefs;              // kBlockVoxels per block: 64 cells of 64 coefficients
    std::vector<float> maxabs;            // per block: largest |average|, |level-2|, |level-1| coefficient
    std::vector<uint8_t> exact;           // per block: to be coded exactly
    std::vector<uint64_t> hist;           // first digits of the weighted magnitudes (threshold.h)
    std::vector<uint64_t> hist_visible;   // the same over the blocks a scene leaves visible
    uint32_t smallest_bits = UINT32_MAX;  // the smallest nonzero weighted magnitude's bits
};

// Cell c of the block at `o` as floats, kept out of line: inlined into transform_block, its
// only caller, it made the transform pass about 7% slower (GCC 12, cthead).
template <class T>
[[gnu::noinline]] void gather_floats(const T* src, const Dims& d, GridCoord o, uint32_t c, float* v) {
    gather_cell(src, d, o, c, v, [](T x) { return float(x); });
}

// Pass 1 for block b: its coefficients into blk, those wholly in the padding set to 0,
// their maxima into ma, and their weighted magnitudes into the histograms h (and hv).
template <class T>
void transform_block(const T* src, const BlockGrid& grid, uint64_t b, float* blk, float* ma, uint64_t* h,
                     uint64_t* hv, uint32_t& least) {
    const GridCoord o = grid.origin(b);
    const Support sup(grid.dims, o);
    float v[64];
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        float* cc = blk + c * kCoefsPerCell;
        gather_floats(src, grid.dims, o, c, v);
        forward_average_cell(v, cc);
        sup.drop_padding(c, cc);
        ma[0] = std::max(ma[0], std::fabs(cc[0]));
        for (int k = 1; k < 8; ++k) ma[1] = std::max(ma[1], std::fabs(cc[k]));
        for (int i = 8; i < 64; ++i) ma[2] = std::max(ma[2], std::fabs(cc[i]));
        for (int i = 1; i < kCoefsPerCell; ++i) {
            const uint32_t bits = float_bits(weighted(cc, i));
            h[bits >> kDigits[0].shift] += bits != 0;  // branch-free: zeros are common
            if (hv) hv[bits >> kDigits[0].shift] += bits != 0;
            least = std::min(least, bits ? bits : UINT32_MAX);
        }
    }
}

// Pass 1. With a scene and spend_on_visible, a second histogram leaves the hidden blocks
// out: the normal threshold is still wanted, for dropped_details.
template <class T>
Transformed transform_blocks(const T* src, const BlockGrid& grid, const std::vector<uint8_t>& hidden,
                             bool spend, int threads) {
    const uint64_t nblocks = grid.count();
    Transformed t;
    t.coefs = HugeBuffer<float>(nblocks * kBlockVoxels);
    t.maxabs.assign(nblocks * 3, 0.0f);
    const int workers = parallel_workers(nblocks, threads, 4);
    t.hist.assign(size_t(workers) * kBuckets, 0);  // per worker, then summed
    std::vector<uint32_t> smallest(size_t(workers), UINT32_MAX);
    t.exact.assign(nblocks, 0);
    t.hist_visible.assign(spend ? t.hist.size() : 0, 0);
    parallel_for(nblocks, workers, 4, [&](uint64_t b, int worker) {
        float* blk = t.coefs.data() + b * kBlockVoxels;
        // A constant block has no detail above any threshold either: coding it exactly takes
        // nothing from the others.
        if (block_needs_exact(src, grid, b) || block_is_constant(src, grid, b)) {
            // Coded exactly later; its coefficients take no share of the kept details.
            t.exact[b] = 1;
            std::fill(blk, blk + kBlockVoxels, 0.0f);
            return;
        }
        uint64_t* hv = spend && !hidden[b] ? t.hist_visible.data() + size_t(worker) * kBuckets : nullptr;
        transform_block(src, grid, b, blk, t.maxabs.data() + b * 3, t.hist.data() + size_t(worker) * kBuckets,
                        hv, smallest[size_t(worker)]);
    });
    sum_histograms(t.hist);
    t.smallest_bits = *std::min_element(smallest.begin(), smallest.end());
    return t;
}

// Pass 2: the threshold keeping keep_percent of all details. Hidden blocks (exact ones
// stay exact) give up what it keeps in them; with spend, the same number of details is
// then chosen among the other blocks alone.
Threshold choose_threshold(Transformed& t, uint64_t nblocks, std::vector<uint8_t>& hidden, bool spend,
                           double keep_percent, const EncodeOptions& opt, EncodeStats& stats) {
    stats.detail_slots = nblocks * kDetailsPerBlock;
    const double want = std::clamp(keep_percent, 0.0, 100.0) / 100.0 * double(stats.detail_slots);
    const uint64_t n_keep = uint64_t(std::llround(want));
    const Threshold th = select_threshold(t.coefs, nblocks, n_keep, t.hist, opt.threads);
    for (uint64_t b = 0; b < hidden.size(); ++b) hidden[b] &= !t.exact[b];
    if (!spend) return th;
    const std::vector<uint64_t> kept = kept_per_block(t.coefs, nblocks, th, opt.threads);
    for (uint64_t b = 0; b < nblocks; ++b)
        if (hidden[b]) stats.dropped_details += kept[b];
    parallel_for(nblocks, opt.threads, 16, [&](uint64_t b, int) {
        if (!hidden[b]) return;
        float* blk = t.coefs.data() + b * kBlockVoxels;
        for (uint32_t c = 0; c < kCellsPerBlock; ++c)
            std::fill(blk + c * kCoefsPerCell + 1, blk + (c + 1) * kCoefsPerCell, 0.0f);
    });
    sum_histograms(t.hist_visible);
    return select_threshold(t.coefs, nblocks, n_keep, t.hist_visible, opt.threads);
}

// Pass 3: the steps, in value units; float32 as stored, so that encoder and decoder use
// the same numbers.
void choose_steps(const Transformed& t, uint64_t nblocks, const Threshold& th, bool is_float,
                  double step_ratio, Plan& plan, EncodeStats& stats) {
    float tmag;
    std::memcpy(&tmag, &th.bits, 4);
    stats.threshold = std::isfinite(tmag) ? tmag : 0;
    float gmax[3] = {0, 0, 0};
    for (uint64_t b = 0; b < nblocks; ++b)
        for (int l = 0; l < 3; ++l) gmax[l] = std::max(gmax[l], t.maxabs[b * 3 + l]);
    double delta = step_ratio * double(stats.threshold);
    if (th.bits == 0 && is_float && t.smallest_bits != UINT32_MAX) {
        // Every detail is kept, so no threshold sets the scale: take the smallest nonzero
        // magnitude, its low 16 bits cleared (wvol.md, "Steps"), else tiny data
        // (subnormals) would be quantized with a step far above its whole range.
        const uint32_t top = t.smallest_bits & 0xFFFF0000u;
        const uint32_t bits = top ? top : 1;
        float m;
        std::memcpy(&m, &bits, 4);
        delta = step_ratio * double(m);
    }
    if (!(delta > 0) || !std::isfinite(delta)) delta = 1.0;
    // Quantized indices must fit in 31 bits.
    auto step_for = [](double s, float mx) {
        s = std::max(s, double(mx) / double(1u << 30));
        float f = float(s);
        if (!(f > 0) || !std::isfinite(f)) f = std::numeric_limits<float>::denorm_min();
        return f;
    };
    plan.step_l1 = step_for(delta / kWeightL1, gmax[2]);
    plan.step_l2 = step_for(delta / kWeightL2, gmax[1]);
    plan.step_avg = step_for(delta / kWeightL2, gmax[0]);
}

// Pass 4 for one cell's 64 coefficients `cc`: quantized into avg_q and cq, and `deq` the
// values the decoder will see; `tie_index` counts the ties met so far. A hidden block
// (`drop`) gives up what it would keep, ties included, so that every other block keeps
// exactly what a normal encode keeps there; `dropped` counts them. Returns whether any
// detail is kept.
bool quantize_cell(const float* cc, const Plan& plan, const Threshold& th, bool drop, uint64_t& tie_index,
                   int64_t& avg_q, int64_t* cq, float* deq, uint64_t& dropped) {
    const double a = std::nearbyint(double(cc[0]) / plan.step_avg);
    avg_q = int64_t(std::clamp(a, -2147483647.0, 2147483647.0));
    deq[0] = dequantize(avg_q, plan.step_avg);
    cq[0] = 0;
    // The counters in locals: stores through cq could alias them.
    uint64_t ties = tie_index, gave_up = dropped;
    bool any_detail = false;
    for (int i = 1; i < kCoefsPerCell; ++i) {
        const uint32_t bits = float_bits(weighted(cc, i));
        bool keep = bits > th.bits && bits != 0;
        if (bits == th.bits && th.ties_needed) keep = ties++ < th.ties_needed;
        if (keep && drop) {
            ++gave_up;
            keep = false;
        }
        if (!keep) {
            cq[i] = 0;
            deq[i] = 0;
            continue;
        }
        const float step = i < 8 ? plan.step_l2 : plan.step_l1;
        double qq = std::nearbyint(double(cc[i]) / step);
        qq = std::clamp(qq, -2147483647.0, 2147483647.0);
        if (qq == 0) qq = cc[i] > 0 ? 1 : -1;
        cq[i] = int64_t(qq);
        deq[i] = dequantize(cq[i], step);
        any_detail = true;
    }
    tie_index = ties;
    dropped = gave_up;
    return any_detail;
}

// Cell c of the block at `o` decoded from `deq` exactly as the decoder will, against the
// original: its values' range into [mn, mx], its error into bo.
template <class T>
void measure_cell(const T* src, const Dims& d, GridCoord o, uint32_t c, const float* deq, bool any_detail,
                  float& mn, float& mx, BlockOut& bo) {
    float rec[64];
    if (any_detail) {
        inverse_average_cell(deq, rec);
    } else {
        for (float& r : rec) r = deq[0];
    }
    const CellExtent ext(d, o, c);
    float lo = mn, hi = mx;  // locals: float voxels may alias mn, mx
    double sse = 0, emax = 0;
    for (uint32_t z = 0; z < ext.nz; ++z)
        for (uint32_t y = 0; y < ext.ny; ++y) {
            const T* row = ext.row(src, d, y, z);
            const float* r = rec + 4 * y + 16 * z;
            for (uint32_t x = 0; x < ext.nx; ++x) {
                const T dv = to_voxel<T>(r[x]);
                const float f = float(dv);
                lo = std::min(lo, f);
                hi = std::max(hi, f);
                const double e = double(dv) - double(row[x]);
                sse += e * e;
                emax = std::max(emax, std::fabs(e));
            }
        }
    mn = lo;
    mx = hi;
    bo.sum_sq_err += sse;
    bo.max_err = std::max(bo.max_err, emax);
}

// Pass 4 for block b: its record, min-max header and error; tie_index is the number of
// ties at the threshold in the blocks before it.
template <class T>
void quantize_block(const T* src, const BlockGrid& grid, const Transformed& t, uint64_t b, const Plan& plan,
                    const Threshold& th, uint64_t tie_index, bool drop, BlockOut& bo) {
    const GridCoord o = grid.origin(b);
    const float* blk = t.coefs.data() + b * kBlockVoxels;
    int64_t avg_q[kCellsPerBlock];
    static thread_local std::vector<int64_t> q(kBlockVoxels);
    float mn = std::numeric_limits<float>::infinity(), mx = -mn;
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        float deq[64];
        const bool any_detail = quantize_cell(blk + c * kCoefsPerCell, plan, th, drop, tie_index, avg_q[c],
                                              q.data() + c * kCoefsPerCell, deq, bo.dropped);
        measure_cell(src, grid.dims, o, c, deq, any_detail, mn, mx, bo);
    }
    bo.min = mn;
    bo.max = mx;
    write_record(avg_q, q.data(), bo.record, bo.kept);
}


// Passes 2 to 4 at one keep percentage: the blocks' records, min-max and errors.
template <class T>
std::vector<BlockOut> code_blocks(const T* src, Plan& plan, Transformed& t, std::vector<uint8_t>& hidden,
                                  bool spend, double keep, double step_ratio, const EncodeOptions& opt,
                                  EncodeStats& stats, double progress_from, double progress_to) {
    const BlockGrid& grid = plan.grid;
    const uint64_t nblocks = grid.count();
    const Threshold th = choose_threshold(t, nblocks, hidden, spend, keep, opt, stats);
    choose_steps(t, nblocks, th, std::is_same_v<T, float>, step_ratio, plan, stats);
    const std::vector<uint64_t> tie_base = tie_bases(t.coefs, nblocks, th, opt.threads);

    std::vector<BlockOut> out(nblocks);
    std::atomic<uint64_t> done{0};
    parallel_for(nblocks, opt.threads, 4, [&](uint64_t b, int worker) {
        BlockOut& bo = out[b];
        if (t.exact[b]) {
            encode_exact(src, grid, b, true, bo);
            return;
        }
        const bool drop = !hidden.empty() && hidden[b];
        quantize_block(src, grid, t, b, plan, th, tie_base[b], drop, bo);
        // Noise at a high keep can cost more than the voxels: then exact is also smaller.
        // (A hidden block's record is never longer than its normal one, so it only turns
        // exact where the normal encode does too.)
        if (bo.record.size() > stored_record_bytes(grid.extent(b), sizeof(T))) encode_exact(src, grid, b, true, bo);
        bo.hidden = drop && !bo.exact;
        const uint64_t d = ++done;
        if (worker == 0 && opt.progress && (d & 255) == 0)
            opt.progress(progress_from + (progress_to - progress_from) * double(d) / double(nblocks));
    });
    return out;
}

double rmse_of(const std::vector<BlockOut>& blocks, uint64_t voxels) {
    double sse = 0;
    for (const BlockOut& b : blocks) sse += b.sum_sq_err;
    return std::sqrt(sse / double(voxels));
}

// A quality target quantizes kept details at 1.5 times the threshold: at equal RMSE that is
// 4-5% smaller on CT than 1.0 (vhm_head and cthead, keeps 3 and 7; bench/RESULTS.md), and a
// target, unlike a keep, fixes the error rather than the count.
constexpr double kTargetStepRatio = 1.5;

// The keep percentage whose RMSE is the target, by the secant method on log RMSE against
// log keep, each step a run of passes 2 to 4; the RMSE of the weighted Haar follows a power
// of the keep closely (about keep^-0.8 on CT), so 2 to 4 steps usually do. `tolerance` is
// in log RMSE (1% for an RMSE target, 0.05 dB for a PSNR one); `voxels` the count the
// reported RMSE divides by (the finite ones). Returns the blocks of the closest run at or
// below the target within the tolerance, else of the closest run.
template <class T>
std::vector<BlockOut> code_to_rmse(const T* src, Plan& plan, Transformed& t, std::vector<uint8_t>& hidden,
                                   double target, double tolerance, uint64_t voxels, const EncodeOptions& opt,
                                   EncodeStats& stats) {
    const double step_ratio = kTargetStepRatio * opt.step_ratio;
    struct Try {
        double keep, rmse;
    };
    std::vector<Try> tries;
    std::vector<BlockOut> best;
    double best_keep = 0, best_score = INFINITY, ran = 0;
    double keep = 7.0;
    constexpr int kSteps = 8;
    for (int step = 0; step < kSteps; ++step) {
        std::vector<BlockOut> out = code_blocks(src, plan, t, hidden, false, keep, step_ratio, opt, stats,
                                                0.5 + 0.4 * step / kSteps, 0.5 + 0.4 * (step + 1) / kSteps);
        ran = keep;
        const double rmse = rmse_of(out, voxels);
        tries.push_back({keep, rmse});
        const double off = rmse > 0 ? std::fabs(std::log(rmse / target)) : INFINITY;
        const bool within = off <= tolerance && rmse <= target;
        const double score = within ? off : 1 + off;
        if (best.empty() || score < best_score) {
            best_score = score;
            best_keep = keep;
            best = std::move(out);
        }
        if (within && (off <= 0.3 * tolerance || step >= 2)) break;
        if (rmse == 0) break;  // exact already: no keep does better
        double next;
        const double guess = keep * std::pow(rmse / target, 1 / 0.8);
        if (tries.size() == 1) {
            next = guess;
        } else {
            // The secant through the two latest tries, in log-log.
            const Try& a = tries[tries.size() - 2];
            const Try& b = tries.back();
            const double slope = (std::log(b.rmse) - std::log(a.rmse)) / (std::log(b.keep) - std::log(a.keep));
            next = std::isfinite(slope) && slope < -0.05
                       ? b.keep * std::exp((std::log(target) - std::log(b.rmse)) / slope)
                       : guess;
        }
        next = std::isfinite(next) ? std::clamp(next, 1e-4, 100.0) : 100.0;
        if (next == keep) break;
        keep = next;
    }
    if (best_keep != ran) {
        // The plan's steps are those of the last run: code the best keep again.
        best = code_blocks(src, plan, t, hidden, false, best_keep, step_ratio, opt, stats, 0.9, 0.9);
    }
    plan.keep = float(best_keep);
    stats.keep_percent = best_keep;
    return best;
}

}  // namespace

template <class T>
std::vector<BlockOut> encode_lossy(const T* src, Plan& plan, const EncodeOptions& opt, EncodeStats& stats) {
    const BlockGrid& grid = plan.grid;
    std::vector<uint8_t> hidden;  // per block, with a scene
    if (!opt.scene.visible.empty()) hidden = scene_hidden(src, grid, opt.scene.visible, opt.threads);
    const bool spend = !hidden.empty() && opt.spend_on_visible;
    Transformed t = transform_blocks(src, grid, hidden, spend, opt.threads);
    if (opt.progress) opt.progress(0.3);
    if (opt.target_rmse > 0 || opt.target_psnr_db > 0) {
        ErrorStats range;
        const uint64_t finite = original_stats(src, grid.dims.count(), opt.threads, range);
        double target = opt.target_rmse, tolerance = std::log(1.01);
        if (opt.target_psnr_db > 0) {
            target = (range.original_max - range.original_min) / std::pow(10.0, opt.target_psnr_db / 20);
            tolerance = 0.05 / 20 * std::log(10.0);
        }
        // A constant (or all non-finite) input, or a PSNR past binary64: any keep meets it.
        if (finite > 0 && target > 0 && std::isfinite(target))
            return code_to_rmse(src, plan, t, hidden, target, tolerance, finite, opt, stats);
        plan.keep = 100.0f;
        stats.keep_percent = 100.0;
        return code_blocks(src, plan, t, hidden, false, 100.0, opt.step_ratio, opt, stats, 0.5, 0.9);
    }
    if (opt.progress) opt.progress(0.5);
    stats.keep_percent = opt.keep_percent;
    return code_blocks(src, plan, t, hidden, spend, opt.keep_percent, opt.step_ratio, opt, stats, 0.5, 0.9);
}

template std::vector<BlockOut> encode_lossy(const uint8_t*, Plan&, const EncodeOptions&, EncodeStats&);
template std::vector<BlockOut> encode_lossy(const int16_t*, Plan&, const EncodeOptions&, EncodeStats&);
template std::vector<BlockOut> encode_lossy(const uint16_t*, Plan&, const EncodeOptions&, EncodeStats&);
template std::vector<BlockOut> encode_lossy(const float*, Plan&, const EncodeOptions&, EncodeStats&);

}  // namespace wvol::detail
