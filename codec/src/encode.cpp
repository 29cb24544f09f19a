// Encoder: transform every 16^3 block, choose one global threshold, quantize, write
// compact block records, and compress groups of records with zstd.
#include <xxhash.h>
#include <zstd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <new>

#include "block_gather.h"
#include "buffer.h"
#include "kernels.h"
#include "layout.h"
#include "parallel.h"
#include "wvol/wvol.h"

namespace wvol {
namespace {

using namespace detail;

// Per-block results gathered by the parallel passes.
struct BlockOut {
    std::vector<uint8_t> record;
    bool exact = false;   // a stored record, or a lifting record in a lossy file (major 2)
    bool stored = false;
    float min = 0, max = 0;
    uint64_t kept = 0;
    bool hidden = false;   // hidden from the scene: details dropped
    uint64_t dropped = 0;  // details the threshold chose here and the scene dropped
    double sum_sq_err = 0;
    double max_err = 0;
};

// Writes the compact record (formats/wvol.md, "Block records").
// avg_q: 64 quantized averages; q: 64x64 quantized coefficients (index 0 ignored).
// kind_flags is kLiftingRecordFlag for an exact block in a lossy file, else 0.
void write_record(const int64_t* avg_q, const int64_t* q, std::vector<uint8_t>& out, uint64_t& kept,
                  uint8_t kind_flags = 0) {
    uint64_t cell_mask = 0;
    for (int c = 0; c < kCellsPerBlock; ++c)
        for (int i = 1; i < kCoefsPerCell; ++i)
            if (q[c * kCoefsPerCell + i]) {
                cell_mask |= uint64_t(1) << c;
                break;
            }
    bool constant = cell_mask == 0;
    for (int c = 1; c < kCellsPerBlock && constant; ++c) constant = avg_q[c] == avg_q[0];
    out.clear();
    if (constant) {
        out.push_back(uint8_t(RecordKind::kConstant) | kind_flags);
        put_varint(out, zigzag(avg_q[0]));
        return;
    }
    out.push_back(uint8_t(RecordKind::kGeneral) | kind_flags);
    int64_t prev = 0;
    for (int c = 0; c < kCellsPerBlock; ++c) {
        put_varint(out, zigzag(avg_q[c] - prev));
        prev = avg_q[c];
    }
    size_t at = out.size();
    out.resize(at + 8);
    put_u64(out.data() + at, cell_mask);
    for (int c = 0; c < kCellsPerBlock; ++c) {
        if (!(cell_mask >> c & 1)) continue;
        const int64_t* cq = q + c * kCoefsPerCell;
        uint8_t l2 = 0, presence = 0, gm[8] = {};
        for (int k = 1; k < 8; ++k)
            if (cq[k]) l2 |= uint8_t(1 << (k - 1));
        for (int g = 0; g < 8; ++g) {
            for (int k = 1; k < 8; ++k)
                if (cq[coef_index_l1(g, k)]) gm[g] |= uint8_t(1 << (k - 1));
            if (gm[g]) presence |= uint8_t(1 << g);
        }
        out.push_back(l2);
        out.push_back(presence);
        for (int g = 0; g < 8; ++g)
            if (gm[g]) out.push_back(gm[g]);
    }
    for (int c = 0; c < kCellsPerBlock; ++c) {
        if (!(cell_mask >> c & 1)) continue;
        const int64_t* cq = q + c * kCoefsPerCell;
        for (int i = 1; i < kCoefsPerCell; ++i)
            if (cq[i]) {
                put_varint(out, zigzag(cq[i]));
                ++kept;
            }
    }
}

// Lossy float32 blocks holding NaN, Inf or magnitudes whose transform sums could
// overflow float32 (at most 8x a voxel per level) are coded exactly instead.
constexpr float kMaxLossyMagnitude = 1e37f;

template <class T>
bool block_needs_exact(const T* src, const Grid& grid, uint32_t x0, uint32_t y0, uint32_t z0) {
    if constexpr (!std::is_same_v<T, float>) {
        return false;
    } else {
        const BlockExtent ext = block_extent(grid.dims, x0, y0, z0);
        for (uint32_t z = 0; z < ext.nz; ++z)
            for (uint32_t y = 0; y < ext.ny; ++y) {
                const float* row = src + ((uint64_t(z0) + z) * grid.dims.y + y0 + y) * grid.dims.x + x0;
                for (uint32_t x = 0; x < ext.nx; ++x)
                    if (!(std::fabs(row[x]) <= kMaxLossyMagnitude)) return true;
            }
        return false;
    }
}

// A stored record: kind, then the block's in-volume voxels, x fastest, little-endian.
template <class T>
void write_stored(const T* src, const Grid& grid, uint32_t x0, uint32_t y0, uint32_t z0, std::vector<uint8_t>& out) {
    const BlockExtent ext = block_extent(grid.dims, x0, y0, z0);
    out.assign(1 + ext.voxels() * sizeof(T), 0);
    out[0] = uint8_t(RecordKind::kStored);
    uint8_t* p = out.data() + 1;
    for (uint32_t z = 0; z < ext.nz; ++z)
        for (uint32_t y = 0; y < ext.ny; ++y) {
            const T* row = src + ((uint64_t(z0) + z) * grid.dims.y + y0 + y) * grid.dims.x + x0;
            for (uint32_t x = 0; x < ext.nx; ++x, p += sizeof(T)) {
                if constexpr (sizeof(T) == 1) {
                    *p = uint8_t(row[x]);
                } else if constexpr (sizeof(T) == 2) {
                    put_u16(p, uint16_t(row[x]));
                } else {
                    put_f32(p, row[x]);
                }
            }
        }
}

// Codes a block exactly: a lifting record (flagged as such when the file is lossy), or a
// stored record when that is smaller, so no block grows past its raw size plus one byte.
template <class T>
void encode_exact(const T* src, const Grid& grid, uint64_t b, bool lossy_file, BlockOut& bo) {
    uint32_t x0, y0, z0;
    grid.origin(b, x0, y0, z0);
    static thread_local std::vector<int64_t> q(kBlockVoxels);
    int64_t avg_q[kCellsPerBlock];
    lift_block(src, grid, x0, y0, z0, avg_q, q.data());
    bo.kept = 0;
    write_record(avg_q, q.data(), bo.record, bo.kept, lossy_file ? kLiftingRecordFlag : 0);
    const BlockExtent ext = block_extent(grid.dims, x0, y0, z0);
    bo.stored = bo.record.size() > 1 + ext.voxels() * sizeof(T);
    if (bo.stored) {
        write_stored(src, grid, x0, y0, z0, bo.record);
        bo.kept = 0;
    }
    bo.exact = lossy_file || bo.stored;
    // Min and max of the real voxels; NaN is left out (it compares false).
    float mn = std::numeric_limits<float>::infinity(), mx = -mn;
    for (uint32_t z = 0; z < ext.nz; ++z)
        for (uint32_t y = 0; y < ext.ny; ++y) {
            const T* row = src + ((uint64_t(z0) + z) * grid.dims.y + y0 + y) * grid.dims.x + x0;
            for (uint32_t x = 0; x < ext.nx; ++x) {
                const float f = float(row[x]);
                if (f < mn) mn = f;
                if (f > mx) mx = f;
            }
        }
    if (mn > mx) mn = mx = std::numeric_limits<float>::quiet_NaN();  // all NaN
    bo.min = mn;
    bo.max = mx;
    bo.sum_sq_err = 0;
    bo.max_err = 0;
}

// Original-volume statistics for PSNR and SNR, over the finite voxels; returns their count.
template <class T>
uint64_t original_stats(const T* v, uint64_t n, int threads, ErrorStats& e) {
    const uint64_t kGrain = 1 << 20;
    uint64_t parts = (n + kGrain - 1) / kGrain;
    std::vector<double> sums(parts), sq(parts), mins(parts), maxs(parts), shifts(parts);
    std::vector<uint64_t> counts(parts);
    parallel_for(parts, threads, 1, [&](uint64_t p, int) {
        uint64_t begin = p * kGrain, end = std::min(n, begin + kGrain), count = 0;
        double shift = 0, s = 0, s2 = 0, mn = INFINITY, mx = -INFINITY;
        for (uint64_t i = begin; i < end; ++i) {
            double x = double(v[i]);
            if constexpr (std::is_same_v<T, float>)
                if (!std::isfinite(x)) continue;
            if (count++ == 0) shift = x;
            double dx = x - shift;
            s += dx;
            s2 += dx * dx;
            mn = std::min(mn, x);
            mx = std::max(mx, x);
        }
        // Sums about the chunk's first value, to merge without cancellation.
        sums[p] = s;
        sq[p] = s2;
        mins[p] = mn;
        maxs[p] = mx;
        shifts[p] = shift;
        counts[p] = count;
    });
    // Merge with Chan's parallel variance formula.
    double count = 0, mean = 0, m2 = 0;
    e.original_min = INFINITY;
    e.original_max = -INFINITY;
    for (uint64_t p = 0; p < parts; ++p) {
        if (!counts[p]) continue;
        double nb = double(counts[p]);
        double mb = shifts[p] + sums[p] / nb;
        double m2b = sq[p] - sums[p] * sums[p] / nb;
        double delta = mb - mean;
        double tot = count + nb;
        mean += delta * nb / tot;
        m2 += m2b + delta * delta * count * nb / tot;
        count = tot;
        e.original_min = std::min(e.original_min, mins[p]);
        e.original_max = std::max(e.original_max, maxs[p]);
    }
    if (count == 0) e.original_min = e.original_max = 0;
    e.original_variance = count > 0 ? std::max(0.0, m2 / count) : 0;
    return uint64_t(count);
}

void finish_error_stats(ErrorStats& e, double sum_sq, double max_err, uint64_t n) {
    double mse = n ? sum_sq / double(n) : 0;
    e.rmse = std::sqrt(mse);
    e.max_abs_error = max_err;
    double range = e.original_max - e.original_min;
    const double inf = std::numeric_limits<double>::infinity();
    if (mse == 0) {
        e.psnr_db = inf;
        e.snr_db = inf;
    } else {
        // A constant original has no range or variance: the ratio is 0, i.e. -inf dB.
        e.psnr_db = range > 0 ? 20 * std::log10(range / e.rmse) : -inf;
        e.snr_db = e.original_variance > 0 ? 10 * std::log10(e.original_variance / mse) : -inf;
    }
}

// Whether [mn, mx] meets one of the closed intervals. An empty range (mn > mx: all NaN)
// meets none.
bool meets(float mn, float mx, const std::vector<ValueInterval>& visible) {
    for (const ValueInterval& v : visible)
        if (double(mn) <= v.hi && v.lo <= double(mx)) return true;
    return false;
}

// Per block, 1 when the scene hides it (EncodeOptions::scene): the range of the original
// voxels of its 27-neighbourhood, NaN left out, meets no visible interval.
template <class T>
std::vector<uint8_t> scene_hidden(const T* src, const Grid& grid, const std::vector<ValueInterval>& visible,
                                  int threads) {
    const uint64_t nblocks = grid.blocks();
    std::vector<float> lo(nblocks), hi(nblocks);
    parallel_for(nblocks, threads, 4, [&](uint64_t b, int) {
        uint32_t x0, y0, z0;
        grid.origin(b, x0, y0, z0);
        const BlockExtent ext = block_extent(grid.dims, x0, y0, z0);
        float mn = std::numeric_limits<float>::infinity(), mx = -mn;
        for (uint32_t z = 0; z < ext.nz; ++z)
            for (uint32_t y = 0; y < ext.ny; ++y) {
                const T* row = src + ((uint64_t(z0) + z) * grid.dims.y + y0 + y) * grid.dims.x + x0;
                for (uint32_t x = 0; x < ext.nx; ++x) {
                    const float f = float(row[x]);  // NaN compares false: left out
                    if (f < mn) mn = f;
                    if (f > mx) mx = f;
                }
            }
        lo[b] = mn;
        hi[b] = mx;
    });
    const uint32_t nbx = grid.nx, nby = grid.ny, nbz = grid.nz;
    std::vector<uint8_t> hidden(nblocks);
    parallel_for(nblocks, threads, 16, [&](uint64_t b, int) {
        const uint32_t bx = uint32_t(b % nbx), by = uint32_t(b / nbx % nby), bz = uint32_t(b / (uint64_t(nbx) * nby));
        float mn = std::numeric_limits<float>::infinity(), mx = -mn;
        for (uint32_t z = bz ? bz - 1 : 0; z <= std::min(bz + 1, nbz - 1); ++z)
            for (uint32_t y = by ? by - 1 : 0; y <= std::min(by + 1, nby - 1); ++y)
                for (uint32_t x = bx ? bx - 1 : 0; x <= std::min(bx + 1, nbx - 1); ++x) {
                    const uint64_t n = (uint64_t(z) * nby + y) * nbx + x;
                    mn = std::min(mn, lo[n]);
                    mx = std::max(mx, hi[n]);
                }
        hidden[b] = !meets(mn, mx, visible);
    });
    return hidden;
}

struct Plan {
    Grid grid;
    VoxelType type;
    Transform transform;
    float step_avg = 1, step_l2 = 1, step_l1 = 1;
    float keep = 0;
    uint16_t minor = 0;
    uint32_t header_bytes = kHeaderBytes;
};

// Threshold selection over weighted magnitudes, exact to the coefficient: a histogram
// of the top 16 bits of the (non-negative) float pattern, then of the low 16 bits inside
// the crossing bucket. Ties at the threshold are taken in block order.
struct Threshold {
    uint32_t bits = 0;        // float bits of the threshold magnitude
    uint64_t ties_needed = 0; // coefficients with exactly `bits` to keep
};

inline uint32_t float_bits(float f) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    return u;
}

constexpr float kWeightL1 = 2.8284271247461903f;  // sqrt(8): a level-1 detail spans 8 voxels
constexpr float kWeightL2 = 8.0f;                 // sqrt(64): a level-2 detail spans 64

inline float weighted(const float* cell, int i) {
    return std::fabs(cell[i]) * (i < 8 ? kWeightL2 : kWeightL1);
}

// The threshold is the n_keep-th largest weighted magnitude, as float bits (nonnegative,
// so they order as the values do and bit 31 is 0). It is found by a radix select whose
// first digit (bits 30..20) is histogrammed during the transform pass; then, when few
// magnitudes share the threshold's first digit (the usual case), by selecting among
// them, else by two more digits (bits 19..10 and 9..0). The tables are 16 KB a worker:
// the 512 KB ones of a 16-bit digit dominated small encodes.
struct RadixDigit {
    int shift, width;
};
constexpr RadixDigit kDigits[3] = {{20, 11}, {10, 10}, {0, 10}};
constexpr size_t kBuckets = size_t(1) << 11;  // the widest digit

// Sums the per-worker histograms of `scratch` (workers * kBuckets counts) into its first.
void sum_histograms(std::vector<uint64_t>& scratch) {
    for (size_t w = kBuckets; w < scratch.size(); w += kBuckets)
        for (size_t i = 0; i < kBuckets; ++i) scratch[i] += scratch[w + i];
}

// `scratch` holds, in its first kBuckets counts, the histogram of the first digit of every
// nonzero weighted magnitude; it is reused for the other digits.
Threshold select_threshold(const HugeBuffer<float>& coefs, uint64_t nblocks, uint64_t n_keep,
                           std::vector<uint64_t>& scratch, int threads) {
    Threshold t;
    if (n_keep == 0) {
        t.bits = 0x7F800000u;  // +inf: nothing passes
        return t;
    }
    const int workers = parallel_workers(nblocks, threads, 16);
    uint64_t above = 0;   // magnitudes known to be larger than the threshold
    uint32_t prefix = 0;  // the threshold's digits chosen so far
    for (int d = 0; d < 3; ++d) {
        const RadixDigit digit = kDigits[d];
        if (d > 0) {
            // Counts of this digit among the magnitudes whose higher digits match.
            const int prefix_shift = kDigits[d - 1].shift;
            const uint32_t mask = (1u << digit.width) - 1;
            scratch.assign(size_t(workers) * kBuckets, 0);
            parallel_for(nblocks, workers, 16, [&](uint64_t b, int w) {
                const float* blk = coefs.data() + b * kBlockVoxels;
                uint64_t* h = scratch.data() + size_t(w) * kBuckets;
                for (int c = 0; c < kCellsPerBlock; ++c)
                    for (int i = 1; i < kCoefsPerCell; ++i) {
                        const uint32_t bits = float_bits(weighted(blk + c * kCoefsPerCell, i));
                        if (bits != 0 && (bits >> prefix_shift) == prefix) ++h[(bits >> digit.shift) & mask];
                    }
            });
            sum_histograms(scratch);
        }
        const uint64_t* h = scratch.data();
        int64_t bucket = (int64_t(1) << digit.width) - 1;
        for (; bucket >= 0; --bucket) {
            if (above + h[bucket] >= n_keep) break;
            above += h[bucket];
        }
        if (bucket < 0) {
            // Only possible on the first digit: fewer nonzero details than requested.
            t.bits = 0;  // keep them all
            return t;
        }
        prefix = (prefix << digit.width) | uint32_t(bucket);
        if (d == 0 && h[bucket] <= std::max<uint64_t>(uint64_t(1) << 20, nblocks * kBlockVoxels / 8)) {
            // Few enough magnitudes share the first digit with the threshold: gather them
            // in one pass and select among them, instead of two more passes over all.
            const uint32_t first = prefix;
            std::vector<std::vector<uint32_t>> found(static_cast<size_t>(workers));
            parallel_for(nblocks, workers, 16, [&](uint64_t b, int w) {
                const float* blk = coefs.data() + b * kBlockVoxels;
                auto& out = found[size_t(w)];
                for (int c = 0; c < kCellsPerBlock; ++c)
                    for (int i = 1; i < kCoefsPerCell; ++i) {
                        const uint32_t bits = float_bits(weighted(blk + c * kCoefsPerCell, i));
                        if (bits != 0 && (bits >> digit.shift) == first) out.push_back(bits);
                    }
            });
            std::vector<uint32_t> cand = std::move(found[0]);
            for (size_t w = 1; w < found.size(); ++w) cand.insert(cand.end(), found[w].begin(), found[w].end());
            // The threshold is the rank-th largest candidate; the value, unlike the order
            // of the candidates, does not depend on the thread count.
            const uint64_t rank = n_keep - above;  // 1 .. cand.size()
            std::nth_element(cand.begin(), cand.begin() + long(rank - 1), cand.end(), std::greater<uint32_t>());
            t.bits = cand[rank - 1];
            above += uint64_t(std::count_if(cand.begin(), cand.end(), [&](uint32_t v) { return v > t.bits; }));
            t.ties_needed = n_keep - above;
            return t;
        }
    }
    t.bits = prefix;
    t.ties_needed = n_keep - above;
    return t;
}

// Details the threshold keeps in each block, ties handed out in block order as the
// quantizer hands them out.
std::vector<uint64_t> kept_per_block(const HugeBuffer<float>& coefs, uint64_t nblocks, const Threshold& th,
                                     int threads) {
    std::vector<uint64_t> above(nblocks), ties(nblocks);
    parallel_for(nblocks, threads, 16, [&](uint64_t b, int) {
        const float* blk = coefs.data() + b * kBlockVoxels;
        uint64_t a = 0, t = 0;
        for (int c = 0; c < kCellsPerBlock; ++c)
            for (int i = 1; i < kCoefsPerCell; ++i) {
                const uint32_t bits = float_bits(weighted(blk + c * kCoefsPerCell, i));
                a += bits > th.bits && bits != 0;
                t += bits == th.bits;
            }
        above[b] = a;
        ties[b] = th.ties_needed ? t : 0;
    });
    uint64_t ties_left = th.ties_needed;
    for (uint64_t b = 0; b < nblocks; ++b) {
        const uint64_t t = std::min(ties_left, ties[b]);
        ties_left -= t;
        above[b] += t;
    }
    return above;
}

template <class T>
std::vector<BlockOut> encode_lossy(const T* src, Plan& plan, const EncodeOptions& opt,
                                   EncodeStats& stats) {
    const Grid& grid = plan.grid;
    const uint64_t nblocks = grid.blocks();
    const int threads = opt.threads;
    HugeBuffer<float> coefs(nblocks * kBlockVoxels);
    std::vector<float> maxabs(nblocks * 3, 0.0f);  // per block: average, level 2, level 1

    const int workers = parallel_workers(nblocks, threads, 4);
    std::vector<uint64_t> hist(size_t(workers) * kBuckets, 0);  // per worker, then summed
    // Per worker: the smallest nonzero weighted magnitude's bits (see the step below).
    std::vector<uint32_t> smallest(size_t(workers), UINT32_MAX);
    std::vector<uint8_t> exact(nblocks, 0);
    // With a scene, hidden blocks; spending on the visible ones needs a second histogram
    // that leaves the hidden blocks out, since the normal threshold is still wanted for
    // dropped_details.
    std::vector<uint8_t> hidden;
    if (!opt.scene.visible.empty()) hidden = scene_hidden(src, grid, opt.scene.visible, threads);
    const bool spend = !hidden.empty() && opt.spend_on_visible;
    std::vector<uint64_t> hist_visible(spend ? hist.size() : 0, 0);
    parallel_for(nblocks, workers, 4, [&](uint64_t b, int worker) {
        uint32_t x0, y0, z0;
        grid.origin(b, x0, y0, z0);
        Support sup(grid, x0, y0, z0);
        float* blk = coefs.data() + b * kBlockVoxels;
        if (block_needs_exact(src, grid, x0, y0, z0)) {
            // Coded exactly later; its coefficients take no share of the kept details.
            exact[b] = 1;
            std::fill(blk, blk + kBlockVoxels, 0.0f);
            return;
        }
        float* ma = maxabs.data() + b * 3;
        uint64_t* h = hist.data() + size_t(worker) * kBuckets;
        uint64_t* hv = spend && !hidden[b] ? hist_visible.data() + size_t(worker) * kBuckets : nullptr;
        uint32_t& least = smallest[size_t(worker)];
        float v[64];
        for (int c = 0; c < kCellsPerBlock; ++c) {
            float* cc = blk + c * kCoefsPerCell;
            gather_cell(src, grid, x0, y0, z0, c, v, [](T x) { return float(x); });
            forward_average_cell(v, cc);
            for (int g = 0; g < 8; ++g)
                if (!sup.group_inside[c][g])
                    for (int k = 1; k < 8; ++k) cc[coef_index_l1(g, k)] = 0;
            if (!sup.cell_inside[c])
                for (int k = 1; k < 8; ++k) cc[k] = 0;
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
    });
    sum_histograms(hist);
    const uint32_t smallest_bits = *std::min_element(smallest.begin(), smallest.end());
    if (opt.progress) opt.progress(0.3);

    stats.detail_slots = nblocks * kCellsPerBlock * (kCoefsPerCell - 1);
    double want = std::clamp(opt.keep_percent, 0.0, 100.0) / 100.0 * double(stats.detail_slots);
    uint64_t n_keep = uint64_t(std::llround(want));
    Threshold th = select_threshold(coefs, nblocks, n_keep, hist, threads);
    for (uint64_t b = 0; b < hidden.size(); ++b) hidden[b] &= !exact[b];  // exact blocks stay
    if (spend) {
        // What the normal threshold keeps in hidden blocks is what they give up; then
        // the same number of details is chosen among the other blocks alone.
        const std::vector<uint64_t> kept = kept_per_block(coefs, nblocks, th, threads);
        for (uint64_t b = 0; b < nblocks; ++b)
            if (hidden[b]) stats.dropped_details += kept[b];
        parallel_for(nblocks, threads, 16, [&](uint64_t b, int) {
            if (!hidden[b]) return;
            float* blk = coefs.data() + b * kBlockVoxels;
            for (int c = 0; c < kCellsPerBlock; ++c) std::fill(blk + c * kCoefsPerCell + 1, blk + (c + 1) * kCoefsPerCell, 0.0f);
        });
        sum_histograms(hist_visible);
        th = select_threshold(coefs, nblocks, n_keep, hist_visible, threads);
    }
    if (opt.progress) opt.progress(0.5);
    float tmag;
    std::memcpy(&tmag, &th.bits, 4);
    stats.threshold = std::isfinite(tmag) ? tmag : 0;

    // Steps in value units; float32 as stored, so encoder and decoder use the same numbers.
    float gmax[3] = {0, 0, 0};
    for (uint64_t b = 0; b < nblocks; ++b)
        for (int l = 0; l < 3; ++l) gmax[l] = std::max(gmax[l], maxabs[b * 3 + l]);
    double delta = opt.step_ratio * double(stats.threshold);
    if (th.bits == 0 && std::is_same_v<T, float>) {
        // Every detail is kept, so no threshold sets the scale: take the smallest nonzero
        // magnitude, its low 16 bits cleared (wvol.md, "Steps"), else tiny data
        // (subnormals) would be quantized with a step far above its whole range.
        if (smallest_bits != UINT32_MAX) {
            const uint32_t top = smallest_bits & 0xFFFF0000u;
            const uint32_t bits = top ? top : 1;
            float m;
            std::memcpy(&m, &bits, 4);
            delta = opt.step_ratio * double(m);
        }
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

    // Ties at the threshold: count per block, then hand out the quota in block order.
    std::vector<uint64_t> tie_base(nblocks + 1, 0);
    if (th.ties_needed) {
        parallel_for(nblocks, threads, 16, [&](uint64_t b, int) {
            const float* blk = coefs.data() + b * kBlockVoxels;
            uint64_t n = 0;
            for (int c = 0; c < kCellsPerBlock; ++c)
                for (int i = 1; i < kCoefsPerCell; ++i)
                    n += float_bits(weighted(blk + c * kCoefsPerCell, i)) == th.bits;
            tie_base[b + 1] = n;
        });
        for (uint64_t b = 0; b < nblocks; ++b) tie_base[b + 1] += tie_base[b];
    }

    std::vector<BlockOut> out(nblocks);
    std::atomic<uint64_t> done{0};
    parallel_for(nblocks, threads, 4, [&](uint64_t b, int worker) {
        uint32_t x0, y0, z0;
        grid.origin(b, x0, y0, z0);
        BlockOut& bo = out[b];
        if (exact[b]) {
            encode_exact(src, grid, b, true, bo);
            return;
        }
        const float* blk = coefs.data() + b * kBlockVoxels;
        int64_t avg_q[kCellsPerBlock];
        static thread_local std::vector<int64_t> q(kBlockVoxels);
        uint64_t tie_index = tie_base[b];
        const bool drop = !hidden.empty() && hidden[b];
        float mn = std::numeric_limits<float>::infinity(), mx = -mn;
        for (int c = 0; c < kCellsPerBlock; ++c) {
            const float* cc = blk + c * kCoefsPerCell;
            int64_t* cq = q.data() + c * kCoefsPerCell;
            float deq[64];
            double a = std::nearbyint(double(cc[0]) / plan.step_avg);
            avg_q[c] = int64_t(std::clamp(a, -2147483647.0, 2147483647.0));
            deq[0] = dequantize(avg_q[c], plan.step_avg);
            cq[0] = 0;
            bool any_detail = false;
            for (int i = 1; i < kCoefsPerCell; ++i) {
                uint32_t bits = float_bits(weighted(cc, i));
                bool keep = bits > th.bits && bits != 0;
                if (bits == th.bits && th.ties_needed) keep = tie_index++ < th.ties_needed;
                // A hidden block gives up what it would keep, ties included, so that every
                // other block keeps exactly what a normal encode keeps there.
                if (keep && drop) {
                    ++bo.dropped;
                    keep = false;
                }
                if (!keep) {
                    cq[i] = 0;
                    deq[i] = 0;
                    continue;
                }
                float step = i < 8 ? plan.step_l2 : plan.step_l1;
                double qq = std::nearbyint(double(cc[i]) / step);
                qq = std::clamp(qq, -2147483647.0, 2147483647.0);
                if (qq == 0) qq = cc[i] > 0 ? 1 : -1;
                cq[i] = int64_t(qq);
                deq[i] = dequantize(cq[i], step);
                any_detail = true;
            }
            // Decode exactly as the decoder will, for min-max headers and error.
            float rec[64];
            if (any_detail) {
                inverse_average_cell(deq, rec);
            } else {
                for (float& r : rec) r = deq[0];
            }
            CellExtent ext(grid, x0, y0, z0, c);
            double sse = 0, emax = 0;
            for (uint32_t z = 0; z < ext.nz; ++z)
                for (uint32_t y = 0; y < ext.ny; ++y) {
                    const T* row = ext.row(src, grid, y, z);
                    const float* r = rec + 4 * y + 16 * z;
                    for (uint32_t x = 0; x < ext.nx; ++x) {
                        T dv = to_voxel<T>(r[x]);
                        float f = float(dv);
                        mn = std::min(mn, f);
                        mx = std::max(mx, f);
                        double e = double(dv) - double(row[x]);
                        sse += e * e;
                        emax = std::max(emax, std::fabs(e));
                    }
                }
            bo.sum_sq_err += sse;
            bo.max_err = std::max(bo.max_err, emax);
        }
        bo.min = mn;
        bo.max = mx;
        write_record(avg_q, q.data(), bo.record, bo.kept);
        // Noise at a high keep can cost more than the voxels: then exact is also smaller.
        // (A hidden block's record is never longer than its normal one, so it only turns
        // exact where the normal encode does too.)
        if (bo.record.size() > 1 + block_extent(grid.dims, x0, y0, z0).voxels() * sizeof(T)) {
            encode_exact(src, grid, b, true, bo);
            bo.dropped = 0;
        }
        bo.hidden = drop && !bo.exact;
        uint64_t d = ++done;
        if (worker == 0 && opt.progress && (d & 255) == 0) opt.progress(0.5 + 0.4 * double(d) / double(nblocks));
    });
    return out;
}

template <class T>
std::vector<BlockOut> encode_lossless(const T* src, Plan& plan, const EncodeOptions& opt,
                                      EncodeStats& stats) {
    const Grid& grid = plan.grid;
    const uint64_t nblocks = grid.blocks();
    stats.detail_slots = nblocks * kCellsPerBlock * (kCoefsPerCell - 1);
    std::vector<BlockOut> out(nblocks);
    std::atomic<uint64_t> done{0};
    parallel_for(nblocks, opt.threads, 4, [&](uint64_t b, int worker) {
        encode_exact(src, grid, b, false, out[b]);
        uint64_t d = ++done;
        if (worker == 0 && opt.progress && (d & 255) == 0) opt.progress(0.9 * double(d) / double(nblocks));
    });
    return out;
}

Result<std::vector<uint8_t>> assemble(const Plan& plan, const EncodeOptions& opt,
                                      std::vector<BlockOut>& blocks, EncodeStats& stats) {
    const uint64_t nblocks = blocks.size();
    const uint32_t bpc = opt.blocks_per_chunk;
    const uint64_t nchunks = (nblocks + bpc - 1) / bpc;
    if (nchunks > std::numeric_limits<uint32_t>::max())
        return Status(ErrorCode::kTooLarge, "too many chunks; raise blocks_per_chunk");

    struct Chunk {
        std::vector<uint8_t> stored;
        uint32_t raw_size = 0;
        ChunkCodec codec = ChunkCodec::kZstd;
        uint64_t hash = 0;
    };
    std::vector<Chunk> chunks(nchunks);
    std::vector<uint32_t> rec_offset(nblocks);
    std::atomic<bool> failed{false};
    int workers = resolve_threads(opt.threads);
    std::vector<ZSTD_CCtx*> ctx(workers, nullptr);
    parallel_for(nchunks, workers, 1, [&](uint64_t ci, int w) {
        uint64_t b0 = ci * bpc, b1 = std::min(nblocks, b0 + bpc);
        std::vector<uint8_t> raw;
        for (uint64_t b = b0; b < b1; ++b) {
            rec_offset[b] = uint32_t(raw.size());
            raw.insert(raw.end(), blocks[b].record.begin(), blocks[b].record.end());
        }
        Chunk& ch = chunks[ci];
        ch.raw_size = uint32_t(raw.size());
        if (!ctx[w]) ctx[w] = ZSTD_createCCtx();
        std::vector<uint8_t> z(ZSTD_compressBound(raw.size()));
        size_t zn = ctx[w] ? ZSTD_compressCCtx(ctx[w], z.data(), z.size(), raw.data(), raw.size(), opt.zstd_level)
                           : size_t(-1);
        if (ZSTD_isError(zn)) {
            failed = true;
            return;
        }
        if (zn < raw.size()) {
            z.resize(zn);
            ch.stored = std::move(z);
            ch.codec = ChunkCodec::kZstd;
        } else {
            // Incompressible (noise): store as is, so the file never grows past the raw records.
            ch.stored = std::move(raw);
            ch.codec = ChunkCodec::kStored;
        }
        ch.hash = XXH64(ch.stored.data(), ch.stored.size(), 0);
    });
    for (auto* c : ctx) ZSTD_freeCCtx(c);
    if (failed) return Status(ErrorCode::kOutOfMemory, "zstd compression failed");

    const uint64_t table_end = plan.header_bytes + nblocks * kIndexEntryBytes + nchunks * kChunkEntryBytes;
    uint64_t file_bytes = table_end + kChecksumBytes;
    uint64_t payload_bytes = 0;
    for (auto& ch : chunks) {
        file_bytes += ch.stored.size();
        payload_bytes += ch.raw_size;
    }
    std::vector<uint8_t> out;
    try {
        out.assign(file_bytes, 0);
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "cannot allocate the output file");
    }
    uint8_t* h = out.data();
    std::memcpy(h, kMagic, 8);
    bool any_exact = false;
    for (auto& b : blocks) any_exact |= b.exact;
    put_u16(h + hdr::kMajor, any_exact ? kMajorVersion : kOldestMajorVersion);
    put_u16(h + hdr::kMinor, plan.minor);
    put_u32(h + hdr::kHeaderSize, plan.header_bytes);
    put_u32(h + hdr::kDimX, plan.grid.dims.x);
    put_u32(h + hdr::kDimY, plan.grid.dims.y);
    put_u32(h + hdr::kDimZ, plan.grid.dims.z);
    h[hdr::kVoxelType] = uint8_t(plan.type);
    h[hdr::kTransform] = uint8_t(plan.transform);
    h[hdr::kBlockLog2Off] = kBlockLog2;
    for (int i = 0; i < 3; ++i) put_f64(h + hdr::kSpacing + 8 * i, 0);  // filled by caller
    put_f32(h + hdr::kStepAverage, plan.step_avg);
    put_f32(h + hdr::kStepLevel2, plan.step_l2);
    put_f32(h + hdr::kStepLevel1, plan.step_l1);
    put_f32(h + hdr::kKeepPercent, plan.keep);
    uint64_t kept = 0;
    for (auto& b : blocks) kept += b.kept;
    stats.kept_details = kept;
    put_u64(h + hdr::kKeptDetails, kept);
    put_u32(h + hdr::kBlocksPerChunk, bpc);
    put_u32(h + hdr::kChunkCount, uint32_t(nchunks));
    put_u64(h + hdr::kPayloadBytes, payload_bytes);
    put_u64(h + hdr::kFileBytes, file_bytes);

    uint8_t* idx = h + plan.header_bytes;
    for (uint64_t b = 0; b < nblocks; ++b) {
        uint8_t* e = idx + b * kIndexEntryBytes;
        put_u32(e, rec_offset[b]);
        put_u32(e + 4, uint32_t(blocks[b].record.size()));
        put_f32(e + 8, blocks[b].min);
        put_f32(e + 12, blocks[b].max);
    }
    uint8_t* ct = idx + nblocks * kIndexEntryBytes;
    uint64_t at = table_end + kChecksumBytes;
    for (uint64_t ci = 0; ci < nchunks; ++ci) {
        uint8_t* e = ct + ci * kChunkEntryBytes;
        put_u64(e, at);
        put_u32(e + 8, uint32_t(chunks[ci].stored.size()));
        put_u32(e + 12, chunks[ci].raw_size);
        put_u64(e + 16, chunks[ci].hash);
        e[24] = uint8_t(chunks[ci].codec);
        std::memcpy(out.data() + at, chunks[ci].stored.data(), chunks[ci].stored.size());
        at += chunks[ci].stored.size();
    }
    return out;
}

template <class T>
Result<Encoded> encode_typed(const VolumeView& vol, const EncodeOptions& opt) {
    auto t0 = std::chrono::steady_clock::now();
    const T* src = static_cast<const T*>(vol.data);
    Plan plan{Grid(vol.dims), vol.type,
              opt.lossless ? Transform::kHaarLifting : Transform::kHaarAverage};
    plan.keep = opt.lossless ? 0.0f : float(opt.keep_percent);
    const Scene& scene = opt.scene;
    if (!scene.visible.empty()) {
        plan.minor = 2;
        plan.header_bytes = kHeaderBytesMinor2 + uint32_t(scene_section_bytes(scene.visible.size(), scene.description.size()));
    } else if (!is_default_placement(vol.origin, vol.direction)) {
        plan.minor = 1;
        plan.header_bytes = kHeaderBytesMinor1;
    }
    Encoded enc;
    EncodeStats& stats = enc.stats;
    std::vector<BlockOut> blocks;
    try {
        blocks = opt.lossless ? encode_lossless(src, plan, opt, stats) : encode_lossy(src, plan, opt, stats);
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "out of memory while transforming");
    }
    auto bytes = assemble(plan, opt, blocks, stats);
    if (!bytes.ok()) return bytes.status();
    enc.bytes = std::move(bytes).value();
    for (int i = 0; i < 3; ++i) put_f64(enc.bytes.data() + hdr::kSpacing + 8 * i, vol.spacing[i]);
    if (plan.minor >= 1) {
        for (int i = 0; i < 3; ++i) put_f64(enc.bytes.data() + hdr::kOrigin + 8 * i, vol.origin[i]);
        for (int i = 0; i < 9; ++i) put_f64(enc.bytes.data() + hdr::kDirection + 8 * i, vol.direction[i]);
    }
    if (plan.minor >= 2) {
        // Reserved words and padding stay zero from assemble().
        uint8_t* h = enc.bytes.data();
        put_u32(h + hdr::kSceneSize, plan.header_bytes - kHeaderBytesMinor2);
        uint8_t* p = h + hdr::kScene;
        put_u32(p, uint32_t(scene.visible.size()));
        p += 8;
        for (const ValueInterval& v : scene.visible) {
            put_f64(p, v.lo);
            put_f64(p + 8, v.hi);
            p += 16;
        }
        put_u32(p, uint32_t(scene.description.size()));
        if (!scene.description.empty()) std::memcpy(p + 4, scene.description.data(), scene.description.size());
    }
    // The header checksum covers the geometry too, so it is computed last.
    uint64_t table_end = plan.header_bytes + plan.grid.blocks() * kIndexEntryBytes +
                         uint64_t(get_u32(enc.bytes.data() + hdr::kChunkCount)) * kChunkEntryBytes;
    put_u64(enc.bytes.data() + table_end, XXH64(enc.bytes.data(), table_end, 0));

    uint64_t n = original_stats(src, vol.dims.count(), opt.threads, stats.error);
    double sum_sq = 0, max_err = 0;
    for (auto& b : blocks) {
        sum_sq += b.sum_sq_err;
        max_err = std::max(max_err, b.max_err);
        stats.exact_blocks += b.exact;
        stats.stored_blocks += b.stored;
        stats.hidden_blocks += b.hidden;
        stats.dropped_details += b.dropped;
    }
    finish_error_stats(stats.error, sum_sq, max_err, n);
    stats.original_bytes = vol.bytes();
    stats.file_bytes = enc.bytes.size();
    stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (opt.progress) opt.progress(1.0);
    return enc;
}

}  // namespace

Result<Encoded> encode(const VolumeView& vol, const EncodeOptions& opt) {
    if (!vol.data) return Status(ErrorCode::kInvalidArgument, "no voxel data");
    if (vol.dims.x < 1 || vol.dims.y < 1 || vol.dims.z < 1)
        return Status(ErrorCode::kInvalidArgument, "dimensions must be at least 1 on each axis");
    if (vol.dims.count() > opt.max_voxels)
        return Status(ErrorCode::kTooLarge, std::to_string(vol.dims.count()) + " voxels exceed the limit of " +
                                                std::to_string(opt.max_voxels));
    if (!opt.lossless && !(opt.keep_percent > 0 && opt.keep_percent <= 100))
        return Status(ErrorCode::kInvalidArgument, "keep percentage must be in (0, 100]");
    if (opt.zstd_level < 1 || opt.zstd_level > ZSTD_maxCLevel())
        return Status(ErrorCode::kInvalidArgument, "zstd level must be in 1.." + std::to_string(ZSTD_maxCLevel()));
    if (opt.blocks_per_chunk < 1 || opt.blocks_per_chunk > kMaxBlocksPerChunk)
        return Status(ErrorCode::kInvalidArgument, "blocks per chunk must be in 1.." + std::to_string(kMaxBlocksPerChunk));
    if (!(opt.step_ratio > 0 && opt.step_ratio <= 16))
        return Status(ErrorCode::kInvalidArgument, "step ratio must be in (0, 16]");
    if (!opt.scene.visible.empty()) {
        const Scene& sc = opt.scene;
        if (opt.lossless) return Status(ErrorCode::kInvalidArgument, "a scene drops details, so it needs a lossy encode");
        if (sc.visible.size() > kMaxSceneIntervals)
            return Status(ErrorCode::kInvalidArgument, "a scene has at most " + std::to_string(kMaxSceneIntervals) + " intervals");
        for (const ValueInterval& v : sc.visible)
            if (!(v.lo <= v.hi))  // NaN fails too
                return Status(ErrorCode::kInvalidArgument, "scene intervals must have lo <= hi and no NaN");
        if (sc.description.find('\0') != std::string::npos)
            return Status(ErrorCode::kInvalidArgument, "scene description must not contain NUL");
        if (scene_content_bytes(sc.visible.size(), sc.description.size()) > kMaxSceneBytes)
            return Status(ErrorCode::kInvalidArgument, "scene intervals and description exceed " +
                                                           std::to_string(kMaxSceneBytes) + " bytes");
    } else if (opt.spend_on_visible) {
        return Status(ErrorCode::kInvalidArgument, "spend_on_visible needs a scene");
    }
    for (double s : vol.spacing)
        if (!(s > 0) || !std::isfinite(s))
            return Status(ErrorCode::kInvalidArgument, "spacing must be finite and positive");
    for (double o : vol.origin)
        if (!std::isfinite(o)) return Status(ErrorCode::kInvalidArgument, "origin must be finite");
    if (!valid_direction(vol.direction))
        return Status(ErrorCode::kInvalidArgument, "direction must be finite and non-singular");
    switch (vol.type) {
        case VoxelType::kU8: return encode_typed<uint8_t>(vol, opt);
        case VoxelType::kI16: return encode_typed<int16_t>(vol, opt);
        case VoxelType::kU16: return encode_typed<uint16_t>(vol, opt);
        case VoxelType::kF32: return encode_typed<float>(vol, opt);
    }
    return Status(ErrorCode::kUnsupported, "unsupported voxel type");
}

ErrorStats compare_volumes(const VolumeView& original, const VolumeView& decoded) {
    ErrorStats e;
    uint64_t n = original.dims.count();
    if (!(original.dims == decoded.dims) || original.type != decoded.type || n == 0) return e;
    auto run = [&](auto tag) {
        using T = decltype(tag);
        const T* a = static_cast<const T*>(original.data);
        const T* b = static_cast<const T*>(decoded.data);
        const uint64_t finite = original_stats(a, n, 0, e);
        double sum_sq = 0, max_err = 0;
        for (uint64_t i = 0; i < n; ++i) {
            if constexpr (std::is_same_v<T, float>)
                if (!std::isfinite(a[i])) continue;  // non-finite voxels carry no error measure
            double d = double(b[i]) - double(a[i]);
            if (std::isnan(d)) d = INFINITY;         // a finite voxel lost
            sum_sq += d * d;
            max_err = std::max(max_err, std::fabs(d));
        }
        finish_error_stats(e, sum_sq, max_err, finite);
    };
    switch (original.type) {
        case VoxelType::kU8: run(uint8_t{}); break;
        case VoxelType::kI16: run(int16_t{}); break;
        case VoxelType::kU16: run(uint16_t{}); break;
        case VoxelType::kF32: run(float{}); break;
    }
    return e;
}

}  // namespace wvol
