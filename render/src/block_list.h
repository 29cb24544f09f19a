// A tile's unit blocks in visibility order (internal to wvol_render): the min-max octree
// walked nearest child first, culled by the transfer function and the tile's frustum,
// then sorted by distance from the eye.
#pragma once

#include <cstdint>

#include "frame.h"
#include "minmax_octree.h"
#include "worker.h"

namespace wvol::render::detail {

// A tile's pixels: [x0, x0 + w) x [y0, y0 + h).
struct TileRect {
    uint32_t x0, y0, w, h;
};

// w.list: the blocks whose box may show in the tile, front to back (nearest child first
// at each node: the split planes separate the children, so this orders any two of them
// correctly for any eye). Subtrees the TF hides count in w.stats.blocks_skipped_tf.
void list_blocks(const Frame& f, const MinMaxOctree& tree, Worker& w, TileRect t);

// The octree's order is a valid visibility order, but it finishes a subtree before the
// next: blocks behind the first ones come before blocks beside them, so the front of a
// tile is complete (and the quadtree opaque) later than it could be. Equal cubes of a
// grid sorted by their centres' distance from the eye (depth along the view for
// orthographic) are also in visibility order, and in the order the rays meet them.
void sort_front_to_back(const Frame& f, Worker& w);

}  // namespace wvol::render::detail
