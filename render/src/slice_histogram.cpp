// An approximate histogram from the headers and the cell averages (wvol/slice.h says how
// approximate): a 64th of the coefficients of a full decode, and no voxel reconstructed.
#include <algorithm>
#include <cmath>
#include <string>

#include "slice_internal.h"

namespace wvol::render {
namespace {

// Voxels of the 4-voxel span starting at 4 * c inside an axis of n voxels.
uint64_t inside(uint32_t c, uint32_t n) { return std::min<uint64_t>(4, uint64_t(n) - 4 * uint64_t(c)); }

// Bins of a histogram's range: histogram_bin() with the division done once.
struct Binner {
    double lo, hi, scale;
    int64_t last;
    explicit Binner(const Histogram& h)
        : lo(h.lo), hi(h.hi), scale(h.hi > h.lo ? double(h.counts.size()) / (h.hi - h.lo) : 0),
          last(int64_t(h.counts.size()) - 1) {}
    int64_t bin(double value) const {
        if (std::isnan(value)) return -1;
        if (!(value > lo) || scale == 0) return 0;
        if (value >= hi) return last;
        return std::min(last, int64_t((value - lo) * scale));
    }
};

// Adds the cells of cell layers [z0, z1) to `counts`, each weighted by its voxels inside
// the volume.
Status count_layers(const CompressedVolume& v, const Binner& binner, uint32_t z0, uint32_t z1,
                    std::vector<uint64_t>& counts) {
    const Dims c = v.dims_at_level(2), d = v.info().dims;
    const uint64_t n = uint64_t(c.x) * c.y * (z1 - z0);
    std::vector<uint8_t> raw(n * voxel_size(v.info().type));
    WVOL_RETURN_IF_ERROR(v.region(Box{0, 0, z0, c.x, c.y, z1}, raw.data(), raw.size(), 2, 1));
    std::vector<float> avg(n);
    detail::to_floats(v.info().type, raw.data(), n, avg.data());
    uint64_t i = 0;
    for (uint32_t z = z0; z < z1; ++z)
        for (uint32_t y = 0; y < c.y; ++y) {
            const uint64_t wyz = inside(y, d.y) * inside(z, d.z);
            for (uint32_t x = 0; x < c.x; ++x, ++i) {
                const int64_t b = binner.bin(avg[i]);
                if (b >= 0) counts[size_t(b)] += wyz * inside(x, d.x);
            }
        }
    return Status::Ok();
}

// Counts block layers [b0, b1) (4 cell layers each) into `counts`.
Status count_block_layers(const CompressedVolume& v, const Binner& binner, uint64_t b0, uint64_t b1,
                          std::vector<uint64_t>& counts) {
    const uint32_t layers = v.dims_at_level(2).z;
    for (uint64_t b = b0; b < b1; ++b) {
        const uint32_t z = uint32_t(4 * b);
        WVOL_RETURN_IF_ERROR(count_layers(v, binner, z, std::min(z + 4, layers), counts));
    }
    return Status::Ok();
}

}  // namespace

int64_t histogram_bin(const Histogram& h, double value) { return Binner(h).bin(value); }

ValueInterval header_value_range(const CompressedVolume& v) {
    const Dims g = v.info().block_grid;
    double lo = INFINITY, hi = -INFINITY;
    for (uint32_t z = 0; z < g.z; ++z)
        for (uint32_t y = 0; y < g.y; ++y)
            for (uint32_t x = 0; x < g.x; ++x) {
                const double a = v.block_min(x, y, z), b = v.block_max(x, y, z);
                if (std::isfinite(a)) lo = std::min(lo, a);
                if (std::isfinite(b)) hi = std::max(hi, b);
            }
    if (lo > hi) lo = hi = 0;
    return {lo, hi};
}

Result<Histogram> histogram(const CompressedVolume& v, uint32_t bins, int threads) {
    if (bins == 0 || bins > (1u << 20))
        return Status(ErrorCode::kInvalidArgument, "histogram bins must be 1.." + std::to_string(1u << 20));
    Histogram h;
    const ValueInterval range = header_value_range(v);
    h.lo = range.lo;
    h.hi = range.hi;
    h.counts.assign(bins, 0);
    const Binner binner(h);
    // Each thread takes whole block layers with counts of its own, so memory is a layer's
    // cells and a count vector per thread, and the threads share nothing until the sum.
    const uint64_t block_layers = v.info().block_grid.z;
    const uint64_t parts = std::clamp<uint64_t>(uint64_t(std::max(threads, 1)), 1, block_layers);
    std::vector<std::vector<uint64_t>> counts(parts, std::vector<uint64_t>(bins));
    std::vector<Status> status(parts);
    detail::parallel_ranges(parts, int(parts), 1, [&](uint64_t p0, uint64_t p1) {
        for (uint64_t p = p0; p < p1; ++p)
            status[p] = count_block_layers(v, binner, block_layers * p / parts, block_layers * (p + 1) / parts,
                                           counts[p]);
    });
    for (uint64_t p = 0; p < parts; ++p) {
        WVOL_RETURN_IF_ERROR(status[p]);
        for (uint32_t b = 0; b < bins; ++b) h.counts[b] += counts[p][b];
    }
    return h;
}

}  // namespace wvol::render
