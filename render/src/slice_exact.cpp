// Exact slices: the direction is a signed permutation, so a slice is one index plane. It
// is decoded as one box one voxel thick (region() then decodes only the 4^3 cells the
// plane crosses) and flipped and transposed into display order.
#include <cmath>

#include "slice_internal.h"

namespace wvol::render::detail {
namespace {

// The index axis a display direction runs along (its one nonzero component).
int index_axis(const double dir[3]) { return dir[0] != 0 ? 0 : dir[1] != 0 ? 1 : 2; }

}  // namespace

Result<SliceImage> exact_slice(const CompressedVolume& v, const SliceGeometry& g, uint32_t index, int threads) {
    const VolumeInfo& info = v.info();
    const uint32_t dims[3] = {info.dims.x, info.dims.y, info.dims.z};
    const int cr = index_axis(g.index_right), cd = index_axis(g.index_down), cn = index_axis(g.index_normal);
    const uint32_t plane = uint32_t(g.index_corner[cn] + double(index) * g.index_normal[cn]);
    uint32_t lo[3] = {0, 0, 0}, hi[3] = {dims[0], dims[1], dims[2]};
    lo[cn] = plane;
    hi[cn] = plane + 1;
    const Box box{lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]};
    const uint64_t n = uint64_t(g.width) * g.height;
    std::vector<uint8_t> raw(n * voxel_size(info.type));
    WVOL_RETURN_IF_ERROR(v.region(box, raw.data(), raw.size(), 0, threads));

    // Where pixel (u, v) sits in the box's buffer (x fastest, the thin axis of extent 1).
    int64_t stride[3];
    stride[0] = 1;
    stride[1] = hi[0] - lo[0];
    stride[2] = stride[1] * (hi[1] - lo[1]);
    // Each display row is a strided run of the buffer, backwards where the axis is flipped.
    const bool flip_u = g.index_right[cr] < 0, flip_v = g.index_down[cd] < 0;
    const int64_t du = flip_u ? -stride[cr] : stride[cr];
    SliceImage img;
    img.width = g.width;
    img.height = g.height;
    img.values.resize(n);
    for (uint32_t y = 0; y < g.height; ++y) {
        const int64_t row = int64_t(flip_v ? g.height - 1 - y : y) * stride[cd];
        const int64_t first = row + (flip_u ? int64_t(g.width - 1) * stride[cr] : 0);
        gather_floats(info.type, raw.data(), first, du, g.width, img.values.data() + uint64_t(y) * g.width);
    }
    img.cells_decoded = ((uint64_t(g.width) + 3) / 4) * ((uint64_t(g.height) + 3) / 4);
    return img;
}

}  // namespace wvol::render::detail
