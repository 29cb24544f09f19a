// Encoder: the error of a decoded volume against its original (wvol.h, ErrorStats),
// for EncodeStats and compare_volumes.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "parallel.h"
#include "wvol/wvol.h"

namespace wvol::detail {

// Count, mean, squared deviations and range of values seen part by part, merged with
// Chan's parallel variance formula.
struct RunningStats {
    double count = 0, mean = 0, m2 = 0, mn = INFINITY, mx = -INFINITY;
    // A part of nb values: their mean mb, squared deviations m2b and range.
    void merge(double nb, double mb, double m2b, double lo, double hi) {
        const double delta = mb - mean, tot = count + nb;
        mean += delta * nb / tot;
        m2 += m2b + delta * delta * count * nb / tot;
        count = tot;
        mn = std::min(mn, lo);
        mx = std::max(mx, hi);
    }
    // The input's fields of e: range and variance (0 for no values).
    void into(ErrorStats& e) const {
        e.original_min = count > 0 ? mn : 0;
        e.original_max = count > 0 ? mx : 0;
        e.original_variance = count > 0 ? std::max(0.0, m2 / count) : 0;
    }
};

// The finite voxels of v[0, n) merged into acc.
template <class T>
void add_original_stats(const T* v, uint64_t n, int threads, RunningStats& acc) {
    const uint64_t kGrain = 1 << 20;
    uint64_t parts = (n + kGrain - 1) / kGrain;
    std::vector<double> sums(parts), sq(parts), mins(parts), maxs(parts), shifts(parts);
    std::vector<uint64_t> counts(parts);
    parallel_for(parts, threads, 1, [&](uint64_t p, int) {
        uint64_t begin = p * kGrain, end = std::min(n, begin + kGrain), count = 0;
        double shift = 0, s = 0, s2 = 0, mn = INFINITY, mx = -INFINITY;
        if constexpr (!std::is_same_v<T, float>) {
            // Integer sums, exact below 2^53 (|dx| < 2^16 over 2^20 voxels), which the double
            // sums of the float path are too: the same numbers, at vector speed.
            const int64_t base = int64_t(v[begin]);
            int64_t si = 0, s2i = 0;
            T lo = v[begin], hi = v[begin];
            for (uint64_t i = begin; i < end; ++i) {
                const int64_t dx = int64_t(v[i]) - base;
                si += dx;
                s2i += dx * dx;
                lo = std::min(lo, v[i]);
                hi = std::max(hi, v[i]);
            }
            count = end - begin, shift = double(base), s = double(si), s2 = double(s2i);
            mn = double(lo), mx = double(hi);
        }
        for (uint64_t i = std::is_same_v<T, float> ? begin : end; i < end; ++i) {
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
    for (uint64_t p = 0; p < parts; ++p) {
        if (!counts[p]) continue;
        const double nb = double(counts[p]);
        acc.merge(nb, shifts[p] + sums[p] / nb, sq[p] - sums[p] * sums[p] / nb, mins[p], maxs[p]);
    }
}

// Original-volume statistics for PSNR and SNR, over the finite voxels; returns their count.
template <class T>
uint64_t original_stats(const T* v, uint64_t n, int threads, ErrorStats& e) {
    RunningStats acc;
    add_original_stats(v, n, threads, acc);
    acc.into(e);
    return uint64_t(acc.count);
}

// The error measures from the summed squared error and the largest error over n voxels,
// and the original's range and variance already in `e`.
void finish_error_stats(ErrorStats& e, double sum_sq, double max_err, uint64_t n);

}  // namespace wvol::detail
