// A level-0 block's samples (internal to wvol_render): the live rays through its brick,
// each sample one blend of the cached corner quads, classified, shaded and composited.
// Two kernels take the same samples with the same roundings: march() in object_order.cpp,
// one ray at a time, and march_avx2() (march_avx2.cpp), eight rays at a time.
#pragma once

#include <cstdint>
#include <cstring>

#include "brick.h"
#include "frame.h"
#include "worker.h"

namespace wvol::render::detail {

// march() of eight rays at a time, for a brick whose corner quads are filled cell by
// cell as in march(); for frames with Frame::simd (their sample indices fit in 31 bits).
void march_avx2(const Frame& f, Worker& w, uint64_t b, uint32_t line);

// trilinear_c() and gradient_c() from the cached corners: the same blend, four lanes at
// once, in lanes (dx, dy, dz, value).
WVOL_LOOP_STEP F4 blend_corners(const float* corners, int lx, int ly, int lz, float a, float b, float c) {
    constexpr size_t sy = size_t(kCornerSide) * 4, sz = size_t(kCornerSide) * kCornerSide * 4;
    const float* g = corners + size_t(lz) * sz + size_t(ly) * sy + size_t(lx) * 4;
    const auto ld = load4;
    const F4 x00 = lerp4(ld(g), ld(g + 4), a), x10 = lerp4(ld(g + sy), ld(g + sy + 4), a);
    const F4 x01 = lerp4(ld(g + sz), ld(g + sz + 4), a), x11 = lerp4(ld(g + sz + sy), ld(g + sz + sy + 4), a);
    const F4 y0 = lerp4(x00, x10, b), y1 = lerp4(x01, x11, b);
    return lerp4(y0, y1, c);
}

// Bit c of a block's 64-bit cell mask, for the cell (lx >> 2, ly >> 2, lz >> 2) of local
// voxel (lx, ly, lz).
WVOL_LOOP_STEP int cell_of_voxel(int lx, int ly, int lz) {
    return (lx >> 2) | (ly >> 2) << 2 | (lz >> 2) << 4;
}

}  // namespace wvol::render::detail
