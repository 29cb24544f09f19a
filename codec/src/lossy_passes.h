// Encoder: the lossy path's passes (encode_lossy.cpp), which the entry (encode_targets.cpp)
// runs once at a keep, or several times to reach a quality or size target:
//   1. transform every block (averaging Haar) and histogram its weighted detail magnitudes;
//   2. choose the one global threshold (threshold.h), with a scene over the blocks it shows;
//   3. choose the quantization steps from the threshold;
//   4. quantize each block, decode it as the decoder will (for its min-max header, its error
//      and the limits every cell must meet) and write its record, or code it exactly
//      (exact_block.h) when that is smaller or the only way to meet the limits.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <vector>

#include "buffer.h"
#include "encoder.h"
#include "threshold.h"

namespace wvol::detail {

// What the transform pass leaves for the others.
struct Transformed {
    HugeBuffer<float> coefs;              // kBlockVoxels per block: 64 cells of 64 coefficients
    std::vector<float> maxabs;            // per block: largest |average|, |level-2|, |level-1| coefficient
    std::vector<uint8_t> exact;           // per block: to be coded exactly (2: a constant block)
    // First digits of the weighted magnitudes (threshold.h), summed into the first kBuckets;
    // with spend_on_visible, the same over the blocks a scene leaves visible.
    std::vector<uint64_t> hist;
    std::vector<uint64_t> hist_visible;
    uint32_t smallest_bits = UINT32_MAX;  // the smallest nonzero weighted magnitude's bits
};

// What every decoded cell must meet: voxels within max_error of the input. A cell that does
// not keeps all its details; a block whose cells still do not is coded exactly. Decoded
// values are clamped to [lo, hi] as the decoder will (the file's output range, major 3).
struct CellLimits {
    double max_error = INFINITY;
    float lo = -INFINITY, hi = INFINITY;
};

// Pass 1. `hidden` marks the blocks a scene hides (empty without one); with `spend` the
// visible blocks get their own histogram.
template <class T>
Transformed transform_blocks(const T* src, const BlockGrid& grid, const std::vector<uint8_t>& hidden,
                             bool spend, int threads);
// The same into `t`, whose coefficient buffer is reused when its size fits (a streaming
// encode's layers, which would otherwise fault in fresh pages for every layer and pass).
template <class T>
void transform_blocks(const T* src, const BlockGrid& grid, const std::vector<uint8_t>& hidden, bool spend,
                      int threads, Transformed& t);

// The limits every lossy encode meets, and the header fields they set in `plan`: the
// bound when asked and, in a file of major 3, the output clamped to the input's finite
// range (`range`, over `finite` voxels).
CellLimits cell_limits(const EncodeOptions& opt, const ErrorStats& range, uint64_t finite, Plan& plan);

// What the steps are chosen from besides the threshold, gathered over transformed blocks:
// the largest |average|, |level-2| and |level-1| coefficient, and the smallest nonzero
// weighted magnitude's bits.
struct StepInputs {
    float gmax[3] = {0, 0, 0};
    uint32_t smallest_bits = UINT32_MAX;
    void add(const Transformed& t, uint64_t nblocks);
};

// Pass 3: the quantization steps into `plan`, step_ratio x the threshold (stats.threshold
// set too).
void choose_steps(const StepInputs& in, const Threshold& th, bool is_float, double step_ratio, Plan& plan,
                  EncodeStats& stats);

// Pass 4 over the blocks of plan.grid transformed in `t`: each one's record into `out`.
// Block b's ties before it are tie_offset + tie_base[b] (threshold.h, tie_bases);
// `wanted`, when set, picks the blocks to code, and `done` is called after each block
// coded, with its worker. A streaming encode calls it on one layer of blocks at a time.
template <class T>
void code_blocks_at(const T* src, const Plan& plan, const Transformed& t, const Threshold& th,
                    const uint64_t* tie_base, uint64_t tie_offset, const std::vector<uint8_t>& hidden,
                    const CellLimits& limits, const EncodeOptions& opt, std::vector<BlockOut>& out,
                    const std::function<bool(uint64_t)>& wanted, const std::function<void(int)>& done);

// Passes 2 to 4 at one keep percentage, the steps step_ratio x the threshold: every block's
// record, min-max header and error. Progress goes from progress_from to progress_to. With
// sample_every > 1 only the blocks of the chunks chunk_sampled() names are coded (the others
// are left empty), for estimate_file_bytes with the same sampling.
template <class T>
std::vector<BlockOut> code_blocks(const T* src, Plan& plan, Transformed& t, std::vector<uint8_t>& hidden,
                                  bool spend, double keep, double step_ratio, const CellLimits& limits,
                                  const EncodeOptions& opt, EncodeStats& stats, double progress_from,
                                  double progress_to, uint32_t sample_every = 1);

}  // namespace wvol::detail
