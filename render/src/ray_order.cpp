#include "ray_order.h"

#include <algorithm>

#include "clones.h"
#include "sampling.h"

namespace wvol::render::detail {

WVOL_HOT_CLONES void render_ray_order(const Frame& f, uint32_t tx0, uint32_t ty0, Image& img,
                                      RenderStats& st) {
    const Source& s = f.src;
    const uint32_t T = f.opt.tile;
    const uint32_t tw = std::min(T, f.opt.width - tx0), th = std::min(T, f.opt.height - ty0);
    const int dx = int(s.grid.dims.x) - 1, dy = int(s.grid.dims.y) - 1, dz = int(s.grid.dims.z) - 1;
    auto fetch = [&](int x, int y, int z) {
        return s.voxel(uint32_t(std::clamp(x, 0, dx)), uint32_t(std::clamp(y, 0, dy)),
                       uint32_t(std::clamp(z, 0, dz)));
    };
    const float ert = float(f.opt.ert_threshold);
    for (uint32_t y = 0; y < th; ++y)
        for (uint32_t x = 0; x < tw; ++x) {
            const Ray ray = f.ray(tx0 + x, ty0 + y);
            Pixel px{0, 0, 0, 0};
            // Walk the blocks the ray crosses in order, with the same boxes as the object-order
            // renderer, so both take exactly the same samples.
            int64_t k0, k1;
            const V3 vlo{0, 0, 0};
            if (f.span(ray, vlo, f.lim, k0, k1)) {
                bool stop = false;
                for (int64_t k = k0; k < k1 && !stop; ++k) {
                    const V3 p = f.at(ray, k);
                    if (!Frame::inside(p, vlo, f.lim)) continue;
                    ++st.samples;
                    st.samples_shaded +=
                        composite(f.lut, f.shading, fetch, p.x, p.y, p.z, f.inv_sp, ray.view, px);
                    if (px[3] >= ert) {
                        ++st.rays_terminated;
                        stop = true;
                    }
                }
            }
            float* o = &img.rgba[(size_t(ty0 + y) * img.width + tx0 + x) * 4];
            o[0] = px[0];
            o[1] = px[1];
            o[2] = px[2];
            o[3] = px[3];
        }
}

}  // namespace wvol::render::detail
