// Encoder: the global threshold (threshold.h).
#include "threshold.h"

#include <algorithm>
#include <functional>

#include "parallel.h"

namespace wvol::detail {
namespace {

// Into scratch[0, kBuckets): the counts of digit d among the nonzero magnitudes whose
// higher digits are `prefix`.
void digit_histogram(const HugeBuffer<float>& coefs, uint64_t nblocks, int d, uint32_t prefix, int workers,
                     std::vector<uint64_t>& scratch) {
    const RadixDigit digit = kDigits[d];
    const int prefix_shift = kDigits[d - 1].shift;
    const uint32_t mask = (1u << digit.width) - 1;
    scratch.assign(size_t(workers) * kBuckets, 0);
    parallel_for(nblocks, workers, 16, [&](uint64_t b, int w) {
        uint64_t* h = scratch.data() + size_t(w) * kBuckets;
        for_each_weighted_bits(coefs.data() + b * kBlockVoxels, [&](uint32_t bits) {
            if (bits != 0 && (bits >> prefix_shift) == prefix) ++h[(bits >> digit.shift) & mask];
        });
    });
    sum_histograms(scratch);
}

// The threshold when few enough magnitudes share its first digit `first`: they are gathered
// in one pass and selected among, instead of two more passes over all. `above` magnitudes
// are known to be larger.
Threshold select_among(const HugeBuffer<float>& coefs, uint64_t nblocks, uint32_t first, uint64_t n_keep,
                       uint64_t above, int workers) {
    std::vector<std::vector<uint32_t>> found(static_cast<size_t>(workers));
    parallel_for(nblocks, workers, 16, [&](uint64_t b, int w) {
        auto& out = found[size_t(w)];
        for_each_weighted_bits(coefs.data() + b * kBlockVoxels, [&](uint32_t bits) {
            if (bits != 0 && (bits >> kDigits[0].shift) == first) out.push_back(bits);
        });
    });
    std::vector<uint32_t> cand = std::move(found[0]);
    for (size_t w = 1; w < found.size(); ++w) cand.insert(cand.end(), found[w].begin(), found[w].end());
    // The threshold is the rank-th largest candidate; the value, unlike the order of the
    // candidates, does not depend on the thread count.
    const uint64_t rank = n_keep - above;  // 1 .. cand.size()
    std::nth_element(cand.begin(), cand.begin() + long(rank - 1), cand.end(), std::greater<uint32_t>());
    Threshold t;
    t.bits = cand[rank - 1];
    above += uint64_t(std::count_if(cand.begin(), cand.end(), [&](uint32_t v) { return v > t.bits; }));
    t.ties_needed = n_keep - above;
    return t;
}

}  // namespace

void sum_histograms(std::vector<uint64_t>& scratch) {
    for (size_t w = kBuckets; w < scratch.size(); w += kBuckets)
        for (size_t i = 0; i < kBuckets; ++i) scratch[i] += scratch[w + i];
}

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
        if (d > 0) digit_histogram(coefs, nblocks, d, prefix, workers, scratch);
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
        if (d == 0 && h[bucket] <= std::max<uint64_t>(uint64_t(1) << 20, nblocks * kBlockVoxels / 8))
            return select_among(coefs, nblocks, prefix, n_keep, above, workers);
    }
    t.bits = prefix;
    t.ties_needed = n_keep - above;
    return t;
}

ThresholdStart threshold_from_first_digit(const uint64_t* h, uint64_t n_keep) {
    ThresholdStart s;
    if (n_keep == 0) {
        s.final = true;
        s.t.bits = 0x7F800000u;
        return s;
    }
    int64_t bucket = (int64_t(1) << kDigits[0].width) - 1;
    for (; bucket >= 0; --bucket) {
        if (s.above + h[bucket] >= n_keep) break;
        s.above += h[bucket];
    }
    if (bucket < 0) {
        s.final = true;  // fewer nonzero details than requested: keep them all
        s.t.bits = 0;
        return s;
    }
    s.first = uint32_t(bucket);
    return s;
}

Threshold threshold_from_low_bits(const ThresholdStart& start, const uint64_t* low, uint64_t n_keep) {
    if (start.final) return start.t;
    uint64_t above = start.above;
    int64_t v = int64_t(kLowBuckets) - 1;
    for (; v > 0; --v) {
        if (above + low[v] >= n_keep) break;
        above += low[v];
    }
    Threshold t;
    t.bits = start.first << kDigits[0].shift | uint32_t(v);
    t.ties_needed = n_keep - above;
    return t;
}

std::vector<uint64_t> kept_per_block(const HugeBuffer<float>& coefs, uint64_t nblocks, const Threshold& th,
                                     int threads, uint64_t* ties_before) {
    std::vector<uint64_t> above(nblocks), ties(nblocks);
    parallel_for(nblocks, threads, 16, [&](uint64_t b, int) {
        uint64_t a = 0, t = 0;
        for_each_weighted_bits(coefs.data() + b * kBlockVoxels, [&](uint32_t bits) {
            a += bits > th.bits && bits != 0;
            t += bits == th.bits;
        });
        above[b] = a;
        ties[b] = th.ties_needed ? t : 0;
    });
    const uint64_t before = ties_before ? *ties_before : 0;
    uint64_t ties_left = th.ties_needed > before ? th.ties_needed - before : 0, seen = 0;
    for (uint64_t b = 0; b < nblocks; ++b) {
        const uint64_t t = std::min(ties_left, ties[b]);
        ties_left -= t;
        above[b] += t;
        seen += ties[b];
    }
    if (ties_before) *ties_before += seen;
    return above;
}

std::vector<uint64_t> tie_bases(const HugeBuffer<float>& coefs, uint64_t nblocks, const Threshold& th,
                                int threads) {
    std::vector<uint64_t> base(nblocks + 1, 0);
    if (!th.ties_needed) return base;
    parallel_for(nblocks, threads, 16, [&](uint64_t b, int) {
        uint64_t n = 0;
        for_each_weighted_bits(coefs.data() + b * kBlockVoxels, [&](uint32_t bits) { n += bits == th.bits; });
        base[b + 1] = n;
    });
    for (uint64_t b = 0; b < nblocks; ++b) base[b + 1] += base[b];
    return base;
}

}  // namespace wvol::detail
