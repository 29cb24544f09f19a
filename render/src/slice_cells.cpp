// PlaneCells: each cell a resampled slice reads, decoded once.
#include "slice_cells.h"

#include <bit>
#include <string>

#include "slice_internal.h"

namespace wvol::render::detail {

PlaneCells::PlaneCells(const CellBox& box)
    : box_(box), bits_((uint64_t(box.n[0]) * box.n[1] * box.n[2] + 63) / 64) {}

Status PlaneCells::decode(const CompressedVolume& v, uint64_t max_cells, int threads) {
    before_.resize(bits_.size());
    cells_ = 0;
    for (size_t w = 0; w < bits_.size(); ++w) {
        before_[w] = cells_;
        cells_ += uint64_t(std::popcount(bits_[w].load(std::memory_order_relaxed)));
    }
    if (cells_ > max_cells)
        return {ErrorCode::kTooLarge, "the slice reads " + std::to_string(cells_) + " cells, above the limit of " +
                                          std::to_string(max_cells)};
    values_.resize(64 * cells_);
    // Parts of a few thousand words: a cell costs about a microsecond to decode.
    parallel_ranges(bits_.size(), threads, 256,
                    [&](uint64_t w0, uint64_t w1) { decode_words(v, w0, w1); });
    return Status::Ok();
}

// Decodes the marked cells of words [w0, w1) into their slots.
void PlaneCells::decode_words(const CompressedVolume& v, uint64_t w0, uint64_t w1) {
    const VoxelType type = v.info().type;
    uint8_t raw[64 * 4];
    for (uint64_t w = w0; w < w1; ++w) {
        uint64_t bits = bits_[w].load(std::memory_order_relaxed);
        float* out = values_.data() + 64 * before_[w];
        for (; bits; bits &= bits - 1, out += 64) {
            const uint64_t i = 64 * w + uint64_t(std::countr_zero(bits));
            const uint64_t row = i / box_.n[0];
            const uint32_t cx = box_.lo[0] + uint32_t(i % box_.n[0]);
            const uint32_t cy = box_.lo[1] + uint32_t(row % box_.n[1]);
            const uint32_t cz = box_.lo[2] + uint32_t(row / box_.n[1]);
            v.cell(cx, cy, cz, raw);
            to_floats(type, raw, 64, out);
        }
    }
}

}  // namespace wvol::render::detail
