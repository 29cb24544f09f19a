// Encoder: scene-aware encoding (wvol.h, EncodeOptions::scene; formats/wvol.md, "Scene").
// The codec knows nothing of transfer functions: a scene is the value intervals some of
// them can make visible, and a block is hidden when its neighbourhood meets none.
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>
#include <vector>

#include "block_gather.h"
#include "parallel.h"
#include "wvol/block_grid.h"
#include "wvol/wvol.h"

namespace wvol::detail {

// Whether [mn, mx] meets one of the closed intervals. An empty range (mn > mx: all NaN)
// meets none.
inline bool meets(float mn, float mx, const std::vector<ValueInterval>& visible) {
    for (const ValueInterval& v : visible)
        if (double(mn) <= v.hi && v.lo <= double(mx)) return true;
    return false;
}

// Per block, 1 when the scene hides it: the range [lo, hi] of the original voxels of its
// 27-neighbourhood (per block, NaN left out) meets no visible interval.
inline std::vector<uint8_t> hidden_from_ranges(const BlockGrid& grid, const std::vector<float>& lo,
                                               const std::vector<float>& hi,
                                               const std::vector<ValueInterval>& visible, int threads) {
    std::vector<uint8_t> hidden(grid.count());
    parallel_for(grid.count(), threads, 16, [&](uint64_t b, int) {
        const GridCoord k = grid.coords(b);
        float mn = std::numeric_limits<float>::infinity(), mx = -mn;
        for (uint32_t z = k.z ? k.z - 1 : 0; z <= std::min(k.z + 1, grid.nz - 1); ++z)
            for (uint32_t y = k.y ? k.y - 1 : 0; y <= std::min(k.y + 1, grid.ny - 1); ++y)
                for (uint32_t x = k.x ? k.x - 1 : 0; x <= std::min(k.x + 1, grid.nx - 1); ++x) {
                    const uint64_t n = grid.id(x, y, z);
                    mn = std::min(mn, lo[n]);
                    mx = std::max(mx, hi[n]);
                }
        hidden[b] = !meets(mn, mx, visible);
    });
    return hidden;
}

// The range of each block's original voxels (NaN left out; +inf, -inf when all are NaN)
// into lo[b] and hi[b].
template <class T>
void block_ranges(const T* src, const BlockGrid& grid, int threads, float* lo, float* hi) {
    parallel_for(grid.count(), threads, 4, [&](uint64_t b, int) {
        block_voxel_range(src, grid.dims, grid.origin(b), grid.extent(b), lo[b], hi[b]);
    });
}

template <class T>
std::vector<uint8_t> scene_hidden(const T* src, const BlockGrid& grid,
                                  const std::vector<ValueInterval>& visible, int threads) {
    std::vector<float> lo(grid.count()), hi(grid.count());
    block_ranges(src, grid, threads, lo.data(), hi.data());
    return hidden_from_ranges(grid, lo, hi, visible, threads);
}

// The scene options (kInvalidArgument): intervals and description within the section's
// limits, a lossy encode, and spend_on_visible only with a scene.
Status check_scene(const EncodeOptions& opt);

// The scene section, from hdr::kSceneSize to the end of a header of `header_bytes`; the
// reserved words and the padding are left as they are (zero).
void write_scene(const Scene& scene, uint32_t header_bytes, uint8_t* header);

}  // namespace wvol::detail
