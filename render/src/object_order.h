// The object-order renderer (internal to wvol_render; the paper's section 3): per tile, the
// unit blocks in its view volume front to back; per block, the live rays of its footprint
// march through its brick together, each sample one blend of cached corner quads; an
// image-space quadtree of opaque pixels rejects footprints and stops the list.
#pragma once

#include <cstdint>

#include "frame.h"
#include "lod.h"
#include "minmax_octree.h"
#include "worker.h"
#include "wvol/render.h"

namespace wvol::render::detail {

class ObjectOrder {
public:
    ObjectOrder(const Frame& f, const MinMaxOctree& tree, const LodPlan& lod)
        : f_(f), tree_(tree), lod_(lod) {}

    // The tile whose top-left pixel is (tx0, ty0) into `img`, with w's caches and stats.
    void render_tile(Worker& w, uint32_t tx0, uint32_t ty0, Image& img) const;

private:
    const Frame& f_;
    const MinMaxOctree& tree_;
    const LodPlan& lod_;
};

}  // namespace wvol::render::detail
