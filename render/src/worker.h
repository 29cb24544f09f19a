// Per-thread state of the object-order renderer (internal to wvol_render). It lives as
// long as its VolumeRenderer, so the caches' memory is allocated and faulted in once, not
// every frame; what they hold is dropped at the start of each frame.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "fifo_cache.h"
#include "frame.h"
#include "opaque_quadtree.h"
#include "wvol/block_grid.h"
#include "wvol/render.h"

namespace wvol::render::detail {

// A block's 16^3 voxels, x fastest.
struct BlockVoxels {
    float v[kBlockVoxels];
};

// A block's averages at level 1 (8^3) or 2 (4^3), x fastest.
struct BlockAverages {
    float v[512];
};

// A brick is a block's voxels plus an apron (1 below, 2 above) from its neighbours, so
// that samples and gradients near its faces read no other block.
inline constexpr int kApronLo = 1, kApronHi = 2;
inline constexpr int kBrick = int(kBlockEdge) + kApronLo + kApronHi;  // 19 voxels per axis
inline constexpr size_t kBrickFloats = size_t(kBrick) * kBrick * kBrick;
// The corners the samples use: block voxels 0..16 on each axis.
inline constexpr int kCornerSide = int(kBlockEdge) + 1;
inline constexpr size_t kCornerFloats = size_t(kCornerSide) * kCornerSide * kCornerSide * 4;

struct Brick {
    float voxels[(kBrickFloats + 3) / 4 * 4];  // 19^3, x fastest; padded so corners stay 16-byte aligned
    // Per corner (dx, dy, dz, value), dx.. the central differences: filled cell by cell at
    // a cell's first sample, so a sample's value and gradient are one blend of 8 vector
    // loads instead of 40 voxel reads.
    float corners[kCornerFloats];
};
static_assert(sizeof(Brick) % 16 == 0, "every line's corners 16-byte aligned");
struct BrickTag {
    uint64_t corners_ready = 0;  // bit c: cell c's corners are in
    uint64_t shows = 0;          // bit c: cell c's samples may show
};

// A thread's caches hold blocks across tiles. A tile needs far fewer blocks than they
// hold, so within a tile every cell is decoded at most once.
inline constexpr uint32_t kCacheBlocks = 1024;  // 16 MiB of voxels per thread
// Assembled bricks are kept too: most blocks are listed by several tiles.
inline constexpr uint32_t kCacheBricks = 512;  // 54 MB of bricks and their corners per thread

struct Worker {
    Worker(uint64_t blocks, uint32_t tile);
    // Forgets what the caches hold (the transfer function may have changed) and the stats.
    void begin_frame(uint32_t tile);

    // Per block: its visible_cells(), valid while cells_frame[b] == frame.
    std::vector<uint64_t> cells_of;
    std::vector<uint32_t> cells_frame;
    uint32_t frame = 0;
    FifoCache<BlockVoxels, uint64_t> voxels;      // by block; tag bit c: cell c is decoded
    // By key 2 b + level - 1; tag bit c: cell c's averages are in. A coarse block blends
    // its neighbours' averages at its faces.
    FifoCache<BlockAverages, uint64_t> averages;
    FifoCache<Brick, BrickTag> bricks;            // by block
    std::vector<int32_t> list;                    // the tile's blocks, front to back
    std::vector<std::pair<float, int32_t>> keys;  // sort_front_to_back's
    struct LiveRay {
        uint32_t pixel;
        int64_t k0, k1;
    };
    std::vector<LiveRay> live;  // the current block's rays still to composite
    std::vector<Ray> rays;
    std::vector<Pixel> pixels;
    std::vector<uint8_t> done;  // ray terminated
    OpaqueQuadtree quad;
    RenderStats stats;
};

}  // namespace wvol::render::detail
