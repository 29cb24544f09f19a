// Encoder: the one global threshold of a lossy encode (formats/wvol.md, "Threshold"): the
// n_keep-th largest L2-weighted detail magnitude, exact to the coefficient, with ties at
// it taken in block order.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "buffer.h"
#include "layout.h"

namespace wvol::detail {

inline uint32_t float_bits(float f) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    return u;
}

constexpr float kWeightL1 = 2.8284271247461903f;  // sqrt(8): a level-1 detail spans 8 voxels
constexpr float kWeightL2 = 8.0f;                 // sqrt(64): a level-2 detail spans 64

// Coefficient i (1..63) of a cell, weighted by the L2 norm of its basis function.
inline float weighted(const float* cell, int i) {
    return std::fabs(cell[i]) * (i < 8 ? kWeightL2 : kWeightL1);
}

// Calls fn(bits) with the float bits of each detail's weighted magnitude in a block's
// coefficients (64 cells of 64, kernels.h's order); nonnegative, so the bits order as the
// values do.
template <class Fn>
inline void for_each_weighted_bits(const float* block, Fn&& fn) {
    for (uint32_t c = 0; c < kCellsPerBlock; ++c)
        for (int i = 1; i < kCoefsPerCell; ++i) fn(float_bits(weighted(block + c * kCoefsPerCell, i)));
}

struct Threshold {
    uint32_t bits = 0;         // float bits of the threshold magnitude
    uint64_t ties_needed = 0;  // coefficients with exactly `bits` to keep
};

// The threshold is found by a radix select whose first digit (bits 30..20) is histogrammed
// during the transform pass; then, when few magnitudes share the threshold's first digit
// (the usual case), by selecting among them, else by two more digits (bits 19..10 and
// 9..0). The tables are 16 KB a worker: the 512 KB ones of a 16-bit digit dominated small
// encodes.
struct RadixDigit {
    int shift, width;
};
constexpr RadixDigit kDigits[3] = {{20, 11}, {10, 10}, {0, 10}};
constexpr size_t kBuckets = size_t(1) << 11;  // the widest digit

// Sums the per-worker histograms of `scratch` (workers * kBuckets counts) into its first.
void sum_histograms(std::vector<uint64_t>& scratch);

// The threshold keeping n_keep of the details in `coefs` (kBlockVoxels per block).
// `scratch` holds, in its first kBuckets counts, the histogram of the first digit of every
// nonzero weighted magnitude; it is reused for the other digits.
Threshold select_threshold(const HugeBuffer<float>& coefs, uint64_t nblocks, uint64_t n_keep,
                           std::vector<uint64_t>& scratch, int threads);

// The same threshold when the coefficients cannot be held at once (a streaming encode):
// from the first digit's histogram over all of them (`first_digit`, kBuckets counts),
// either final, or the first digit it lies in and the magnitudes known to be above it,
// for a second look at the remaining 20 bits (kLowBuckets counts of that digit's
// magnitudes, threshold_from_low_bits).
struct ThresholdStart {
    bool final = false;
    Threshold t;          // when final
    uint32_t first = 0;   // else: its first digit
    uint64_t above = 0;   // and the magnitudes above that digit
};
constexpr size_t kLowBuckets = size_t(1) << kDigits[0].shift;
ThresholdStart threshold_from_first_digit(const uint64_t* first_digit, uint64_t n_keep);
Threshold threshold_from_low_bits(const ThresholdStart& start, const uint64_t* low, uint64_t n_keep);

// Details the threshold keeps in each block, ties handed out in block order as the
// quantizer hands them out; with `ties_before`, after that many ties of blocks before these
// (a streaming encode's earlier layers), and advanced by these blocks' ties.
std::vector<uint64_t> kept_per_block(const HugeBuffer<float>& coefs, uint64_t nblocks, const Threshold& th,
                                     int threads, uint64_t* ties_before = nullptr);

// Zeroes the details of a block's coefficients (64 cells of 64), keeping the averages.
inline void clear_details(float* block) {
    for (uint32_t c = 0; c < kCellsPerBlock; ++c)
        std::fill(block + c * kCoefsPerCell + 1, block + (c + 1) * kCoefsPerCell, 0.0f);
}

// Per block, the ties at the threshold in the blocks before it (nblocks + 1 entries; all 0
// when no tie is needed): the quantizer keeps a tie while its running index is below
// th.ties_needed.
std::vector<uint64_t> tie_bases(const HugeBuffer<float>& coefs, uint64_t nblocks, const Threshold& th,
                                int threads);

}  // namespace wvol::detail
