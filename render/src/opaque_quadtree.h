// The per-tile image-space quadtree of opaque pixels (internal to wvol_render): early
// ray termination for whole blocks. A block whose footprint is opaque is skipped, and a
// tile whose root is opaque stops its block list.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace wvol::render::detail {

class OpaqueQuadtree {
public:
    explicit OpaqueQuadtree(uint32_t tile);
    void reset();
    uint32_t size() const { return n_; }
    bool opaque(uint32_t x, uint32_t y) const { return count_[0][size_t(y) * n_ + x] != 0; }
    bool root_opaque() const { return count_.back()[0] == (levels_ == 1 ? 1 : 4); }
    // Marks a pixel opaque; a node whose four children are all opaque is opaque in its parent.
    void set(uint32_t x, uint32_t y) {
        uint8_t& p = count_[0][size_t(y) * n_ + x];
        if (p) return;
        p = 1;
        uint32_t s = n_;
        for (int l = 1; l < levels_; ++l) {
            x /= 2;
            y /= 2;
            s /= 2;
            uint8_t& c = count_[size_t(l)][size_t(y) * s + x];
            if (++c < 4) return;
        }
    }
    // Whether every pixel of [x0, x1) x [y0, y1) is opaque, visiting only the nodes the
    // rectangle touches and stopping at full ones.
    bool rect_opaque(uint32_t x0, uint32_t y0, uint32_t x1, uint32_t y1) const {
        return node_covers(levels_ - 1, 0, 0, x0, y0, x1, y1);
    }

private:
    bool full(int l, uint32_t x, uint32_t y) const {
        const uint32_t s = n_ >> l;
        return count_[size_t(l)][size_t(y) * s + x] == (l == 0 ? 1 : 4);
    }
    bool node_covers(int l, uint32_t x, uint32_t y, uint32_t x0, uint32_t y0, uint32_t x1, uint32_t y1) const;

    uint32_t n_;
    int levels_;
    std::vector<std::vector<uint8_t>> count_;  // per level, finest first: opaque children (0..4)
};

}  // namespace wvol::render::detail
