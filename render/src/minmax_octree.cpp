#include "minmax_octree.h"

#include <algorithm>
#include <cmath>

namespace wvol::render::detail {

void MinMaxOctree::build(const Source& s, uint32_t below) {
    sample_ranges(s, below);
    const BlockGrid& g = s.grid;
    uint32_t size = 1;
    while (size < std::max({g.nx, g.ny, g.nz})) size *= 2;
    nodes.clear();
    make(g, 0, 0, 0, size);
}

void MinMaxOctree::sample_ranges(const Source& s, uint32_t below) {
    const BlockGrid& g = s.grid;
    smin.resize(s.blocks());
    smax.resize(s.blocks());
    for (uint32_t z = 0; z < g.nz; ++z)
        for (uint32_t y = 0; y < g.ny; ++y)
            for (uint32_t x = 0; x < g.nx; ++x) {
                float mn = INFINITY, mx = -INFINITY;
                for (uint32_t dz = 0; dz < 2 + below; ++dz)
                    for (uint32_t dy = 0; dy < 2 + below; ++dy)
                        for (uint32_t dx = 0; dx < 2 + below; ++dx) {
                            // Unsigned wrap-around sends x - 1 at x = 0 beyond nx.
                            const uint32_t xx = x + dx - below, yy = y + dy - below, zz = z + dz - below;
                            if (xx >= g.nx || yy >= g.ny || zz >= g.nz) continue;
                            const uint64_t b = g.id(xx, yy, zz);
                            if (s.bmin[b] < mn) mn = s.bmin[b];
                            if (s.bmax[b] > mx) mx = s.bmax[b];
                        }
                smin[g.id(x, y, z)] = mn;
                smax[g.id(x, y, z)] = mx;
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
