// Decoding at a level: a whole block, one cell, or one value, from the random-access form
// (volume_impl.h) through cell_decode.h; and the levels of an exact block in a lossy file,
// which are means of its decoded voxels.
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "cell_decode.h"
#include "chunk_cache.h"
#include "parallel.h"
#include "volume_impl.h"

namespace wvol::detail {

// sum + v in binary64, with the NaN bits formats/wvol.md makes normative ("Exact blocks of
// a transform-1 file") written out rather than left to the order in which the compiler
// hands the operands to the FPU: the first NaN voxel, quieted, stays; inf - inf is
// 0xFFC00000.
template <class T>
double add_voxel(double sum, T v) {
    if constexpr (std::is_same_v<T, float>) {
        if (std::isnan(sum)) return sum;
        if (std::isnan(v)) return double(std::bit_cast<float>(std::bit_cast<uint32_t>(v) | 0x00400000u));
        if (std::isinf(sum) && std::isinf(v) && (sum > 0) != (v > 0))
            return double(std::bit_cast<float>(0xFFC00000u));
    }
    return sum + double(v);
}

// Exact blocks of a lossy file keep the lossy meaning of levels 1 and 2, the mean of the
// decoded voxels, rather than the lifting transform's nested floor means: `in` holds a
// cube of edge `n` voxels of which `inside` lie in the volume; out gets cubes of edge
// n >> level, each the mean of its 2^level-voxel sub-cube (NaN if one of them is NaN).
// Padding is read as the nearest in-volume voxel, the edge replication that gives coded
// blocks their averages: an exact block's padding decodes from details set to 0 instead.
template <class T>
void mean_down(const T* in, int n, const Dims& inside, int level, T* out) {
    const int f = 1 << level, m = n >> level;
    auto at = [](int i, uint32_t len) { return size_t(std::min(uint32_t(i), len - 1)); };
    for (int z = 0; z < m; ++z)
        for (int y = 0; y < m; ++y)
            for (int x = 0; x < m; ++x) {
                double sum = 0;
                for (int k = 0; k < f; ++k)
                    for (int j = 0; j < f; ++j)
                        for (int i = 0; i < f; ++i)
                            sum = add_voxel(sum, in[(at(z * f + k, inside.z) * n + at(y * f + j, inside.y)) * n +
                                                    at(x * f + i, inside.x)]);
                out[(size_t(z) * m + y) * m + x] = to_voxel<T>(float(sum / double(f * f * f)));
            }
}

inline bool exact_in_lossy(const VolumeImpl& vol, uint8_t code) {
    return !vol.lossless() && (code & kLiftingBlock);
}

// Block b (entries bd) at `level` into out (edge 16 >> level, x fastest), padding included.
template <class T>
void decode_block_data(const VolumeImpl& vol, const BlockData& bd, uint64_t b, int level, T* out) {
    if (level > 0 && exact_in_lossy(vol, bd.code)) {
        alignas(64) T full[kBlockVoxels];
        decode_block_data(vol, bd, b, 0, full);
        mean_down(full, int(kBlockEdge), vol.grid.extent(b), level, out);
        return;
    }
    with_level(level, [&](auto lv) {
        constexpr int L = decltype(lv)::value;
        constexpr size_t edge = size_t(kBlockEdge) >> L, cell_edge = size_t(kCellEdge) >> L;
        constexpr size_t sy = edge, sz = edge * edge;
        with_arith(vol, bd.code, [&](const auto& ar, auto vtag) {
            using V = decltype(vtag);
            for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
                const GridCoord k = cell_in_block(c);
                T* o = out + cell_edge * (k.x + sy * k.y + sz * k.z);
                decode_cell<L, T, V>(ar, bd.cells[c], bd.payload, o, sy, sz);
            }
        });
    });
}

template <class T>
void decode_block(const VolumeImpl& vol, uint64_t b, int level, T* out) {
    with_block(vol, b, [&](const BlockData& bd) { decode_block_data(vol, bd, b, level, out); });
}

// Cell (cx, cy, cz) of a block with entries bd at `level` into out (edge 4 >> level, x
// fastest), padding included.
template <class T>
void decode_cell_data(const VolumeImpl& vol, const BlockData& bd, uint32_t cx, uint32_t cy, uint32_t cz, int level,
                      T* out) {
    if (level > 0 && exact_in_lossy(vol, bd.code)) {
        T full[64];
        decode_cell_data(vol, bd, cx, cy, cz, 0, full);
        mean_down(full, int(kCellEdge), vol.grid.cell_extent(cx, cy, cz), level, out);
        return;
    }
    with_level(level, [&](auto lv) {
        constexpr int L = decltype(lv)::value;
        constexpr size_t n = size_t(kCellEdge) >> L;
        with_arith(vol, bd.code, [&](const auto& ar, auto vtag) {
            decode_cell<L, T, decltype(vtag)>(ar, bd.cells[cell_index(cx, cy, cz)], bd.payload, out, n, n * n);
        });
    });
}

template <class T>
void decode_cell_at(const VolumeImpl& vol, uint32_t cx, uint32_t cy, uint32_t cz, int level, T* out) {
    with_block(vol, vol.grid.id(cx >> 2, cy >> 2, cz >> 2),
               [&](const BlockData& bd) { decode_cell_data(vol, bd, cx, cy, cz, level, out); });
}

// The value at (x, y, z) of `level` (level coordinates).
template <class T>
T voxel_typed(const VolumeImpl& vol, uint32_t x, uint32_t y, uint32_t z, int level) {
    // Back to voxel units of the cell: a level-l coordinate covers 2^l voxels.
    const int sh = 2 - level;  // log2 of a cell's edge at this level
    const uint32_t cx = x >> sh, cy = y >> sh, cz = z >> sh;
    const uint64_t b = vol.grid.id(cx >> 2, cy >> 2, cz >> 2);
    int g = 0, pos = 0;
    if (level == 0) {
        const int i = int(x & 3) | int(y & 3) << 2 | int(z & 3) << 4;
        g = kCell.group_of[i];
        pos = kCell.pos_of[i];
    } else if (level == 1) {
        g = int(x & 1) | int(y & 1) << 1 | int(z & 1) << 2;
    }
    return with_block(vol, b, [&](const BlockData& bd) -> T {
        const CellEntry& e = bd.cells[cell_index(cx, cy, cz)];
        const int code = bd.code;
        if (level > 0 && exact_in_lossy(vol, bd.code)) {
            T cell[64], means[8];
            decode_cell_data(vol, bd, cx, cy, cz, 0, cell);
            mean_down(cell, int(kCellEdge), vol.grid.cell_extent(cx, cy, cz), level, means);
            return means[level == 1 ? g : 0];
        }
        const int wl = code & kValueWidthMask;
        if (vol.lossless() || (code & kLiftingBlock))
            return voxel_in_cell<T>(LosslessArith{}, e, bd.payload, wl, level, g, pos);
        return voxel_in_cell<T>(LossyArith{vol.step_l2, vol.step_l1, vol.clamp_min, vol.clamp_max}, e, bd.payload,
                                wl, level, g, pos);
    });
}

// Decodes every block at level 0, in parallel, and calls fn(b, voxels, extent) with the
// extent of the block that lies inside the volume.
template <class T, class Fn>
void for_each_decoded_block(const VolumeImpl& vol, int threads, Fn&& fn) {
    parallel_for(vol.grid.count(), threads, 8, [&](uint64_t b, int) {
        alignas(64) T buf[kBlockVoxels];
        decode_block(vol, b, 0, buf);
        fn(b, static_cast<const T*>(buf), vol.grid.extent(b));
    });
}

// Min and max of the in-volume voxels of [x0, x1) x [y0, y1) x [z0, z1) of a block
// buffer; NaN is left out (both stay infinite when every voxel is NaN).
template <class T>
void block_range(const T* buf, uint32_t x0, uint32_t x1, uint32_t y0, uint32_t y1, uint32_t z0, uint32_t z1,
                 float& mn, float& mx) {
    mn = INFINITY;
    mx = -INFINITY;
    for (uint32_t z = z0; z < z1; ++z)
        for (uint32_t y = y0; y < y1; ++y)
            for (uint32_t x = x0; x < x1; ++x) {
                const float f = float(buf[256 * z + 16 * y + x]);
                if (f < mn) mn = f;
                if (f > mx) mx = f;
            }
}

}  // namespace wvol::detail
