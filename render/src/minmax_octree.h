// The min-max octree over the unit blocks (internal to wvol_render): the value range a
// block's samples can interpolate, and an octree of those ranges that the transfer
// function culls a subtree with at once.
#pragma once

#include <cstdint>
#include <vector>

#include "source.h"

namespace wvol::render::detail {

// Node ranges cover what the samples inside a block can interpolate: the joined ranges of
// its cells (LodPlan's jmin/jmax: a cell's own and its upper neighbours', so a sample near
// the +x face counts the next block's first voxels), so skipping a node never drops a
// visible sample.
class MinMaxOctree {
public:
    struct Node {
        uint32_t x0, y0, z0, size;  // in blocks; leaves have size 1
        float mn, mx;
        int32_t child[8];  // -1: none
    };
    std::vector<Node> nodes;        // nodes[0] is the root (none for an empty grid)
    std::vector<float> smin, smax;  // per block: the sample range

    // From the joined ranges (LodPlan's: 64 per block, index 64 b + c, or with range_shift
    // 0 one per block).
    void build(const BlockGrid& g, int range_shift, const std::vector<float>& jmin, const std::vector<float>& jmax);

private:
    void sample_ranges(const BlockGrid& g, int range_shift, const std::vector<float>& jmin,
                       const std::vector<float>& jmax);
    int32_t make(const BlockGrid& g, uint32_t x0, uint32_t y0, uint32_t z0, uint32_t size);
};

}  // namespace wvol::render::detail
