// The report's error maths against values computed by hand.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "wvol/eval/quality.h"
#include "test_util.h"

namespace wvol::test {
namespace {


TEST_CASE("quality: PSNR, SNR, RMSE and max error of a 2x2x1 volume, by hand") {
    // Original 0, 10, 20, 30: range 30, mean 15, variance (225+25+25+225)/4 = 125.
    // Errors +1, -1, +2, 0: MSE (1+1+4+0)/4 = 1.5, RMSE 1.2247, max 2, mean error 0.5.
    std::vector<int16_t> a{0, 10, 20, 30}, b{1, 9, 22, 30};
    auto q = eval::measure_quality(view_of(a, VoxelType::kI16, {2, 2, 1}), view_of(b, VoxelType::kI16, {2, 2, 1}));
    CHECK(q.voxels == 4);
    CHECK(q.original_min == 0);
    CHECK(q.original_max == 30);
    CHECK(q.original_mean == doctest::Approx(15));
    CHECK(q.original_variance == doctest::Approx(125));
    CHECK(q.mse == doctest::Approx(1.5));
    CHECK(q.rmse == doctest::Approx(std::sqrt(1.5)));
    CHECK(q.max_abs_error == 2);
    CHECK(q.mean_error == doctest::Approx(0.5));
    // 20 log10(30 / sqrt(1.5)) = 27.7815 dB; 10 log10(125 / 1.5) = 19.2082 dB.
    CHECK(q.psnr_db == doctest::Approx(27.78151).epsilon(1e-6));
    CHECK(q.snr_db == doctest::Approx(19.20819).epsilon(1e-6));
    // Histogram over [-2, 2] in 4 bins: -1 -> bin 1, +1 -> bin 3, +2 -> bin 3, 0 -> bin 2.
    auto q4 = eval::measure_quality(view_of(a, VoxelType::kI16, {2, 2, 1}), view_of(b, VoxelType::kI16, {2, 2, 1}), 4);
    CHECK(q4.histogram.limit == 2);
    CHECK(q4.histogram.counts == std::vector<uint64_t>{0, 1, 1, 2});
    CHECK(q.worst_block_max_error == 2);
}

TEST_CASE("quality: zero error is +inf dB, not a division error") {
    std::vector<uint8_t> a{3, 1, 4, 1, 5, 9, 2, 6};
    auto q = eval::measure_quality(view_of(a, VoxelType::kU8, {2, 2, 2}), view_of(a, VoxelType::kU8, {2, 2, 2}));
    CHECK(q.rmse == 0);
    CHECK(q.max_abs_error == 0);
    CHECK(q.psnr_db == std::numeric_limits<double>::infinity());
    CHECK(q.snr_db == std::numeric_limits<double>::infinity());
}

TEST_CASE("quality: a constant original gives a defined result") {
    std::vector<uint16_t> a(27, 500), exact(27, 500), off(27, 500);
    off[13] = 503;  // one voxel off by 3: MSE 9/27
    const Dims d{3, 3, 3};
    auto q0 = eval::measure_quality(view_of(a, VoxelType::kU16, d), view_of(exact, VoxelType::kU16, d));
    CHECK(q0.psnr_db == std::numeric_limits<double>::infinity());
    CHECK(q0.snr_db == std::numeric_limits<double>::infinity());
    auto q1 = eval::measure_quality(view_of(a, VoxelType::kU16, d), view_of(off, VoxelType::kU16, d));
    CHECK(q1.original_variance == 0);
    CHECK(q1.mse == doctest::Approx(9.0 / 27));
    CHECK(q1.max_abs_error == 3);
    // No signal and some error: the ratio is 0, i.e. -inf dB, never NaN.
    CHECK(q1.psnr_db == -std::numeric_limits<double>::infinity());
    CHECK(q1.snr_db == -std::numeric_limits<double>::infinity());
}

TEST_CASE("quality: non-finite voxels are counted apart, and a finite voxel turned NaN is infinite error") {
    const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
    std::vector<float> a{1, 2, nan, inf, -inf, 4, 5, 6}, b{1, 2, nan, inf, 7, 4, 5, 6};
    const Dims d{2, 2, 2};
    auto q = eval::measure_quality(view_of(a, VoxelType::kF32, d), view_of(b, VoxelType::kF32, d));
    CHECK(q.nonfinite_original == 3);
    CHECK(q.nonfinite_kept == 2);  // -inf became 7
    CHECK(q.finite_voxels == 5);
    CHECK(q.rmse == 0);            // over the finite voxels
    CHECK(q.original_max == 6);
    b[0] = nan;
    auto q2 = eval::measure_quality(view_of(a, VoxelType::kF32, d), view_of(b, VoxelType::kF32, d));
    CHECK(q2.finite_became_nonfinite == 1);
    CHECK(q2.max_abs_error == std::numeric_limits<double>::infinity());
    CHECK(q2.psnr_db == -std::numeric_limits<double>::infinity());
}

TEST_CASE("quality: the worst block is found by position") {
    // 40 x 20 x 20: blocks 3 x 2 x 2. Put the only error in block (2, 1, 0).
    const Dims d{40, 20, 20};
    std::vector<int16_t> a(d.count(), 100), b(d.count(), 100);
    b[(uint64_t(3) * 20 + 17) * 40 + 35] = 90;
    auto q = eval::measure_quality(view_of(a, VoxelType::kI16, d), view_of(b, VoxelType::kI16, d));
    CHECK(q.worst_block[0] == 2);
    CHECK(q.worst_block[1] == 1);
    CHECK(q.worst_block[2] == 0);
    CHECK(q.worst_block_max_error == 10);
    // The edge block holds 8 x 4 x 16 voxels: RMSE sqrt(100 / 512).
    CHECK(q.worst_block_rmse == doctest::Approx(std::sqrt(100.0 / 512)));
}

}  // namespace
}  // namespace wvol::test
