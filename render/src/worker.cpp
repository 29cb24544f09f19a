#include "worker.h"

#include <algorithm>
#include <cstring>

namespace wvol::render::detail {

Worker::Worker(uint64_t blocks, uint32_t tile)
    : cells_of(blocks, 0),
      cells_frame(blocks, 0),
      voxels(blocks, kCacheBlocks),
      averages(2 * blocks, uint32_t(std::min<uint64_t>(kCacheBlocks, blocks))),
      bricks(blocks, kCacheBricks),
      quad(tile) {
    // Cells never decoded are copied into bricks (and never sampled): keep them defined.
    std::memset(&voxels.line(0), 0, voxels.lines() * sizeof(BlockVoxels));
}

void Worker::begin_frame(uint32_t tile) {
    voxels.clear();
    averages.clear();
    bricks.clear();
    if (++frame == 0) {  // wrapped: no stale entry may read as current
        std::fill(cells_frame.begin(), cells_frame.end(), 0u);
        frame = 1;
    }
    if (quad.size() != tile) quad = OpaqueQuadtree(tile);
    stats = {};
}

}  // namespace wvol::render::detail
