#include "block_list.h"

#include <algorithm>

namespace wvol::render::detail {
namespace {

// The tile's view volume against a node's box: the node's corners projected to the
// image must overlap the tile rectangle (conservative for boxes behind the eye).
bool overlaps_tile(const Frame& f, V3 lo, V3 hi, TileRect t) {
    float x0, y0, x1, y1;
    if (!f.project_box(lo, hi, x0, y0, x1, y1)) return true;
    return !(x1 < float(t.x0) || y1 < float(t.y0) || x0 > float(t.x0 + t.w) || y0 > float(t.y0 + t.h));
}

// Blocks of a node that the grid holds (nodes at the far edges overhang it).
uint64_t blocks_in(const BlockGrid& g, const MinMaxOctree::Node& n) {
    return uint64_t(std::min(n.x0 + n.size, g.nx) - n.x0) * (std::min(n.y0 + n.size, g.ny) - n.y0) *
           (std::min(n.z0 + n.size, g.nz) - n.z0);
}

// The child of n nearest the eye, as its index (bit a: the upper half on axis a): which
// side of each split plane the eye is on (orthographic: the view direction).
int near_child(const Frame& f, const MinMaxOctree::Node& n, V3 eye_v, V3 back) {
    if (f.ortho) return (back.x < 0 ? 1 : 0) | (back.y < 0 ? 2 : 0) | (back.z < 0 ? 4 : 0);
    const float mx = float((n.x0 + n.size / 2) * kBlockEdge), my = float((n.y0 + n.size / 2) * kBlockEdge),
                mz = float((n.z0 + n.size / 2) * kBlockEdge);
    return (eye_v.x >= mx ? 1 : 0) | (eye_v.y >= my ? 2 : 0) | (eye_v.z >= mz ? 4 : 0);
}

}  // namespace

void list_blocks(const Frame& f, const MinMaxOctree& tree, Worker& w, TileRect t) {
    w.list.clear();
    if (tree.nodes.empty()) return;
    const BlockGrid& g = f.src.grid;
    const V3 eye_v{f.eye.x * f.inv_sp[0], f.eye.y * f.inv_sp[1], f.eye.z * f.inv_sp[2]};
    const V3 back{f.fwd.x * f.inv_sp[0], f.fwd.y * f.inv_sp[1], f.fwd.z * f.inv_sp[2]};
    int32_t stack[512];
    int sp = 0;
    stack[sp++] = 0;
    while (sp) {
        const MinMaxOctree::Node& n = tree.nodes[size_t(stack[--sp])];
        if (!f.lut.visible(n.mn, n.mx)) {
            w.stats.blocks_skipped_tf += blocks_in(g, n);
            continue;
        }
        const V3 lo{float(n.x0 * kBlockEdge), float(n.y0 * kBlockEdge), float(n.z0 * kBlockEdge)};
        const V3 hi{std::min(float((n.x0 + n.size) * kBlockEdge), f.lim.x),
                    std::min(float((n.y0 + n.size) * kBlockEdge), f.lim.y),
                    std::min(float((n.z0 + n.size) * kBlockEdge), f.lim.z)};
        if (!(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z)) continue;
        if (!overlaps_tile(f, lo, hi, t)) continue;
        if (n.size == 1) {
            w.list.push_back(int32_t(g.id(n.x0, n.y0, n.z0)));
            continue;
        }
        // Push far children first so the nearest pops first: order by the number of
        // axes on which a child differs from the near child.
        static constexpr int kByDistance[8] = {7, 6, 5, 3, 4, 2, 1, 0};
        const int near = near_child(f, n, eye_v, back);
        for (int i = 0; i < 8; ++i) {
            const int c = kByDistance[i] ^ near;
            if (n.child[c] >= 0) stack[sp++] = n.child[c];
        }
    }
}

void sort_front_to_back(const Frame& f, Worker& w) {
    const Source& s = f.src;
    w.keys.resize(w.list.size());
    for (size_t i = 0; i < w.list.size(); ++i) {
        const GridCoord b = s.grid.coords(uint64_t(w.list[i]));
        const V3 c{(float(b.x) + 0.5f) * kBlockEdge * float(s.spacing[0]),
                   (float(b.y) + 0.5f) * kBlockEdge * float(s.spacing[1]),
                   (float(b.z) + 0.5f) * kBlockEdge * float(s.spacing[2])};
        // In the volume frame, where the grid is axis-aligned and the rays are straight
        // lines along f.fwd: the order holds there whatever the direction matrix.
        const V3 rel = c - f.eye;
        w.keys[i] = {f.ortho ? dot(rel, f.fwd) : dot(rel, rel), w.list[i]};
    }
    std::sort(w.keys.begin(), w.keys.end(), [](const auto& a, const auto& b) {
        return a.first < b.first || (a.first == b.first && a.second < b.second);
    });
    for (size_t i = 0; i < w.list.size(); ++i) w.list[i] = w.keys[i].second;
}

}  // namespace wvol::render::detail
