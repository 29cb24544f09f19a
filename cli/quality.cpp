#include "quality.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace wvol::cli {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

int nonfinite_class(double v) { return std::isnan(v) ? 1 : v > 0 ? 2 : 3; }

template <class T>
Quality measure(const T* a, const T* b, const Dims& d, int bins) {
    Quality q;
    q.voxels = d.count();
    const uint32_t nbx = (d.x + 15) / 16, nby = (d.y + 15) / 16, nbz = (d.z + 15) / 16;
    std::vector<double> block_max(uint64_t(nbx) * nby * nbz, 0), block_sq(block_max.size(), 0);
    std::vector<uint32_t> block_n(block_max.size(), 0);

    // Pass 1: range, mean, errors. Sums in long double: 2^34 voxels of squared int16
    // errors stay exact enough for a report.
    long double sum = 0, sum_e = 0, sum_e2 = 0;
    double mn = kInf, mx = -kInf, max_err = 0;
    uint64_t i = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y) {
            const uint64_t brow = (uint64_t(z / 16) * nby + y / 16) * nbx;
            for (uint32_t x = 0; x < d.x; ++x, ++i) {
                const double o = double(a[i]), r = double(b[i]);
                if (!std::isfinite(o)) {
                    ++q.nonfinite_original;
                    if (!std::isfinite(r) && nonfinite_class(o) == nonfinite_class(r)) ++q.nonfinite_kept;
                    continue;
                }
                ++q.finite_voxels;
                sum += o;
                mn = std::min(mn, o);
                mx = std::max(mx, o);
                double e = r - o;
                if (!std::isfinite(r)) {
                    ++q.finite_became_nonfinite;
                    e = kInf;
                }
                const double ae = std::fabs(e);
                sum_e += e;
                sum_e2 += (long double)(e) * e;
                max_err = std::max(max_err, ae);
                const uint64_t blk = brow + x / 16;
                block_max[blk] = std::max(block_max[blk], ae);
                block_sq[blk] += e * e;
                ++block_n[blk];
            }
        }
    const uint64_t n = q.finite_voxels;
    if (n == 0) {
        // Nothing finite to compare: no error, no signal.
        q.psnr_db = q.snr_db = kInf;
        q.histogram.counts.assign(size_t(bins), 0);
        return q;
    }
    q.original_min = mn;
    q.original_max = mx;
    q.original_mean = double(sum / (long double)n);
    q.mean_error = double(sum_e / (long double)n);
    q.mse = double(sum_e2 / (long double)n);
    q.rmse = std::sqrt(q.mse);
    q.max_abs_error = max_err;

    // Pass 2: variance about the mean (two-pass, no cancellation), histogram.
    long double var = 0;
    q.histogram.limit = std::isfinite(max_err) && max_err > 0 ? max_err : 1;
    q.histogram.counts.assign(size_t(bins), 0);
    const uint64_t total = d.count();
    for (i = 0; i < total; ++i) {
        const double o = double(a[i]);
        if (!std::isfinite(o)) continue;
        const double dev = o - q.original_mean;
        var += (long double)dev * dev;
        double e = double(b[i]) - o;
        if (!std::isfinite(e)) e = std::isnan(e) ? kInf : e;  // counted in the outer bins
        double t = (e / q.histogram.limit + 1) * 0.5 * bins;  // [0, bins]
        int bin = std::isfinite(t) ? int(std::clamp(t, 0.0, double(bins - 1))) : (e > 0 ? bins - 1 : 0);
        ++q.histogram.counts[size_t(bin)];
    }
    q.original_variance = double(var / (long double)n);
    q.psnr_db = psnr_db(mx - mn, q.mse);
    q.snr_db = snr_db(q.original_variance, q.mse);

    uint64_t worst = 0;
    for (uint64_t k = 0; k < block_max.size(); ++k)
        if (block_max[k] > block_max[worst]) worst = k;
    q.worst_block[0] = uint32_t(worst % nbx);
    q.worst_block[1] = uint32_t(worst / nbx % nby);
    q.worst_block[2] = uint32_t(worst / (uint64_t(nbx) * nby));
    q.worst_block_max_error = block_max[worst];
    q.worst_block_rmse = block_n[worst] ? std::sqrt(block_sq[worst] / block_n[worst]) : 0;
    return q;
}

}  // namespace

double psnr_db(double range, double mse) {
    if (mse == 0) return kInf;
    if (!std::isfinite(mse)) return -kInf;
    return range > 0 ? 20 * std::log10(range / std::sqrt(mse)) : -kInf;
}

double snr_db(double variance, double mse) {
    if (mse == 0) return kInf;
    if (!std::isfinite(mse)) return -kInf;
    return variance > 0 ? 10 * std::log10(variance / mse) : -kInf;
}

Quality measure_quality(const VolumeView& original, const VolumeView& decoded, int histogram_bins) {
    histogram_bins = std::max(histogram_bins, 1);
    if (!(original.dims == decoded.dims) || original.type != decoded.type) return {};
    switch (original.type) {
        case VoxelType::kU8:
            return measure(static_cast<const uint8_t*>(original.data), static_cast<const uint8_t*>(decoded.data),
                           original.dims, histogram_bins);
        case VoxelType::kI16:
            return measure(static_cast<const int16_t*>(original.data), static_cast<const int16_t*>(decoded.data),
                           original.dims, histogram_bins);
        case VoxelType::kU16:
            return measure(static_cast<const uint16_t*>(original.data), static_cast<const uint16_t*>(decoded.data),
                           original.dims, histogram_bins);
        case VoxelType::kF32:
            return measure(static_cast<const float*>(original.data), static_cast<const float*>(decoded.data),
                           original.dims, histogram_bins);
    }
    return {};
}

}  // namespace wvol::cli
