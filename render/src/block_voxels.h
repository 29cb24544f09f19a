// A block's voxels as the bricks read them (internal to wvol_render): decoded cell by
// cell into the worker's cache at level 0, or expanded from the averages of the block and
// its neighbours at level 1 or 2.
#pragma once

#include <cstdint>

#include "frame.h"
#include "lod.h"
#include "worker.h"

namespace wvol::render::detail {

// Block b's 16^3 voxels in w.voxels, with at least the cells in `need` decoded (constant
// blocks are filled, not decoded; a coarse block is expanded whole).
const float* block_voxels(const Frame& f, const LodPlan& lod, Worker& w, uint64_t b, uint64_t need);

}  // namespace wvol::render::detail
