// wvol eval: the figures every codec is judged by (`wvol report`, the sweep, the stability
// suite): error, PSNR and SNR, error histogram, worst block, ratio and bits per voxel.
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
//
// These are the codec's ErrorStats (wvol/wvol.h), which Quality extends, measured as a
// reference rather than as a by-product. compare_volumes() and encode() sum the squared
// errors in double and merge the variance from parallel chunks (Chan's formula): cheap
// enough to run inside every encode. measure_quality() sums in long double and takes the
// variance in a second pass, so that a report on 2^34 voxels is exact to every digit it
// prints, and adds what ErrorStats lacks (mean error, histogram, worst block, non-finite
// counts). The two agree to about 1e-12 relative, not to the bit (cthead: variance
// 315208.66252239095 here, ...238961 by compare_volumes), and the reports print every bit,
// so the report keeps its own sums. Where a figure must equal the codec's (bench access
// matches zfp to the encoder's RMSE), use compare_volumes().
#pragma once

#include <cstdint>
#include <vector>

#include "wvol/types.h"
#include "wvol/wvol.h"

namespace wvol::eval {

struct ErrorHistogram {
    // Signed error in `bins` equal bins over [-limit, +limit]; limit = max error (or 1
    // when there is none), so the histogram shows the error's shape at any scale.
    double limit = 1;
    std::vector<uint64_t> counts;
};

// rmse, max_abs_error, psnr_db, snr_db and original_min/max/variance as in ErrorStats.
struct Quality : ErrorStats {
    uint64_t voxels = 0;
    uint64_t finite_voxels = 0;  // original voxels that are finite
    double original_mean = 0;
    double mse = 0, mean_error = 0;
    uint64_t nonfinite_original = 0;  // NaN or Inf in the original
    uint64_t nonfinite_kept = 0;      // ... that decoded to the same class
    uint64_t finite_became_nonfinite = 0;
    ErrorHistogram histogram;
    // The 16^3 unit block (block coordinates) with the largest max error, and its errors.
    uint32_t worst_block[3] = {0, 0, 0};
    double worst_block_max_error = 0, worst_block_rmse = 0;
};

// `original` and `decoded` must have the same dims and type (else all zero).
Quality measure_quality(const VolumeView& original, const VolumeView& decoded, int histogram_bins = 21);

// PSNR and SNR in dB from the moments, with the conventions above.
double psnr_db(double range, double mse);
double snr_db(double variance, double mse);

// Original bytes per compressed byte, and compressed bits per voxel (0 when there are no
// compressed bytes or no voxels). For a .wvol file, VolumeInfo::ratio() and
// bits_per_voxel() are these of its header's sizes.
inline double compression_ratio(double original_bytes, double compressed_bytes) {
    return compressed_bytes > 0 ? original_bytes / compressed_bytes : 0;
}
inline double bits_per_voxel(double compressed_bytes, uint64_t voxels) {
    return voxels ? 8.0 * compressed_bytes / double(voxels) : 0;
}

}  // namespace wvol::eval
