// The two sources: a .wvol file through CompressedVolume's random access, and a raw
// volume in memory, scanned once for the ranges a .wvol file carries in its headers.
#include "source.h"

#include <algorithm>
#include <bit>
#include <cmath>

namespace wvol::render::detail {
namespace {

// Calls f with a value of the C++ type of `type` (only its type matters).
template <class F>
void with_voxel_type(VoxelType type, F&& f) {
    switch (type) {
        case VoxelType::kU8: f(uint8_t{}); break;
        case VoxelType::kI16: f(int16_t{}); break;
        case VoxelType::kU16: f(uint16_t{}); break;
        case VoxelType::kF32: f(float{}); break;
    }
}

// Where cell c's level-1 average k (x fastest in the cell's 2^3) sits in its block's 8^3.
size_t level1_index(int c, int k) {
    const GridCoord q = cell_in_block(uint32_t(c));
    return size_t(((2 * int(q.z) + (k >> 2)) * 8 + 2 * int(q.y) + ((k >> 1) & 1)) * 8 + 2 * int(q.x) +
                  (k & 1));
}

// Cell c, in cell units, of the block at block coordinates o.
GridCoord cell_coords(const GridCoord& o, int c) {
    const GridCoord q = cell_in_block(uint32_t(c));
    return {4 * o.x + q.x, 4 * o.y + q.y, 4 * o.z + q.z};
}
GridCoord cell_coords(const BlockGrid& grid, uint64_t b, int c) { return cell_coords(grid.coords(b), c); }

class CompressedSource final : public Source {
public:
    explicit CompressedSource(const CompressedVolume& cv) : cv_(cv) {
        const VolumeInfo& info = cv.info();
        grid = BlockGrid(info.dims);
        std::copy(info.spacing, info.spacing + 3, spacing);
        std::copy(info.origin, info.origin + 3, origin);
        std::copy(info.direction, info.direction + 9, direction);
        bmin.resize(blocks());
        bmax.resize(blocks());
        for (uint32_t z = 0; z < grid.nz; ++z)
            for (uint32_t y = 0; y < grid.ny; ++y)
                for (uint32_t x = 0; x < grid.nx; ++x) {
                    bmin[grid.id(x, y, z)] = cv.block_min(x, y, z);
                    bmax[grid.id(x, y, z)] = cv.block_max(x, y, z);
                }
        if (!info.cell_ranges) {
            range_shift = 0;
            cmin = bmin;
            cmax = bmax;
            return;
        }
        cmin.resize(blocks() * kCellsPerBlock);
        cmax.resize(blocks() * kCellsPerBlock);
        for (uint64_t b = 0; b < blocks(); ++b) {
            const GridCoord o = grid.coords(b);
            for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
                const GridCoord k = cell_coords(o, int(c));
                cmin[b * kCellsPerBlock + c] = cv.cell_min(k.x, k.y, k.z);
                cmax[b * kCellsPerBlock + c] = cv.cell_max(k.x, k.y, k.z);
            }
        }
    }
    float voxel(uint32_t x, uint32_t y, uint32_t z) const override { return float(cv_.voxel(x, y, z)); }
    Status read_error() const override { return cv_.read_error(); }
    void cells(uint64_t b, uint64_t cells, float* block_out) const override {
        const GridCoord o = grid.coords(b);
        cv_.cells_as_float(o.x, o.y, o.z, cells, block_out);
    }
    void coarse_block(uint64_t b, int level, float* coarse_out) const override {
        with_voxel_type(cv_.info().type, [&](auto t) { convert_coarse<decltype(t)>(b, level, coarse_out); });
    }
    void level1_cell(uint64_t b, int c, float* coarse_out) const override {
        with_voxel_type(cv_.info().type, [&](auto t) { convert_level1<decltype(t)>(b, c, coarse_out); });
    }

private:
    template <class T>
    void convert_level1(uint64_t b, int c, float* coarse_out) const {
        const GridCoord q = cell_coords(grid, b, c);
        T buf[8];
        cv_.cell(q.x, q.y, q.z, buf, 1);
        for (int k = 0; k < 8; ++k) coarse_out[level1_index(c, k)] = float(buf[k]);
    }
    template <class T>
    void convert_coarse(uint64_t b, int level, float* coarse_out) const {
        const GridCoord o = grid.coords(b);
        T buf[512];
        cv_.block(o.x, o.y, o.z, buf, level);
        const int n = int(kBlockEdge >> level);
        for (int i = 0; i < n * n * n; ++i) coarse_out[i] = float(buf[i]);
    }
    const CompressedVolume& cv_;
};

class RawSource final : public Source {
public:
    explicit RawSource(const VolumeView& v) : v_(v) {
        grid = BlockGrid(v.dims);
        std::copy(v.spacing, v.spacing + 3, spacing);
        std::copy(v.origin, v.origin + 3, origin);
        std::copy(v.direction, v.direction + 9, direction);
        bmin.assign(blocks(), INFINITY);
        bmax.assign(blocks(), -INFINITY);
        cmin.assign(blocks() * kCellsPerBlock, INFINITY);
        cmax.assign(blocks() * kCellsPerBlock, -INFINITY);
        with_voxel_type(v_.type, [&](auto t) { scan<decltype(t)>(); });
    }
    void cells(uint64_t b, uint64_t cells, float* block_out) const override {
        with_voxel_type(v_.type, [&](auto t) {
            for (uint64_t m = cells; m; m &= m - 1) copy_cell<decltype(t)>(b, std::countr_zero(m), block_out);
        });
    }
    void level1_cell(uint64_t b, int c, float* coarse_out) const override {
        float all[512];
        coarse_block(b, 1, all);
        for (int k = 0; k < 8; ++k) coarse_out[level1_index(c, k)] = all[level1_index(c, k)];
    }
    // The groups' means over the same edge-repeating voxels copy_cell gives.
    void coarse_block(uint64_t b, int level, float* coarse_out) const override {
        std::vector<float> v(kBlockVoxels);
        cells(b, ~uint64_t(0), v.data());
        const int g = 1 << level, n = int(kBlockEdge >> level), e = int(kBlockEdge);
        for (int z = 0; z < n; ++z)
            for (int y = 0; y < n; ++y)
                for (int x = 0; x < n; ++x) {
                    double sum = 0;
                    for (int k = 0; k < g; ++k)
                        for (int j = 0; j < g; ++j)
                            for (int i = 0; i < g; ++i)
                                sum += v[size_t((z * g + k) * e + y * g + j) * e + size_t(x * g + i)];
                    coarse_out[(z * n + y) * n + x] = float(sum / (g * g * g));
                }
    }
    float voxel(uint32_t x, uint32_t y, uint32_t z) const override {
        const uint64_t i = (uint64_t(z) * grid.dims.y + y) * grid.dims.x + x;
        float out = 0;
        with_voxel_type(v_.type, [&](auto t) { out = float(static_cast<const decltype(t)*>(v_.data)[i]); });
        return out;
    }

private:
    // Per-block and per-cell min and max, what a .wvol file carries (NaN left out).
    template <class T>
    void scan() {
        const T* src = static_cast<const T*>(v_.data);
        const Dims& d = grid.dims;
        for (uint32_t z = 0; z < d.z; ++z)
            for (uint32_t y = 0; y < d.y; ++y) {
                const T* row = src + (uint64_t(z) * d.y + y) * d.x;
                for (uint32_t x0 = 0; x0 < d.x; x0 += 4) {
                    const size_t ci = size_t(grid.cell_id(x0 / 4, y / 4, z / 4));
                    float mn = cmin[ci], mx = cmax[ci];
                    const uint32_t x1 = std::min<uint32_t>(d.x, x0 + 4);
                    for (uint32_t x = x0; x < x1; ++x) {
                        const float f = float(row[x]);
                        mn = f < mn ? f : mn;
                        mx = f > mx ? f : mx;
                    }
                    cmin[ci] = mn;
                    cmax[ci] = mx;
                }
            }
        for (uint64_t b = 0; b < blocks(); ++b)
            for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
                bmin[b] = std::min(bmin[b], cmin[b * kCellsPerBlock + c]);
                bmax[b] = std::max(bmax[b], cmax[b * kCellsPerBlock + c]);
            }
    }
    // One cell; voxels beyond the volume repeat the edge voxels (the padding's values do
    // not matter: no sample reads them).
    template <class T>
    void copy_cell(uint64_t b, int c, float* block_out) const {
        const T* src = static_cast<const T*>(v_.data);
        const Dims& d = grid.dims;
        const GridCoord o = grid.origin(b), q = cell_in_block(uint32_t(c));
        const uint32_t lx = 4 * q.x, ly = 4 * q.y, lz = 4 * q.z;
        for (uint32_t z = lz; z < lz + 4; ++z)
            for (uint32_t y = ly; y < ly + 4; ++y) {
                const uint32_t yy = std::min(o.y + y, d.y - 1);
                const uint32_t zz = std::min(o.z + z, d.z - 1);
                const T* row = src + (uint64_t(zz) * d.y + yy) * d.x;
                float* out = block_out + (size_t(z) * kBlockEdge + size_t(y)) * kBlockEdge;
                for (uint32_t x = lx; x < lx + 4; ++x) out[x] = float(row[std::min(o.x + x, d.x - 1)]);
            }
    }
    VolumeView v_;
};

}  // namespace

std::unique_ptr<Source> make_source(const CompressedVolume& volume) {
    return std::make_unique<CompressedSource>(volume);
}
std::unique_ptr<Source> make_source(const VolumeView& volume) { return std::make_unique<RawSource>(volume); }

}  // namespace wvol::render::detail
