#include "wvol/eval/quality.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "wvol/block_grid.h"

namespace wvol::eval {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

int nonfinite_class(double v) {
    return std::isnan(v) ? 1 : v > 0 ? 2 : 3;
}

// Sums in long double: 2^34 voxels of squared int16 errors stay exact enough for a report.
struct Sums {
    long double value = 0, error = 0, squared_error = 0;
    double min = kInf, max = -kInf, max_error = 0;
};

struct BlockErrors {
    explicit BlockErrors(const BlockGrid& g)
        : max(g.count(), 0), squared(g.count(), 0), count(g.count(), 0) {}
    std::vector<double> max, squared;
    std::vector<uint32_t> count;
};

// Pass 1: range, mean and errors, over the volume and per block; counts non-finite voxels.
template <class T>
Sums first_pass(const T* a, const T* b, const BlockGrid& grid, Quality& q, BlockErrors& blocks) {
    Sums s;
    const Dims& d = grid.dims;
    uint64_t i = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x, ++i) {
                const double o = double(a[i]), r = double(b[i]);
                if (!std::isfinite(o)) {
                    ++q.nonfinite_original;
                    if (!std::isfinite(r) && nonfinite_class(o) == nonfinite_class(r)) ++q.nonfinite_kept;
                    continue;
                }
                ++q.finite_voxels;
                s.value += o;
                s.min = std::min(s.min, o);
                s.max = std::max(s.max, o);
                double e = r - o;
                if (!std::isfinite(r)) {
                    ++q.finite_became_nonfinite;
                    e = kInf;
                }
                const double ae = std::fabs(e);
                s.error += e;
                s.squared_error += (long double)(e)*e;
                s.max_error = std::max(s.max_error, ae);
                const uint64_t blk = grid.id(x / kBlockEdge, y / kBlockEdge, z / kBlockEdge);
                blocks.max[blk] = std::max(blocks.max[blk], ae);
                blocks.squared[blk] += e * e;
                ++blocks.count[blk];
            }
    return s;
}

// Pass 2: the variance about the mean (two-pass, no cancellation) and the histogram.
template <class T>
void second_pass(const T* a, const T* b, uint64_t total, Quality& q) {
    long double var = 0;
    const int bins = int(q.histogram.counts.size());
    for (uint64_t i = 0; i < total; ++i) {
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
    q.original_variance = double(var / (long double)q.finite_voxels);
}

void find_worst_block(const BlockGrid& grid, const BlockErrors& blocks, Quality& q) {
    uint64_t worst = 0;
    for (uint64_t k = 0; k < blocks.max.size(); ++k)
        if (blocks.max[k] > blocks.max[worst]) worst = k;
    const GridCoord c = grid.coords(worst);
    q.worst_block[0] = c.x;
    q.worst_block[1] = c.y;
    q.worst_block[2] = c.z;
    q.worst_block_max_error = blocks.max[worst];
    q.worst_block_rmse = blocks.count[worst] ? std::sqrt(blocks.squared[worst] / blocks.count[worst]) : 0;
}

template <class T>
Quality measure(const T* a, const T* b, const Dims& d, int bins) {
    Quality q;
    q.voxels = d.count();
    q.histogram.counts.assign(size_t(bins), 0);
    const BlockGrid grid(d);
    BlockErrors blocks(grid);
    const Sums s = first_pass(a, b, grid, q, blocks);
    const uint64_t n = q.finite_voxels;
    if (n == 0) {
        // Nothing finite to compare: no error, no signal.
        q.psnr_db = q.snr_db = kInf;
        return q;
    }
    q.original_min = s.min;
    q.original_max = s.max;
    q.original_mean = double(s.value / (long double)n);
    q.mean_error = double(s.error / (long double)n);
    q.mse = double(s.squared_error / (long double)n);
    q.rmse = std::sqrt(q.mse);
    q.max_abs_error = s.max_error;
    q.histogram.limit = std::isfinite(s.max_error) && s.max_error > 0 ? s.max_error : 1;
    second_pass(a, b, d.count(), q);
    q.psnr_db = psnr_db(s.max - s.min, q.mse);
    q.snr_db = snr_db(q.original_variance, q.mse);
    find_worst_block(grid, blocks, q);
    return q;
}

template <class T>
Quality measure_as(const VolumeView& original, const VolumeView& decoded, int bins) {
    return measure(static_cast<const T*>(original.data), static_cast<const T*>(decoded.data), original.dims,
                   bins);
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
            return measure_as<uint8_t>(original, decoded, histogram_bins);
        case VoxelType::kI16:
            return measure_as<int16_t>(original, decoded, histogram_bins);
        case VoxelType::kU16:
            return measure_as<uint16_t>(original, decoded, histogram_bins);
        case VoxelType::kF32:
            return measure_as<float>(original, decoded, histogram_bins);
    }
    return {};
}

}  // namespace wvol::eval
