// slice(): checks the request and hands it to the exact or the resampled path.
#include <cstring>
#include <string>

#include "slice_internal.h"

namespace wvol::render {
namespace detail {

void gather_floats(VoxelType type, const void* in, int64_t first, int64_t stride, size_t n, float* out) {
    auto convert = [&](auto tag) {
        using T = decltype(tag);
        const auto* p = static_cast<const uint8_t*>(in) + first * int64_t(sizeof(T));
        const int64_t step = stride * int64_t(sizeof(T));
        for (size_t i = 0; i < n; ++i) {
            T x;
            std::memcpy(&x, p + int64_t(i) * step, sizeof(T));  // `in` need not be aligned for T
            out[i] = float(x);
        }
    };
    switch (type) {
        case VoxelType::kU8: convert(uint8_t{}); break;
        case VoxelType::kI16: convert(int16_t{}); break;
        case VoxelType::kU16: convert(uint16_t{}); break;
        case VoxelType::kF32: convert(float{}); break;
    }
}

}  // namespace detail

Result<SliceImage> slice(const CompressedVolume& v, SliceAxis axis, uint32_t index, int threads) {
    Result<SliceGeometry> g = slice_geometry(v.info(), axis);
    if (!g.ok()) return g.status();
    if (index >= g->count)
        return Status(ErrorCode::kInvalidArgument, std::string("slice ") + std::to_string(index) + " of " +
                                                       slice_axis_name(axis) + " is outside 0.." +
                                                       std::to_string(int64_t(g->count) - 1));
    threads = std::max(threads, 1);
    return g->resampled ? detail::resampled_slice(v, *g, index, threads)
                        : detail::exact_slice(v, *g, index, threads);
}

}  // namespace wvol::render
