#include "minmax_octree.h"

#include <algorithm>
#include <cmath>

namespace wvol::render::detail {

void MinMaxOctree::build(const BlockGrid& g, int range_shift, const std::vector<float>& jmin,
                         const std::vector<float>& jmax) {
    sample_ranges(g, range_shift, jmin, jmax);
    uint32_t size = 1;
    while (size < std::max({g.nx, g.ny, g.nz})) size *= 2;
    nodes.clear();
    make(g, 0, 0, 0, size);
}

void MinMaxOctree::sample_ranges(const BlockGrid& g, int range_shift, const std::vector<float>& jmin,
                                 const std::vector<float>& jmax) {
    smin.assign(g.count(), INFINITY);
    smax.assign(g.count(), -INFINITY);
    const uint64_t per = uint64_t(1) << range_shift;
    for (uint64_t b = 0; b < g.count(); ++b)
        for (uint64_t c = 0; c < per; ++c) {
            smin[b] = std::min(smin[b], jmin[b * per + c]);
            smax[b] = std::max(smax[b], jmax[b * per + c]);
        }
}

int32_t MinMaxOctree::make(const BlockGrid& g, uint32_t x0, uint32_t y0, uint32_t z0, uint32_t size) {
    if (x0 >= g.nx || y0 >= g.ny || z0 >= g.nz) return -1;
    const int32_t me = int32_t(nodes.size());
    nodes.push_back({x0, y0, z0, size, INFINITY, -INFINITY, {-1, -1, -1, -1, -1, -1, -1, -1}});
    if (size == 1) {
        const uint64_t b = g.id(x0, y0, z0);
        nodes[me].mn = smin[b];
        nodes[me].mx = smax[b];
        return me;
    }
    const uint32_t h = size / 2;
    for (int c = 0; c < 8; ++c) {
        const int32_t k = make(g, x0 + h * (c & 1), y0 + h * ((c >> 1) & 1), z0 + h * (c >> 2), h);
        nodes[me].child[c] = k;
        if (k >= 0) {
            nodes[me].mn = std::min(nodes[me].mn, nodes[k].mn);
            nodes[me].mx = std::max(nodes[me].mx, nodes[k].mx);
        }
    }
    return me;
}

}  // namespace wvol::render::detail
