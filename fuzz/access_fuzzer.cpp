// Random-access reads on an arbitrary file: the first 8 bytes seed the queries, the rest
// is the .wvol. On a file that validates, every voxel, cell, block, region and batch read
// at levels 0-2 must equal the full decode; regions outside the volume must be errors.
#include <vector>

#include "fuzz_util.h"
#include "wvol/block_grid.h"
#include "wvol/wvol.h"

namespace {

template <class T>
double at(const std::vector<uint8_t>& buf, uint64_t i) {
    T v;
    std::memcpy(&v, buf.data() + i * sizeof(T), sizeof(T));
    return double(v);
}

double value(const std::vector<uint8_t>& buf, wvol::VoxelType t, uint64_t i) {
    switch (t) {
        case wvol::VoxelType::kU8: return at<uint8_t>(buf, i);
        case wvol::VoxelType::kI16: return at<int16_t>(buf, i);
        case wvol::VoxelType::kU16: return at<uint16_t>(buf, i);
        case wvol::VoxelType::kF32: return at<float>(buf, i);
    }
    return 0;
}

bool same(double a, double b) { return a == b || (a != a && b != b); }  // NaN equals NaN here

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    wvol::fuzz::Input in(data, size);
    uint64_t state = in.take<uint64_t>() | 1;
    auto next = [&](uint64_t n) {  // xorshift, in [0, n)
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        return n ? state % n : 0;
    };
    wvol::OpenOptions o;
    o.threads = 1;
    o.max_voxels = uint64_t(1) << 20;
    if (!wvol::validate(in.rest(), in.rest_size(), o).ok()) return 0;
    auto v = wvol::CompressedVolume::from_bytes(in.rest(), in.rest_size(), o);
    WVOL_FUZZ_CHECK(v.ok());
    wvol::fuzz::accepted();
    const wvol::VoxelType type = v->info().type;
    const size_t vs = wvol::voxel_size(type);
    for (int level = 0; level <= 2; ++level) {
        const wvol::Dims d = v->dims_at_level(level);
        std::vector<uint8_t> full(size_t(d.count()) * vs);
        WVOL_FUZZ_CHECK(v->decode(full.data(), full.size(), 1, level).ok());
        auto index = [&](uint32_t x, uint32_t y, uint32_t z) { return (uint64_t(z) * d.y + y) * d.x + x; };
        for (int q = 0; q < 16; ++q) {
            const uint32_t x = uint32_t(next(d.x)), y = uint32_t(next(d.y)), z = uint32_t(next(d.z));
            WVOL_FUZZ_CHECK(same(v->voxel(x, y, z, level), value(full, type, index(x, y, z))));
            // A region around it, sometimes reaching past the far edges (then an error).
            wvol::Box b{x, y, z, x + 1 + uint32_t(next(5)), y + 1 + uint32_t(next(5)), z + 1 + uint32_t(next(5))};
            const bool inside = b.x1 <= d.x && b.y1 <= d.y && b.z1 <= d.z;
            std::vector<uint8_t> reg(size_t(b.x1 - b.x0) * (b.y1 - b.y0) * (b.z1 - b.z0) * vs);
            const bool ok = v->region(b, reg.data(), reg.size(), level).ok();
            WVOL_FUZZ_CHECK(ok == inside);
            if (ok)
                for (uint32_t k = b.z0; k < b.z1; ++k)
                    for (uint32_t j = b.y0; j < b.y1; ++j)
                        for (uint32_t i = b.x0; i < b.x1; ++i) {
                            const uint64_t r = ((uint64_t(k - b.z0) * (b.y1 - b.y0) + (j - b.y0)) * (b.x1 - b.x0)) + (i - b.x0);
                            WVOL_FUZZ_CHECK(same(value(reg, type, r), value(full, type, index(i, j, k))));
                        }
        }
        if (level == 0) {
            // A cell and a block, and a batch of voxels.
            const wvol::Dims cells = v->dims_at_level(2);
            const uint32_t cx = uint32_t(next(cells.x)), cy = uint32_t(next(cells.y)), cz = uint32_t(next(cells.z));
            std::vector<uint8_t> cell(64 * vs);
            v->cell(cx, cy, cz, cell.data());
            for (uint32_t k = 0; k < 4; ++k)
                for (uint32_t j = 0; j < 4; ++j)
                    for (uint32_t i = 0; i < 4; ++i) {
                        const uint32_t x = 4 * cx + i, y = 4 * cy + j, z = 4 * cz + k;
                        if (x < d.x && y < d.y && z < d.z)
                            WVOL_FUZZ_CHECK(same(value(cell, type, (k * 4 + j) * 4 + i), value(full, type, index(x, y, z))));
                    }
            const wvol::BlockGrid grid(d);
            const uint32_t bx = cx / 4, by = cy / 4, bz = cz / 4;  // the cell's block
            const wvol::GridCoord o = grid.origin(grid.id(bx, by, bz));
            std::vector<uint8_t> block(wvol::kBlockVoxels * vs);
            v->block(bx, by, bz, block.data());
            for (uint32_t k = 0; k < 16; ++k)
                for (uint32_t j = 0; j < 16; ++j)
                    for (uint32_t i = 0; i < 16; ++i) {
                        const uint32_t x = o.x + i, y = o.y + j, z = o.z + k;
                        if (x < d.x && y < d.y && z < d.z)
                            WVOL_FUZZ_CHECK(same(value(block, type, (k * 16 + j) * 16 + i), value(full, type, index(x, y, z))));
                    }
            std::vector<uint32_t> xyz;
            for (int q = 0; q < 32; ++q) {
                xyz.push_back(uint32_t(next(d.x)));
                xyz.push_back(uint32_t(next(d.y)));
                xyz.push_back(uint32_t(next(d.z)));
            }
            std::vector<double> got(32);
            v->voxels(xyz.data(), 32, got.data());
            for (int q = 0; q < 32; ++q)
                WVOL_FUZZ_CHECK(same(got[size_t(q)], value(full, type, index(xyz[3 * q], xyz[3 * q + 1], xyz[3 * q + 2]))));
        }
    }
    return 0;
}
