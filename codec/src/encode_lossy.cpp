// Encoder: the lossy path's four passes over the blocks (lossy_passes.h).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>

#include "block_gather.h"
#include "buffer.h"
#include "encoder.h"
#include "error_stats.h"
#include "exact_block.h"
#include "kernels.h"
#include "lossy_passes.h"
#include "parallel.h"
#include "scene_encode.h"
#include "threshold.h"
#include "write_record.h"

namespace wvol::detail {
namespace {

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

}  // namespace

// Pass 1. With a scene and spend_on_visible, a second histogram leaves the hidden blocks
// out: the normal threshold is still wanted, for dropped_details.
template <class T>
void transform_blocks(const T* src, const BlockGrid& grid, const std::vector<uint8_t>& hidden, bool spend,
                      int threads, Transformed& t) {
    const uint64_t nblocks = grid.count();
    // A buffer of the right size is reused (a streaming encode's layers): then exact blocks'
    // coefficients must be cleared, fresh pages arrive zero.
    const bool reused = t.coefs.size() == nblocks * kBlockVoxels;
    if (!reused) t.coefs = HugeBuffer<float>(nblocks * kBlockVoxels);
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
        const bool constant = block_is_constant(src, grid, b);
        if (constant || block_needs_exact(src, grid, b)) {
            // Coded exactly later (2: as the constant it is); its coefficients take no share
            // of the kept details.
            t.exact[b] = constant ? 2 : 1;
            // Its coefficients stay the zeros the buffer arrives with: writing them would
            // fault in pages that runs of constant blocks (air) otherwise never touch.
            if (reused) std::fill(blk, blk + kBlockVoxels, 0.0f);
            return;
        }
        uint64_t* hv = spend && !hidden[b] ? t.hist_visible.data() + size_t(worker) * kBuckets : nullptr;
        transform_block(src, grid, b, blk, t.maxabs.data() + b * 3, t.hist.data() + size_t(worker) * kBuckets,
                        hv, smallest[size_t(worker)]);
    });
    sum_histograms(t.hist);
    sum_histograms(t.hist_visible);
    t.smallest_bits = *std::min_element(smallest.begin(), smallest.end());
}

template <class T>
Transformed transform_blocks(const T* src, const BlockGrid& grid, const std::vector<uint8_t>& hidden,
                             bool spend, int threads) {
    Transformed t;
    transform_blocks(src, grid, hidden, spend, threads, t);
    return t;
}

namespace {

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
        if (hidden[b]) clear_details(t.coefs.data() + b * kBlockVoxels);
    });
    return select_threshold(t.coefs, nblocks, n_keep, t.hist_visible, opt.threads);
}

}  // namespace

void StepInputs::add(const Transformed& t, uint64_t nblocks) {
    for (uint64_t b = 0; b < nblocks; ++b)
        for (int l = 0; l < 3; ++l) gmax[l] = std::max(gmax[l], t.maxabs[b * 3 + l]);
    smallest_bits = std::min(smallest_bits, t.smallest_bits);
}

// Pass 3: the steps, in value units; float32 as stored, so that encoder and decoder use
// the same numbers.
void choose_steps(const StepInputs& in, const Threshold& th, bool is_float, double step_ratio, Plan& plan,
                  EncodeStats& stats) {
    float tmag;
    std::memcpy(&tmag, &th.bits, 4);
    stats.threshold = std::isfinite(tmag) ? tmag : 0;
    const float* gmax = in.gmax;
    double delta = step_ratio * double(stats.threshold);
    if (th.bits == 0 && is_float && in.smallest_bits != UINT32_MAX) {
        // Every detail is kept, so no threshold sets the scale: take the smallest nonzero
        // magnitude, its low 16 bits cleared (wvol.md, "Steps"), else tiny data
        // (subnormals) would be quantized with a step far above its whole range.
        const uint32_t top = in.smallest_bits & 0xFFFF0000u;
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

namespace {

// Pass 4 for one cell's 64 coefficients `cc`: quantized into avg_q and cq, and `deq` the
// values the decoder will see; `tie_index` counts the ties met so far. A hidden block
// (`drop`) gives up what it would keep, ties included, so that every other block keeps
// exactly what a normal encode keeps there; `dropped` counts them. With `all` every
// nonzero detail is kept (the ties still counted). Returns whether any detail is kept.
bool quantize_cell(const float* cc, const Plan& plan, const Threshold& th, bool drop, bool all,
                   uint64_t& tie_index, int64_t& avg_q, int64_t* cq, float* deq, uint64_t& dropped) {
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
        if (all) {
            keep = bits != 0;
        } else if (keep && drop) {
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
// original: its values' range into [lo, hi], its squared error into sse. Returns its
// largest error.
template <class T>
double measure_cell(const T* src, const Dims& d, GridCoord o, uint32_t c, const float* deq, bool any_detail,
                    const CellLimits& limits, float& lo, float& hi, double& sse) {
    float rec[64];
    if (any_detail) {
        inverse_average_cell(deq, rec);
    } else {
        for (float& r : rec) r = deq[0];
    }
    const CellExtent ext(d, o, c);
    float out_lo = limits.lo, out_hi = limits.hi;  // as the decoder opens them
    range_within_type<T>(out_lo, out_hi);
    float l = INFINITY, h = -INFINITY;  // locals: float voxels may alias lo, hi
    double sum = 0, emax = 0;
    for (uint32_t z = 0; z < ext.nz; ++z)
        for (uint32_t y = 0; y < ext.ny; ++y) {
            const T* row = ext.row(src, d, y, z);
            const float* r = rec + 4 * y + 16 * z;
            for (uint32_t x = 0; x < ext.nx; ++x) {
                const T dv = to_voxel_in_range<T>(r[x], out_lo, out_hi);
                const float f = float(dv);
                l = std::min(l, f);
                h = std::max(h, f);
                const double e = double(dv) - double(row[x]);
                sum += e * e;
                emax = std::max(emax, std::fabs(e));
            }
        }
    lo = l;
    hi = h;
    sse += sum;
    return emax;
}

// Pass 4 for block b: its record, min-max header and error; tie_index is the number of
// ties at the threshold in the blocks before it. The cells in `all_cells` (bit c for cell
// c) keep all their details. Returns the cells that do not meet `limits`.
template <class T>
uint64_t quantize_block(const T* src, const BlockGrid& grid, const Transformed& t, uint64_t b, const Plan& plan,
                        const Threshold& th, uint64_t tie_index, bool drop, uint64_t all_cells,
                        const CellLimits& limits, BlockOut& bo) {
    const GridCoord o = grid.origin(b);
    const float* blk = t.coefs.data() + b * kBlockVoxels;
    int64_t avg_q[kCellsPerBlock];
    static thread_local std::vector<int64_t> q(kBlockVoxels);
    float mn = INFINITY, mx = -INFINITY;
    bo.sum_sq_err = 0;
    bo.max_err = 0;
    bo.dropped = 0;
    bo.kept = 0;
    uint64_t failing = 0;
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        float deq[64], lo, hi;
        const bool any_detail = quantize_cell(blk + c * kCoefsPerCell, plan, th, drop, all_cells >> c & 1,
                                              tie_index, avg_q[c], q.data() + c * kCoefsPerCell, deq, bo.dropped);
        const double err = measure_cell(src, grid.dims, o, c, deq, any_detail, limits, lo, hi, bo.sum_sq_err);
        if (err > limits.max_error) failing |= uint64_t(1) << c;
        bo.max_err = std::max(bo.max_err, err);
        mn = std::min(mn, lo);
        mx = std::max(mx, hi);
    }
    bo.min = mn;
    bo.max = mx;
    write_record(avg_q, q.data(), bo.record, bo.kept);
    return failing;
}

// Block b coded to meet `limits`: its failing cells keep all their details, and if some
// still fail the block is coded exactly.
template <class T>
void code_block(const T* src, const BlockGrid& grid, const Transformed& t, uint64_t b, const Plan& plan,
                const Threshold& th, uint64_t tie_index, bool drop, const CellLimits& limits, BlockOut& bo) {
    uint64_t failing = quantize_block(src, grid, t, b, plan, th, tie_index, drop, 0, limits, bo);
    if (failing) {
        bo.limited_cells = uint32_t(__builtin_popcountll(failing));
        failing = quantize_block(src, grid, t, b, plan, th, tie_index, drop, failing, limits, bo);
        if (failing) {
            encode_exact(src, grid, b, true, bo);
            bo.limited_exact = true;
        }
    }
}

}  // namespace

template <class T>
void code_blocks_at(const T* src, const Plan& plan, const Transformed& t, const Threshold& th,
                    const uint64_t* tie_base, uint64_t tie_offset, const std::vector<uint8_t>& hidden,
                    const CellLimits& limits, const EncodeOptions& opt, std::vector<BlockOut>& out,
                    const std::function<bool(uint64_t)>& wanted, const std::function<void(int)>& done) {
    const BlockGrid& grid = plan.grid;
    parallel_for(grid.count(), opt.threads, 4, [&](uint64_t b, int worker) {
        BlockOut& bo = out[b];
        if (wanted && !wanted(b)) return;
        if (t.exact[b]) {
            encode_exact(src, grid, b, true, bo, t.exact[b] == 2);
            return;
        }
        const bool drop = !hidden.empty() && hidden[b];
        code_block(src, grid, t, b, plan, th, tie_offset + tie_base[b], drop, limits, bo);
        // Noise at a high keep can cost more than the voxels: then exact is also smaller.
        // (A hidden block's record is never longer than its normal one, so it only turns
        // exact where the normal encode does too.)
        if (!bo.exact && bo.record.size() > stored_record_bytes(grid.extent(b), sizeof(T)))
            encode_exact(src, grid, b, true, bo);
        bo.hidden = drop && !bo.exact;
        if (done) done(worker);
    });
}

template <class T>
std::vector<BlockOut> code_blocks(const T* src, Plan& plan, Transformed& t, std::vector<uint8_t>& hidden,
                                  bool spend, double keep, double step_ratio, const CellLimits& limits,
                                  const EncodeOptions& opt, EncodeStats& stats, double progress_from,
                                  double progress_to, uint32_t sample_every) {
    const BlockGrid& grid = plan.grid;
    const uint64_t nblocks = grid.count();
    const uint64_t nchunks = chunk_count(nblocks, opt.blocks_per_chunk);
    const Threshold th = choose_threshold(t, nblocks, hidden, spend, keep, opt, stats);
    StepInputs steps;
    steps.add(t, nblocks);
    choose_steps(steps, th, std::is_same_v<T, float>, step_ratio, plan, stats);
    const std::vector<uint64_t> tie_base = tie_bases(t.coefs, nblocks, th, opt.threads);

    std::vector<BlockOut> out(nblocks);
    std::atomic<uint64_t> coded{0};
    std::function<bool(uint64_t)> wanted;
    if (sample_every > 1)
        wanted = [&](uint64_t b) { return chunk_sampled(b / opt.blocks_per_chunk, nchunks, sample_every); };
    std::function<void(int)> done;
    if (opt.progress)
        done = [&](int worker) {
            const uint64_t d = ++coded;
            if (worker == 0 && (d & 255) == 0)
                opt.progress(progress_from + (progress_to - progress_from) * double(d) / double(nblocks));
        };
    code_blocks_at(src, plan, t, th, tie_base.data(), 0, hidden, limits, opt, out, wanted, done);
    return out;
}

#define WVOL_LOSSY_PASSES(T)                                                                              \
    template Transformed transform_blocks(const T*, const BlockGrid&, const std::vector<uint8_t>&, bool, int);   \
    template void transform_blocks(const T*, const BlockGrid&, const std::vector<uint8_t>&, bool, int,            \
                                   Transformed&);                                                                \
    template std::vector<BlockOut> code_blocks(const T*, Plan&, Transformed&, std::vector<uint8_t>&, bool,       \
                                               double, double, const CellLimits&, const EncodeOptions&,          \
                                               EncodeStats&, double, double, uint32_t);                          \
    template void code_blocks_at(const T*, const Plan&, const Transformed&, const Threshold&, const uint64_t*,    \
                                 uint64_t, const std::vector<uint8_t>&, const CellLimits&, const EncodeOptions&,  \
                                 std::vector<BlockOut>&, const std::function<bool(uint64_t)>&,                   \
                                 const std::function<void(int)>&);
WVOL_LOSSY_PASSES(uint8_t)
WVOL_LOSSY_PASSES(int16_t)
WVOL_LOSSY_PASSES(uint16_t)
WVOL_LOSSY_PASSES(float)
#undef WVOL_LOSSY_PASSES

}  // namespace wvol::detail
