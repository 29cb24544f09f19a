// Levels of detail (internal to wvol_render; RenderOptions::lod): which level each block
// is rendered at this frame, the widened ranges culling needs while any block is coarse,
// and the expansion of a coarse block's averages back to 16^3 voxels.
#pragma once

#include <cstdint>
#include <vector>

#include "frame.h"
#include "minmax_octree.h"
#include "source.h"

namespace wvol::render::detail {

// What a frame's level of detail gives the tiles: each block's level, its voxel footprint in
// pixels, and the cell ranges to cull with.
struct LodPlan {
    const uint8_t* level = nullptr;  // null: every block at level 0
    const float* voxel_px = nullptr;
    const float* cmin = nullptr;
    const float* cmax = nullptr;
};

// Kept by the VolumeRenderer between frames.
struct LodState {
    std::vector<uint8_t> level;   // per block, this frame's
    std::vector<float> voxel_px;  // per block, this frame's
    // Per cell the range of the cells +-1 around it (a coarse voxel blends those cells'
    // averages), and an octree over the blocks' whole 27-neighbourhoods: built at the
    // first frame that uses levels.
    std::vector<float> cmin, cmax;
    MinMaxOctree tree;

    // Per block: the footprint in pixels of one voxel (its largest side) at the block's
    // nearest depth, and the level: forced, or under kLodAuto the coarsest whose
    // 2^l-voxel average stays within the budget. Blocks reaching to or behind the eye stay
    // at level 0. True when any block is coarse.
    bool plan(const Frame& f);
    // The widened ranges and their octree, once.
    void build_ranges(const Source& s);
    LodPlan view() const { return {level.data(), voxel_px.data(), cmin.data(), cmax.data()}; }
};

// A level-l block's 16^3 voxels from its (n + 2)^3 averages, n = 16 >> l, padded by one
// average on each side (the neighbours' at the same level or, at the volume's edge, the
// edge's own): the trilinear blend at each voxel's place among the averages' centres, one
// axis at a time (x, then y, then z: lerp3's order).
void expand_block(const float* padded, int level, float* block_out);

}  // namespace wvol::render::detail
