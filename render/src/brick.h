// Bricks (internal to wvol_render): a block's voxels plus apron, assembled from the
// decoded cells of the block and its 26 neighbours, so that trilinear samples and
// central-difference gradients cross block faces without seams.
#pragma once

#include <cstdint>

#include "clones.h"
#include "frame.h"
#include "lod.h"
#include "worker.h"

namespace wvol::render::detail {

// The line of w.bricks holding block b's brick, assembled from decoded cells on first
// use: the cells in `visible` and their neighbours (a gradient reads one voxel beyond the
// cell's corners), in this block and the 26 around it. Cells nobody samples stay
// undecoded. Its tag's `shows` says which of the visible cells' samples can show, from
// the decoded voxels.
uint32_t make_brick(const Frame& f, const LodPlan& lod, Worker& w, uint64_t b, uint64_t visible);

// Central differences at the 5^3 corners the samples of cell c use (block voxels
// 4c .. 4c + 4), the same differences gradient_c() takes. Out of line: inlined into the
// sample loops it costs them registers, and it runs once per cell, not per sample.
void fill_cell_corners(const float* brick, float* corners, int c);

// Where block b (at level 0) is near coarser blocks: the corners of every cell in `shows`
// filled, their gradients pulled towards the coarser levels' gradient fields by W_m as
// the voxels are (level_grid.h), so the shading turns with the surface across the join.
// Those cells' corners_ready are set.
void join_corner_gradients(const Frame& f, const LodPlan& lod, Worker& w, uint64_t b, uint32_t line);

// A block at level 1 or 2: the entries side^3 of its level's grid (its averages and two
// rows of its neighbours' beyond each face, level_grid.h's V) in the line's voxels; no
// corners (a coarse sample blends its eight entries and their differences: few samples
// land in a coarse block, fewer than it has corners). `shows` is `visible`.
inline constexpr int coarse_side(int level) { return int(kBlockEdge >> level) + 4; }
uint32_t make_coarse_brick(const Frame& f, const LodPlan& lod, Worker& w, uint64_t b, uint64_t visible);

}  // namespace wvol::render::detail
