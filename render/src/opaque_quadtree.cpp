#include "opaque_quadtree.h"

#include <algorithm>

namespace wvol::render::detail {

OpaqueQuadtree::OpaqueQuadtree(uint32_t tile) : n_(tile) {
    levels_ = 0;
    for (uint32_t s = tile; s >= 1; s /= 2) {
        count_.emplace_back(size_t(s) * s, uint8_t(0));
        ++levels_;
        if (s == 1) break;
    }
}

void OpaqueQuadtree::reset() {
    for (auto& c : count_) std::fill(c.begin(), c.end(), uint8_t(0));
}

bool OpaqueQuadtree::node_covers(int l, uint32_t x, uint32_t y, uint32_t x0, uint32_t y0, uint32_t x1,
                                 uint32_t y1) const {
    const uint32_t e = 1u << l, nx0 = x * e, ny0 = y * e;
    if (nx0 >= x1 || ny0 >= y1 || nx0 + e <= x0 || ny0 + e <= y0) return true;  // outside the rect
    if (full(l, x, y)) return true;
    if (l == 0) return false;
    for (uint32_t c = 0; c < 4; ++c)
        if (!node_covers(l - 1, 2 * x + (c & 1), 2 * y + (c >> 1), x0, y0, x1, y1)) return false;
    return true;
}

}  // namespace wvol::render::detail
