// Level grids and the joins between levels (internal to wvol_render).
//
// Level l of a block is its grid of n^3 averages, n = 16 >> l, each over 2^l voxels a side,
// centred at block-local voxel coordinate (j + 0.5) 2^l - 0.5. F_l is the trilinear
// blend of all blocks' level-l averages: one continuous field per level (F_0: the voxels).
// A frame renders each block from the grid of its own level, so where two levels meet the
// fields differ. The renderer samples one field everywhere instead,
//
//     V = lerp(lerp(F_0, F_1, W_1), F_2, W_2),
//
// where W_m(p) is 1 within kPlateau[m] voxels of any block at level >= m and falls
// linearly to 0 over kRamp[m] voxels beyond. V is continuous (each W_m is a max of
// continuous ramps), equals F_l inside a block at level l (save near a coarser block), and
// the plateau covers the row of averages a coarse block's values read beyond each face, so
// that block sees its neighbours' values of V as pure averages (its gradients read one
// row more). Every block, tile, thread and
// rank evaluates the same V: the join has no crack, and the level change is spread over a
// few voxels of the finer block instead of a step at the face.
#pragma once

#include <cstdint>

#include "lod.h"
#include "source.h"
#include "worker.h"

namespace wvol::render::detail {

inline constexpr float kPlateau[3] = {0, 1.5f, 2.5f};  // voxels: past the nearest row read
inline constexpr float kRamp[3] = {0, 3, 6};            // voxels: 1.5 coarse voxels

// The levels of the 27 blocks around a block, index (oz + 1) * 9 + (oy + 1) * 3 + ox + 1;
// -1 beyond the volume.
struct Neighbourhood {
    int8_t level[27] = {};
    int own = 0, coarsest = 0;  // the block's level and the coarsest around it

    Neighbourhood(const Source& s, const LodPlan& lod, uint64_t b);
    // W_m at block-local voxel coordinates (x, y, z).
    float weight(int m, float x, float y, float z) const;
    // The cells with a voxel where W_m > 0.
    uint64_t cells_within(int m) const;
    // W_m at the count^3 points of integer block-local coordinates 0 .. count - 1 (16: the
    // voxels, 17: a brick's corners) into `w`; false (and `w` untouched) when all are 0.
    bool weights(int m, int count, float* w) const;
};

// Decode work: n cells at `level`, of 64, 8 or 1 coefficients each.
void count_decoded_cells(RenderStats& st, int level, uint64_t n);

// Block b's level-l averages padded by `pad` entries on each side (the neighbours' beyond
// its faces, the edge's own repeated past the volume), side n + 2 pad, x fastest. Decodes
// into w.averages what is missing; pad <= n. With `cells`, only the neighbours that coarse
// samples in those cells read are decoded (pad 2); the others' entries hold the block's
// own averages.
void gather_level_grid(const Source& s, Worker& w, uint64_t b, int level, int pad, float* out,
                       uint64_t cells = ~uint64_t(0));

// F_level at the block's 16^3 voxels, from the level's grid padded by one.
void expand_block(const float* padded1, int level, float* block_out);

// F_2 at the block's level-1 centres -2 .. 9 (the coarse brick's entries, 12^3), from the
// level-2 grid padded by two.
void level2_at_level1(const float* padded2, float* out12);

// The gradient field of level m (central differences of its grid, per voxel and doubled
// as a voxel brick's corners hold them) at the block's 17^3 voxel corners 0 .. 16, three
// planes of 17^3 (x, y, z).
void level_gradient_at_corners(const Source& s, Worker& w, uint64_t b, int level, float* out);

}  // namespace wvol::render::detail
