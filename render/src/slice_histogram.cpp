// An approximate histogram from the headers and the cell averages (wvol/slice.h says how
// approximate): a 64th of the coefficients of a full decode, and no voxel reconstructed.
#include <algorithm>
#include <cmath>
#include <string>

#include "slice_internal.h"

namespace wvol::render {
namespace {

// The lowest finite block_min and highest finite block_max; lo > hi when there is none.
void header_range(const CompressedVolume& v, double& lo, double& hi) {
    const Dims g = v.info().block_grid;
    lo = INFINITY;
    hi = -INFINITY;
    for (uint32_t z = 0; z < g.z; ++z)
        for (uint32_t y = 0; y < g.y; ++y)
            for (uint32_t x = 0; x < g.x; ++x) {
                const double a = v.block_min(x, y, z), b = v.block_max(x, y, z);
                if (std::isfinite(a)) lo = std::min(lo, a);
                if (std::isfinite(b)) hi = std::max(hi, b);
            }
}

// Voxels of the 4-voxel span starting at 4 * c inside an axis of n voxels.
uint64_t inside(uint32_t c, uint32_t n) { return std::min<uint64_t>(4, uint64_t(n) - 4 * uint64_t(c)); }

// Adds the cells of cell layers [z0, z1), each weighted by its voxels inside the volume.
Status count_layers(const CompressedVolume& v, uint32_t z0, uint32_t z1, int threads, Histogram& h) {
    const Dims c = v.dims_at_level(2), d = v.info().dims;
    const uint64_t n = uint64_t(c.x) * c.y * (z1 - z0);
    std::vector<uint8_t> raw(n * voxel_size(v.info().type));
    WVOL_RETURN_IF_ERROR(v.region(Box{0, 0, z0, c.x, c.y, z1}, raw.data(), raw.size(), 2, threads));
    std::vector<float> avg(n);
    detail::to_floats(v.info().type, raw.data(), n, avg.data());
    uint64_t i = 0;
    for (uint32_t z = z0; z < z1; ++z)
        for (uint32_t y = 0; y < c.y; ++y) {
            const uint64_t wyz = inside(y, d.y) * inside(z, d.z);
            for (uint32_t x = 0; x < c.x; ++x, ++i) {
                const int64_t b = histogram_bin(h, avg[i]);
                if (b >= 0) h.counts[size_t(b)] += wyz * inside(x, d.x);
            }
        }
    return Status::Ok();
}

}  // namespace

int64_t histogram_bin(const Histogram& h, double value) {
    if (std::isnan(value)) return -1;
    const int64_t last = int64_t(h.counts.size()) - 1;
    if (!(value > h.lo) || !(h.hi > h.lo)) return 0;
    if (value >= h.hi) return last;
    return std::min(last, int64_t((value - h.lo) / (h.hi - h.lo) * double(h.counts.size())));
}

Result<Histogram> histogram(const CompressedVolume& v, uint32_t bins, int threads) {
    if (bins == 0 || bins > (1u << 20))
        return Status(ErrorCode::kInvalidArgument, "histogram bins must be 1.." + std::to_string(1u << 20));
    Histogram h;
    header_range(v, h.lo, h.hi);
    if (h.lo > h.hi) h.lo = h.hi = 0;
    h.counts.assign(bins, 0);
    // One block layer (4 cell layers) at a time bounds memory by a layer's cells.
    const uint32_t layers = v.dims_at_level(2).z;
    for (uint32_t z = 0; z < layers; z += 4)
        WVOL_RETURN_IF_ERROR(count_layers(v, z, std::min(z + 4, layers), std::max(threads, 1), h));
    return h;
}

}  // namespace wvol::render
