// wvol cli: error metrics of a decoded volume against its original, for `wvol report`.
//
// Definitions (the same for every codec compared):
//   error    e = decoded - original, over the voxels whose original is finite
//   RMSE     sqrt(mean(e^2));  max error max|e|
//   PSNR     20 log10((max - min of original) / RMSE)
//   SNR      10 log10(variance of original / MSE)
// Zero error gives +inf for PSNR and SNR. A constant original (no range, no variance)
// with nonzero error gives -inf: the signal is zero, so any error swamps it. A finite
// original voxel that decodes to NaN or Inf makes RMSE and max error +inf. Non-finite
// original voxels are counted apart: kept (same class: NaN, +Inf or -Inf) or lost.
#pragma once

#include <cstdint>
#include <vector>

#include "wvol/types.h"

namespace wvol::cli {

struct ErrorHistogram {
    // Signed error in `bins` equal bins over [-limit, +limit]; limit = max error (or 1
    // when there is none), so the histogram shows the error's shape at any scale.
    double limit = 1;
    std::vector<uint64_t> counts;
};

struct Quality {
    uint64_t voxels = 0;
    uint64_t finite_voxels = 0;         // original voxels that are finite
    double original_min = 0, original_max = 0, original_mean = 0, original_variance = 0;
    double mse = 0, rmse = 0, max_abs_error = 0, mean_error = 0;
    double psnr_db = 0, snr_db = 0;
    uint64_t nonfinite_original = 0;    // NaN or Inf in the original
    uint64_t nonfinite_kept = 0;        // ... that decoded to the same class
    uint64_t finite_became_nonfinite = 0;
    ErrorHistogram histogram;
    // The 16^3 unit block (block coordinates) with the largest max error, and its errors.
    uint32_t worst_block[3] = {0, 0, 0};
    double worst_block_max_error = 0, worst_block_rmse = 0;
};

// `original` and `decoded` must have the same dims and type.
Quality measure_quality(const VolumeView& original, const VolumeView& decoded, int histogram_bins = 21);

// PSNR and SNR in dB from the moments, with the conventions above.
double psnr_db(double range, double mse);
double snr_db(double variance, double mse);

}  // namespace wvol::cli
