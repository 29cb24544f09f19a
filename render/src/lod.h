// Levels of detail (internal to wvol_render; RenderOptions::lod): which level each block
// is rendered at this frame, under a time budget how far to coarsen, and the widened
// ranges culling needs while any block is coarse (level_grid.h joins the levels).
#pragma once

#include <cstdint>
#include <vector>

#include "frame.h"
#include "minmax_octree.h"
#include "source.h"

namespace wvol::render::detail {

// What a frame's level of detail gives the tiles: each block's level, its voxel footprint in
// pixels, and the ranges to cull with: per cell c (index 64 b + c) the joined range of the
// cells c .. c + 1 on each axis, what a sample in cell c can read.
// With range_shift 0 (a source without cell ranges) they are per block, index b: the joined
// range of blocks b .. b + 1 on each axis, which holds every cell's.
struct LodPlan {
    const uint8_t* level = nullptr;  // null: every block at level 0
    const float* voxel_px = nullptr;
    const float* jmin = nullptr;
    const float* jmax = nullptr;
    int range_shift = 6;
};

// The joined ranges of LodPlan from the source's ranges `cmin`, `cmax` (per cell, or per
// block with range_shift 0): each cell's or block's joined with its upper neighbours'
// (`below` 0) or with every neighbour's (`below` 1, the widened ranges).
void join_ranges(const BlockGrid& g, int range_shift, const std::vector<float>& cmin,
                 const std::vector<float>& cmax, int below, std::vector<float>& jmin, std::vector<float>& jmax);

// Kept by the VolumeRenderer between frames.
struct LodState {
    std::vector<uint8_t> level;   // per block, this frame's
    std::vector<float> voxel_px;  // per block, this frame's
    // LodPlan's joined ranges from per-cell ranges widened to the cells +-1 around (a coarse
    // sample blends those cells' averages), and the octree over them: built at the first
    // frame that uses levels.
    std::vector<float> jmin, jmax;
    int range_shift = 6;  // the source's
    MinMaxOctree tree;

    // Under a time budget: the factor on lod_error the last frames settled on, the factor
    // below which no block is coarse, and the one past which nothing more can coarsen.
    double bias = 1, min_bias = 1, max_bias = 1;
    double gain = 1;   // the exponent of the next step
    int last_dir = 0;  // +1 coarsened, -1 refined, at the last step
    double error_px = 1;  // this frame's pixel budget: lod_error * bias

    // Per block: the footprint in pixels of one voxel (its largest side) at the block's
    // nearest depth, and the level: given per block, forced, or under kLodAuto the
    // coarsest whose 2^l-voxel average stays within error_px. Blocks reaching to or behind
    // the eye stay at level 0. True when any block is coarse.
    bool plan(const Frame& f);
    // After a frame of `seconds` under options.budget_ms: the bias for the next one,
    // coarsening (the smallest on screen first) while frames run over the budget and
    // refining, down to lod_error itself, while they run well under it.
    void frame_took(const RenderOptions& options, double seconds);
    // The widened ranges and their octree, once.
    void build_ranges(const Source& s);
    LodPlan view() const { return {level.data(), voxel_px.data(), jmin.data(), jmax.data(), range_shift}; }
};

}  // namespace wvol::render::detail
