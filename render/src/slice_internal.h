// Shared by the slice and histogram sources (internal to wvol_render): the two ways a
// slice is made, and the small helpers they share.
#pragma once

#include <algorithm>
#include <cstdint>
#include <thread>
#include <vector>

#include "wvol/slice.h"
#include "wvol/wvol.h"

namespace wvol::render::detail {

// An exact index plane (g.resampled false), the voxels reordered into display order.
Result<SliceImage> exact_slice(const CompressedVolume& v, const SliceGeometry& g, uint32_t index,
                               int threads);

// A resampled plane (g.resampled true), trilinear in index space.
Result<SliceImage> resampled_slice(const CompressedVolume& v, const SliceGeometry& g, uint32_t index,
                                   int threads);

// out[i] = value first + i * stride of the array `in` of the volume's type, as a float
// (every voxel type fits one exactly), for i in [0, n).
void gather_floats(VoxelType type, const void* in, int64_t first, int64_t stride, size_t n, float* out);
inline void to_floats(VoxelType type, const void* in, size_t n, float* out) { gather_floats(type, in, 0, 1, n, out); }

// Calls f(begin, end) on up to `threads` contiguous parts of [0, n), one thread each; the
// calling thread takes the first part. Small n stays on the calling thread, since a
// thread's start costs more than a few thousand pixels.
template <class F>
void parallel_ranges(uint64_t n, int threads, uint64_t min_part, F&& f) {
    const uint64_t parts = std::clamp<uint64_t>(min_part ? n / min_part : n, 1, uint64_t(std::max(threads, 1)));
    if (parts == 1) {
        f(uint64_t(0), n);
        return;
    }
    std::vector<std::thread> pool;
    for (uint64_t p = 1; p < parts; ++p) pool.emplace_back([&f, n, parts, p] { f(n * p / parts, n * (p + 1) / parts); });
    f(uint64_t(0), n / parts);
    for (std::thread& t : pool) t.join();
}

}  // namespace wvol::render::detail
