// Random access: voxel, cell, block, region and levels of detail all agree with a full
// decode, and concurrent readers see identical results.
#include <doctest/doctest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <thread>

#include "test_util.h"
#include "wvol/block_grid.h"
#include "wvol/wvol.h"

using namespace wvol;
using wvol::test::TestVolume;

namespace {

CompressedVolume encode_open(const TestVolume& v, bool lossless, double keep) {
    EncodeOptions o;
    o.lossless = lossless;
    o.keep_percent = keep;
    auto e = encode(v.view(), o);
    REQUIRE_MESSAGE(e.ok(), e.status().message());
    auto cv = CompressedVolume::from_bytes(e->bytes.data(), e->bytes.size());
    REQUIRE_MESSAGE(cv.ok(), cv.status().message());
    return std::move(cv).value();
}

// Values of a decoded buffer as doubles, whatever the type.
std::vector<double> as_doubles(VoxelType t, const std::vector<uint8_t>& bytes) {
    TestVolume tv{t, {}, bytes};
    std::vector<double> out(bytes.size() / voxel_size(t));
    for (size_t i = 0; i < out.size(); ++i) out[i] = wvol::test::value_at(tv, i);
    return out;
}

bool same(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

std::vector<double> decode_level(const CompressedVolume& cv, int level) {
    Dims d = cv.dims_at_level(level);
    std::vector<uint8_t> buf(d.count() * voxel_size(cv.info().type));
    REQUIRE(cv.decode(buf.data(), buf.size(), 0, level).ok());
    return as_doubles(cv.info().type, buf);
}

// Every access path at every level equals the full decode at that level.
void check_all_paths(const CompressedVolume& cv) {
    const VoxelType t = cv.info().type;
    const size_t vs = voxel_size(t);
    for (int level = 0; level <= 2; ++level) {
        CAPTURE(level);
        const Dims d = cv.dims_at_level(level);
        const std::vector<double> full = decode_level(cv, level);
        auto at = [&](uint32_t x, uint32_t y, uint32_t z) { return full[(uint64_t(z) * d.y + y) * d.x + x]; };

        uint64_t bad_voxel = 0;
        for (uint32_t z = 0; z < d.z; ++z)
            for (uint32_t y = 0; y < d.y; ++y)
                for (uint32_t x = 0; x < d.x; ++x) bad_voxel += !same(cv.voxel(x, y, z, level), at(x, y, z));
        CHECK(bad_voxel == 0);
        if (level == 0) {
            std::vector<uint32_t> xyz;
            for (uint32_t z = 0; z < d.z; ++z)
                for (uint32_t y = 0; y < d.y; ++y)
                    for (uint32_t x = 0; x < d.x; ++x) xyz.insert(xyz.end(), {x, y, z});
            std::vector<double> got(d.count());
            cv.voxels(xyz.data(), got.size(), got.data());
            uint64_t bad_gather = 0;
            for (size_t i = 0; i < got.size(); ++i) bad_gather += !same(got[i], full[i]);
            CHECK(bad_gather == 0);
        }

        // Cells: the parts inside the volume.
        const uint32_t ce = 4u >> level;  // cell edge at this level
        const Dims cells{(d.x + ce - 1) / ce, (d.y + ce - 1) / ce, (d.z + ce - 1) / ce};
        std::vector<uint8_t> cbuf(64 * vs);
        uint64_t bad_cell = 0;
        for (uint32_t cz = 0; cz < cells.z; ++cz)
            for (uint32_t cy = 0; cy < cells.y; ++cy)
                for (uint32_t cx = 0; cx < cells.x; ++cx) {
                    cv.cell(cx, cy, cz, cbuf.data(), level);
                    std::vector<double> c = as_doubles(t, cbuf);
                    for (uint32_t z = 0; z < ce; ++z)
                        for (uint32_t y = 0; y < ce; ++y)
                            for (uint32_t x = 0; x < ce; ++x) {
                                uint32_t gx = cx * ce + x, gy = cy * ce + y, gz = cz * ce + z;
                                if (gx >= d.x || gy >= d.y || gz >= d.z) continue;
                                bad_cell += !same(c[(z * ce + y) * ce + x], at(gx, gy, gz));
                            }
                }
        CHECK(bad_cell == 0);

        // Blocks.
        const uint32_t be = 16u >> level;
        const Dims g = cv.info().block_grid;
        std::vector<uint8_t> bbuf(be * be * be * vs);
        uint64_t bad_block = 0;
        for (uint32_t bz = 0; bz < g.z; ++bz)
            for (uint32_t by = 0; by < g.y; ++by)
                for (uint32_t bx = 0; bx < g.x; ++bx) {
                    cv.block(bx, by, bz, bbuf.data(), level);
                    std::vector<double> b = as_doubles(t, bbuf);
                    for (uint32_t z = 0; z < be; ++z)
                        for (uint32_t y = 0; y < be; ++y)
                            for (uint32_t x = 0; x < be; ++x) {
                                uint32_t gx = bx * be + x, gy = by * be + y, gz = bz * be + z;
                                if (gx >= d.x || gy >= d.y || gz >= d.z) continue;
                                bad_block += !same(b[(z * be + y) * be + x], at(gx, gy, gz));
                            }
                }
        CHECK(bad_block == 0);

        // Regions that cross block edges, touch the volume's far edges, or are one voxel.
        const Box boxes[] = {
            {0, 0, 0, d.x, d.y, d.z},
            {std::min(d.x - 1, 3u), std::min(d.y - 1, 5u), 0, d.x, std::min(d.y, 21u), std::min(d.z, 2u)},
            {d.x / 2, d.y / 3, d.z / 2, d.x / 2 + 1, d.y / 3 + 1, d.z / 2 + 1},
            {d.x > 17 ? 15u : 0u, 0, d.z > 17 ? 14u : 0u, std::min(d.x, 18u), d.y, std::min(d.z, 33u)},
            // Slices, as a viewer takes them (decoded cell by cell), and the last plane of each axis.
            {0, 0, d.z / 2, d.x, d.y, d.z / 2 + 1},
            {0, d.y / 3, 0, d.x, d.y / 3 + 1, d.z},
            {d.x - 1, 0, 0, d.x, d.y, d.z},
            {0, d.y - 1, 0, d.x, d.y, d.z},
            {0, 0, d.z - 1, d.x, d.y, d.z},
        };
        for (const Box& box : boxes) {
            uint64_t n = uint64_t(box.x1 - box.x0) * (box.y1 - box.y0) * (box.z1 - box.z0);
            std::vector<uint8_t> rbuf(n * vs);
            REQUIRE(cv.region(box, rbuf.data(), rbuf.size(), level, 2).ok());
            std::vector<double> r = as_doubles(t, rbuf);
            uint64_t bad = 0, i = 0;
            for (uint32_t z = box.z0; z < box.z1; ++z)
                for (uint32_t y = box.y0; y < box.y1; ++y)
                    for (uint32_t x = box.x0; x < box.x1; ++x) bad += !same(r[i++], at(x, y, z));
            CHECK(bad == 0);
        }
    }
}

}  // namespace

TEST_CASE("voxel, cell, block and region agree with the full decode at every level") {
    const Dims sizes[] = {{1, 1, 1}, {17, 1, 30}, {33, 20, 17}, {16, 16, 16}, {5, 40, 9}};
    for (VoxelType t : {VoxelType::kU8, VoxelType::kI16, VoxelType::kU16, VoxelType::kF32})
        for (const Dims& d : sizes) {
            CAPTURE(std::string(voxel_type_name(t)));
            CAPTURE(d.x);
            CAPTURE(d.y);
            CAPTURE(d.z);
            TestVolume v = wvol::test::make_volume(t, d, d.x + d.y, t != VoxelType::kF32);
            check_all_paths(encode_open(v, false, 7));
            check_all_paths(encode_open(v, true, 0));
        }
}

TEST_CASE("cells_as_float writes exactly the asked cells, each cell() as float") {
    const Dims d{37, 20, 33};
    for (VoxelType t : {VoxelType::kU8, VoxelType::kI16, VoxelType::kU16, VoxelType::kF32})
        for (bool lossless : {false, true}) {
            CAPTURE(std::string(voxel_type_name(t)));
            CAPTURE(lossless);
            TestVolume v = wvol::test::make_volume(t, d, 11, t != VoxelType::kF32);
            const CompressedVolume cv = encode_open(v, lossless, 7);
            const BlockGrid g(d);
            uint64_t mask = 0x9E3779B97F4A7C15ull, compared = 0;
            for (uint32_t bz = 0; bz < g.nz; ++bz)
                for (uint32_t by = 0; by < g.ny; ++by)
                    for (uint32_t bx = 0; bx < g.nx; ++bx) {
                        mask = mask * 6364136223846793005ull + 1442695040888963407ull;
                        const uint64_t cells = mask ^ (mask >> 29);
                        std::vector<float> out(kBlockVoxels, -12345.0f);
                        cv.cells_as_float(bx, by, bz, cells, out.data());
                        for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
                            const GridCoord q = cell_in_block(c);
                            std::vector<uint8_t> raw(64 * voxel_size(t));
                            cv.cell(4 * bx + q.x, 4 * by + q.y, 4 * bz + q.z, raw.data());
                            for (uint32_t i = 0; i < 64; ++i) {
                                const uint32_t x = 4 * q.x + i % 4, y = 4 * q.y + i / 4 % 4,
                                               z = 4 * q.z + i / 16;
                                const float got = out[(size_t(z) * kBlockEdge + y) * kBlockEdge + x];
                                float want = -12345.0f;
                                if (cells >> c & 1) {
                                    switch (t) {
                                        case VoxelType::kU8:
                                            want = float(raw[i]);
                                            break;
                                        case VoxelType::kI16:
                                            want = float(reinterpret_cast<int16_t*>(raw.data())[i]);
                                            break;
                                        case VoxelType::kU16:
                                            want = float(reinterpret_cast<uint16_t*>(raw.data())[i]);
                                            break;
                                        default:
                                            std::memcpy(&want, raw.data() + 4 * i, 4);
                                    }
                                }
                                REQUIRE(std::memcmp(&got, &want, 4) == 0);
                                ++compared;
                            }
                        }
                    }
            CHECK(compared == g.count() * kBlockVoxels);
        }
}

TEST_CASE("levels 1 and 2 are the averages of the decoded volume") {
    const Dims d{36, 20, 24};
    for (VoxelType t : {VoxelType::kI16, VoxelType::kF32, VoxelType::kU8}) {
        CAPTURE(std::string(voxel_type_name(t)));
        TestVolume v = wvol::test::make_volume(t, d, 7);
        for (bool lossless : {false, true}) {
            CAPTURE(lossless);
            CompressedVolume cv = encode_open(v, lossless, 10);
            CAPTURE(cv.info().exact_blocks);
            const std::vector<double> full = decode_level(cv, 0);
            double range_lo = INFINITY, range_hi = -INFINITY;  // the input's: a lossy file's output range
            for (uint64_t i = 0; i < v.dims.count(); ++i)
                range_lo = std::min(range_lo, wvol::test::value_at(v, i)), range_hi = std::max(range_hi, wvol::test::value_at(v, i));
            for (int level = 1; level <= 2; ++level) {
                const int n = 1 << level;
                const Dims ld = cv.dims_at_level(level);
                uint64_t bad = 0;
                for (uint32_t z = 0; z + 1 < ld.z; ++z)  // interior: no padding in the average
                    for (uint32_t y = 0; y + 1 < ld.y; ++y)
                        for (uint32_t x = 0; x + 1 < ld.x; ++x) {
                            double sum = 0, got = cv.voxel(x, y, z, level), lo = INFINITY, hi = -INFINITY;
                            for (int k = 0; k < n; ++k)
                                for (int j = 0; j < n; ++j)
                                    for (int i = 0; i < n; ++i) {
                                        double f = full[(uint64_t(z * n + k) * d.y + (y * n + j)) * d.x + (x * n + i)];
                                        sum += f;
                                        lo = std::min(lo, f);
                                        hi = std::max(hi, f);
                                    }
                            double mean = sum / (n * n * n);
                            if (lossless && t == VoxelType::kF32) {
                                // Averages of order-preserving integers: between the group's extremes.
                                bad += !(got >= lo && got <= hi);
                            } else if (lossless) {
                                // Lifting averages are nested floors, each losing at most 1/2:
                                // 3 per level of detail.
                                bad += !(got <= mean + 1e-9 && got >= mean - 1.5 * level - 1e-9);
                            } else if (lo <= range_lo || hi >= range_hi) {
                                // The output range clamped some voxel, or may have: the level
                                // is the clamped average, only inside the range.
                                bad += !(got >= range_lo && got <= range_hi);
                            } else if (t == VoxelType::kF32) {
                                bad += std::fabs(got - mean) > 1e-3 * (1 + std::fabs(mean));
                            } else {
                                // Rounding each voxel moves the mean by at most 0.5, the average by 0.5.
                                bad += std::fabs(got - mean) > 1.0 + 1e-9;
                            }
                        }
                CAPTURE(level);
                CHECK(bad == 0);
            }
        }
    }
}

// The value formats/wvol.md ("Levels of detail") gives a footprint of an exact block in a
// lossy file: the mean of its voxels read with coordinates clamped to the volume (edge
// replication), summed in binary64 in x-fastest order, then as to_voxel converts it
// (integers rounded half away from zero; float32 clamped to +-FLT_MAX). No NaN here.
double clamped_mean(const TestVolume& v, uint32_t x, uint32_t y, uint32_t z, int level) {
    const uint32_t n = 1u << level;
    const Dims d = v.dims;
    double sum = 0;
    for (uint32_t k = 0; k < n; ++k)
        for (uint32_t j = 0; j < n; ++j)
            for (uint32_t i = 0; i < n; ++i)
                sum += wvol::test::value_at(
                    v, (uint64_t(std::min(n * z + k, d.z - 1)) * d.y + std::min(n * y + j, d.y - 1)) * d.x +
                           std::min(n * x + i, d.x - 1));
    const double mean = sum / double(n * n * n);
    if (v.type == VoxelType::kF32) {
        const float f = float(mean);
        return std::clamp(f, -std::numeric_limits<float>::max(), std::numeric_limits<float>::max());
    }
    return std::trunc(mean + (mean >= 0 ? 0.5 : -0.5));  // the mean is exact: no double rounding
}

// Every level-1 and level-2 value of cv, through decode(), and through voxel(), cell(),
// block() and region() (check_all_paths), equals clamped_mean() of the original; so do the
// values block() gives for footprints wholly in the padding, and cell() for those of the
// cells that hold a block's last voxel (a cell wholly in the padding has no voxel to
// replicate).
void check_clamped_means(const CompressedVolume& cv, const TestVolume& original) {
    const VoxelType t = cv.info().type;
    auto same_value = [&](double got, double want) {
        return t == VoxelType::kF32
                   ? std::bit_cast<uint32_t>(float(got)) == std::bit_cast<uint32_t>(float(want))
                   : got == want;
    };
    for (int level = 1; level <= 2; ++level) {
        CAPTURE(level);
        const Dims d = cv.dims_at_level(level);
        const std::vector<double> full = decode_level(cv, level);
        uint64_t bad = 0;
        for (uint32_t z = 0; z < d.z; ++z)
            for (uint32_t y = 0; y < d.y; ++y)
                for (uint32_t x = 0; x < d.x; ++x)
                    bad += !same_value(full[(uint64_t(z) * d.y + y) * d.x + x],
                                       clamped_mean(original, x, y, z, level));
        CHECK(bad == 0);
        const uint32_t be = 16u >> level, ce = 4u >> level;
        const Dims g = cv.info().block_grid, vox_dims = cv.info().dims;
        std::vector<uint8_t> buf(be * be * be * voxel_size(t));
        uint64_t bad_block = 0, bad_cell = 0;
        for (uint32_t bz = 0; bz < g.z; ++bz)
            for (uint32_t by = 0; by < g.y; ++by)
                for (uint32_t bx = 0; bx < g.x; ++bx) {
                    cv.block(bx, by, bz, buf.data(), level);
                    const std::vector<double> b = as_doubles(t, buf);
                    for (uint32_t i = 0; i < b.size(); ++i)
                        bad_block +=
                            !same_value(b[i], clamped_mean(original, bx * be + i % be, by * be + i / be % be,
                                                           bz * be + i / (be * be), level));
                    const uint32_t cx = std::min(4 * bx + 3, (vox_dims.x - 1) / 4),
                                   cy = std::min(4 * by + 3, (vox_dims.y - 1) / 4),
                                   cz = std::min(4 * bz + 3, (vox_dims.z - 1) / 4);
                    cv.cell(cx, cy, cz, buf.data(), level);
                    const std::vector<double> c = as_doubles(t, buf);
                    for (uint32_t i = 0; i < ce * ce * ce; ++i)
                        bad_cell +=
                            !same_value(c[i], clamped_mean(original, cx * ce + i % ce, cy * ce + i / ce % ce,
                                                           cz * ce + i / (ce * ce), level));
                }
        CHECK(bad_block == 0);
        CHECK(bad_cell == 0);
    }
    check_all_paths(cv);
}

TEST_CASE("exact blocks at the volume's edge average like coded blocks, padding replicated") {
    SUBCASE("u8 ramp: one-voxel-thick stored blocks") {
        // 40x16x17, the value is x: the three blocks of the last z slice are stored. Cell
        // (0, 0, 4) holds one voxel slice, x = 0..3, whose mean 1.5 rounds to 2; averaging
        // the padding of the lifting reconstruction gave 1.
        const Dims d{40, 16, 17};
        TestVolume v = wvol::test::blank(VoxelType::kU8, d);
        for (uint64_t i = 0; i < d.count(); ++i) v.set(i, uint8_t(i % d.x));
        const CompressedVolume cv = encode_open(v, false, 7);
        REQUIRE(cv.info().exact_blocks == 3);
        CHECK(cv.voxel(0, 0, 4, 2) == 2);
        check_clamped_means(cv, v);
    }
    SUBCASE("f32: every block exact, partial along every axis") {
        // A voxel of 2e37 (above 1e37) in every block makes each one exact; 37x19x13 leaves
        // partial cells and groups along x, y and z.
        const Dims d{37, 19, 13};
        TestVolume v = wvol::test::make_volume(VoxelType::kF32, d, 5);
        for (uint32_t by = 0; by < 2; ++by)
            for (uint32_t bx = 0; bx < 3; ++bx)
                v.set((uint64_t(5) * d.y + 16 * by + 1) * d.x + 16 * bx + 2, 2e37f);
        const CompressedVolume cv = encode_open(v, false, 7);
        REQUIRE(cv.info().exact_blocks == cv.info().blocks);
        check_clamped_means(cv, v);
    }
}

TEST_CASE("lossless level averages are exactly the lifting averages of the original") {
    TestVolume v = wvol::test::make_volume(VoxelType::kI16, {8, 8, 8}, 3, true);
    CompressedVolume cv = encode_open(v, true, 0);
    for (uint32_t z = 0; z < 4; ++z)
        for (uint32_t y = 0; y < 4; ++y)
            for (uint32_t x = 0; x < 4; ++x) {
                // floor((a + b) / 2) along x, then y, then z, as the format specifies.
                int64_t s[8];
                for (int p = 0; p < 8; ++p)
                    s[p] = int64_t(wvol::test::value_at(v, (uint64_t(2 * z + (p >> 2)) * 8 + 2 * y + ((p >> 1) & 1)) * 8 + 2 * x + (p & 1)));
                for (int bit = 1; bit < 8; bit <<= 1)
                    for (int i = 0; i < 8; ++i)
                        if (!(i & bit)) s[i] = s[i | bit] + ((s[i] - s[i | bit]) >> 1);
                CHECK(cv.voxel(x, y, z, 1) == double(s[0]));
            }
}

TEST_CASE("cell min-max bound every decoded voxel of the cell, exactly") {
    TestVolume v = wvol::test::make_volume(VoxelType::kI16, {37, 18, 21}, 4);
    CompressedVolume cv = encode_open(v, false, 5);
    const std::vector<double> full = decode_level(cv, 0);
    const Dims d = v.dims;
    uint64_t bad = 0;
    for (uint32_t cz = 0; cz * 4 < d.z; ++cz)
        for (uint32_t cy = 0; cy * 4 < d.y; ++cy)
            for (uint32_t cx = 0; cx * 4 < d.x; ++cx) {
                double mn = INFINITY, mx = -INFINITY;
                for (uint32_t z = cz * 4; z < std::min(d.z, cz * 4 + 4); ++z)
                    for (uint32_t y = cy * 4; y < std::min(d.y, cy * 4 + 4); ++y)
                        for (uint32_t x = cx * 4; x < std::min(d.x, cx * 4 + 4); ++x) {
                            double f = full[(uint64_t(z) * d.y + y) * d.x + x];
                            mn = std::min(mn, f);
                            mx = std::max(mx, f);
                        }
                bad += cv.cell_min(cx, cy, cz) != float(mn) || cv.cell_max(cx, cy, cz) != float(mx);
            }
    CHECK(bad == 0);
}

TEST_CASE("region arguments are checked") {
    TestVolume v = wvol::test::make_volume(VoxelType::kU8, {20, 20, 20}, 1);
    CompressedVolume cv = encode_open(v, false, 5);
    // Room for every box asked for, so that a check that lets one through fails here
    // rather than writing past the buffer.
    std::vector<uint8_t> buf(21 * 400);
    CHECK(cv.region(Box{0, 0, 0, 21, 20, 20}, buf.data(), 21 * 400, 0).code() == ErrorCode::kInvalidArgument);
    CHECK(cv.region(Box{5, 0, 0, 5, 20, 20}, buf.data(), 0, 0).code() == ErrorCode::kInvalidArgument);
    CHECK(cv.region(Box{0, 0, 0, 10, 10, 10}, buf.data(), 999, 0).code() == ErrorCode::kInvalidArgument);
    CHECK(cv.region(Box{0, 0, 0, 10, 10, 10}, buf.data(), 1001, 0).code() == ErrorCode::kInvalidArgument);
    CHECK(cv.region(Box{0, 0, 0, 10, 10, 10}, buf.data(), 1000, 3).code() == ErrorCode::kInvalidArgument);
    CHECK(cv.region(Box{0, 0, 0, 11, 10, 10}, buf.data(), 1100, 1).code() == ErrorCode::kInvalidArgument);
    CHECK(cv.region(Box{0, 0, 0, 10, 10, 10}, buf.data(), 1000, 1).ok());
    CHECK(cv.region(Box{0, 0, 0, 10, 10, 10}, buf.data(), 1000, 0).ok());
}

TEST_CASE("eight threads reading one volume at once see identical results") {
    TestVolume v = wvol::test::make_volume(VoxelType::kI16, {70, 50, 40}, 12);
    CompressedVolume cv = encode_open(v, false, 7);
    const std::vector<double> full = decode_level(cv, 0);
    const Dims d = v.dims;
    std::vector<uint64_t> mismatches(8, 0);
    std::vector<std::thread> threads;
    for (int t = 0; t < 8; ++t)
        threads.emplace_back([&, t] {
            uint64_t state = 0x9E3779B97F4A7C15ull * uint64_t(t + 1);
            std::vector<uint8_t> cell(128), blk(8192);
            for (int i = 0; i < 20000; ++i) {
                state = state * 6364136223846793005ull + 1442695040888963407ull;
                uint32_t x = uint32_t(state >> 33) % d.x, y = uint32_t(state >> 17) % d.y, z = uint32_t(state >> 7) % d.z;
                mismatches[t] += cv.voxel(x, y, z) != full[(uint64_t(z) * d.y + y) * d.x + x];
                if (i % 64 == 0) {
                    cv.cell(x / 4, y / 4, z / 4, cell.data());
                    int16_t c0;
                    std::memcpy(&c0, cell.data(), 2);
                    mismatches[t] += c0 != full[(uint64_t(z / 4 * 4) * d.y + y / 4 * 4) * d.x + x / 4 * 4];
                    cv.block(x / 16, y / 16, z / 16, blk.data(), 1);
                    (void)cv.cell_min(x / 4, y / 4, z / 4);
                }
            }
        });
    for (auto& th : threads) th.join();
    uint64_t total = 0;
    for (uint64_t m : mismatches) total += m;
    CHECK(total == 0);
}
