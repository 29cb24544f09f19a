// The ray-order reference (internal to wvol_render): each ray on its own, every sample
// through the source's voxel access. It takes the object-order renderer's samples.
#pragma once

#include <cstdint>

#include "frame.h"
#include "wvol/render.h"

namespace wvol::render::detail {

// The tile whose top-left pixel is (tx0, ty0) into `img`; samples and terminated rays
// counted in `st`.
void render_ray_order(const Frame& f, uint32_t tx0, uint32_t ty0, Image& img, RenderStats& st);

}  // namespace wvol::render::detail
