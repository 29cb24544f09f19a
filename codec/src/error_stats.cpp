// Encoder: the error of a decoded volume against its original (error_stats.h).
#include "error_stats.h"

#include <limits>

#include "dispatch.h"

namespace wvol {
namespace detail {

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

}  // namespace detail

ErrorStats compare_volumes(const VolumeView& original, const VolumeView& decoded) {
    ErrorStats e;
    uint64_t n = original.dims.count();
    if (!(original.dims == decoded.dims) || original.type != decoded.type || n == 0) return e;
    if (!voxel_size(original.type)) return e;  // not a voxel type: nothing to compare
    detail::by_type(original.type, [&](auto tag) {
        using T = decltype(tag);
        const T* a = static_cast<const T*>(original.data);
        const T* b = static_cast<const T*>(decoded.data);
        const uint64_t finite = detail::original_stats(a, n, 0, e);
        double sum_sq = 0, max_err = 0;
        for (uint64_t i = 0; i < n; ++i) {
            if constexpr (std::is_same_v<T, float>)
                if (!std::isfinite(a[i])) continue;  // non-finite voxels carry no error measure
            double d = double(b[i]) - double(a[i]);
            if (std::isnan(d)) d = INFINITY;  // a finite voxel lost
            sum_sq += d * d;
            max_err = std::max(max_err, std::fabs(d));
        }
        detail::finish_error_stats(e, sum_sq, max_err, finite);
    });
    return e;
}

}  // namespace wvol
