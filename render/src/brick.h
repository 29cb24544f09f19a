// Bricks (internal to wvol_render): a block's voxels plus apron, assembled from the
// decoded cells of the block and its 26 neighbours, so that trilinear samples and
// central-difference gradients cross block faces without seams.
#pragma once

#include <cstdint>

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

}  // namespace wvol::render::detail
