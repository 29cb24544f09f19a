// Slice views in the patient frame (wvol/slice.h): exact index planes in the radiological
// convention, the same picture whatever the index axes' layout, resampled oblique planes,
// and the approximate histogram from cell averages.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "data_files.h"
#include "test_util.h"
#include "wvol/slice.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

using namespace wvol;
using wvol::test::TestVolume;
using render::SliceAxis;

namespace {

constexpr SliceAxis kAxes[3] = {SliceAxis::kAxial, SliceAxis::kCoronal, SliceAxis::kSagittal};

// An encoded test volume with its geometry, opened.
CompressedVolume open_volume(const VolumeView& view, const EncodeOptions& opt) {
    auto e = encode(view, opt);
    REQUIRE_MESSAGE(e.ok(), e.status().message());
    auto cv = CompressedVolume::from_bytes(e->bytes.data(), e->bytes.size());
    REQUIRE_MESSAGE(cv.ok(), cv.status().message());
    return std::move(cv).value();
}

// A view of t with the given placement.
VolumeView placed(const TestVolume& t, const double spacing[3], const double origin[3], const double direction[9]) {
    VolumeView v = t.view();
    for (int i = 0; i < 3; ++i) v.spacing[i] = spacing[i], v.origin[i] = origin[i];
    for (int i = 0; i < 9; ++i) v.direction[i] = direction[i];
    return v;
}

render::SliceGeometry geometry(const CompressedVolume& cv, SliceAxis axis) {
    auto g = render::slice_geometry(cv.info(), axis);
    REQUIRE_MESSAGE(g.ok(), g.status().message());
    return *g;
}

render::SliceImage slice_of(const CompressedVolume& cv, SliceAxis axis, uint32_t index, int threads = 1) {
    auto s = render::slice(cv, axis, index, threads);
    REQUIRE_MESSAGE(s.ok(), s.status().message());
    return std::move(s).value();
}

bool same(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

// Bit for bit, so that NaN pixels compare equal.
bool identical(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// The decoded voxel that pixel (u, v) of slice k shows with identity direction, derived
// from the convention: axial right +x, down +y, normal +z; coronal right +x, down -z,
// normal +y; sagittal right +y, down -z, normal +x.
uint64_t identity_voxel(const Dims& d, SliceAxis axis, uint32_t u, uint32_t v, uint32_t k) {
    uint32_t x = 0, y = 0, z = 0;
    switch (axis) {
        case SliceAxis::kAxial: x = u, y = v, z = k; break;
        case SliceAxis::kCoronal: x = u, y = k, z = d.z - 1 - v; break;
        case SliceAxis::kSagittal: x = k, y = u, z = d.z - 1 - v; break;
    }
    return (uint64_t(z) * d.y + y) * d.x + x;
}

}  // namespace

TEST_CASE("slices with identity direction are the full decode's planes in radiological orientation") {
    const Dims d{37, 23, 19};  // no axis a multiple of 4 or 16: edge cells and blocks
    const TestVolume t = test::make_volume(VoxelType::kI16, d, 7);
    const double spacing[3] = {0.5, 0.7, 2}, origin[3] = {10, -20, 30};
    const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    const CompressedVolume cv = open_volume(placed(t, spacing, origin, identity), test::lossy(7));
    const TestVolume full = test::decode_all(cv);

    const uint32_t sizes[3][3] = {{d.x, d.y, d.z}, {d.x, d.z, d.y}, {d.y, d.z, d.x}};  // width, height, count
    for (int a = 0; a < 3; ++a) {
        const SliceAxis axis = kAxes[a];
        CAPTURE(std::string(render::slice_axis_name(axis)));
        const render::SliceGeometry g = geometry(cv, axis);
        CHECK_FALSE(g.resampled);
        CHECK(g.width == sizes[a][0]);
        CHECK(g.height == sizes[a][1]);
        CHECK(g.count == sizes[a][2]);
        uint64_t bad = 0, bad_point = 0;
        for (uint32_t k = 0; k < g.count; ++k) {
            const render::SliceImage s = slice_of(cv, axis, k);
            REQUIRE(s.width == g.width);
            REQUIRE(s.height == g.height);
            for (uint32_t v = 0; v < s.height; ++v)
                for (uint32_t u = 0; u < s.width; ++u) {
                    const uint64_t i = identity_voxel(d, axis, u, v, k);
                    bad += s.values[uint64_t(v) * s.width + u] != test::value_at(full, i);
                    // The patient point and the voxel index of the pixel are the voxel's.
                    const uint32_t idx[3] = {uint32_t(i % d.x), uint32_t(i / d.x % d.y), uint32_t(i / d.x / d.y)};
                    const auto p = render::patient_point(g, u, v, k);
                    const auto q = render::voxel_index(g, u, v, k);
                    for (int c = 0; c < 3; ++c)
                        bad_point += std::abs(p[c] - (origin[c] + spacing[c] * idx[c])) > 1e-9 || q[c] != idx[c];
                }
        }
        CHECK(bad == 0);
        CHECK(bad_point == 0);
    }

    // A few pixels spelled out. Axial: image right is the patient's left (+x), down is
    // posterior (+y).
    const auto voxel = [&](uint32_t x, uint32_t y, uint32_t z) {
        return float(test::value_at(full, (uint64_t(z) * d.y + y) * d.x + x));
    };
    const render::SliceImage ax = slice_of(cv, SliceAxis::kAxial, 5);
    CHECK(ax.values[0] == voxel(0, 0, 5));
    CHECK(ax.values[d.x - 1] == voxel(d.x - 1, 0, 5));
    CHECK(ax.values[2 * d.x + 3] == voxel(3, 2, 5));
    // Coronal: the top row is the most superior plane (highest z).
    const render::SliceImage co = slice_of(cv, SliceAxis::kCoronal, 4);
    CHECK(co.values[0] == voxel(0, 4, d.z - 1));
    CHECK(co.values[uint64_t(d.z - 1) * d.x + 6] == voxel(6, 4, 0));
    // Sagittal: right is posterior (+y), the top row superior.
    const render::SliceImage sa = slice_of(cv, SliceAxis::kSagittal, 9);
    CHECK(sa.values[0] == voxel(9, 0, d.z - 1));
    CHECK(sa.values[d.y - 1] == voxel(9, d.y - 1, d.z - 1));
    CHECK(sa.values[uint64_t(2) * d.y + 1] == voxel(9, 1, d.z - 3));

    // Pixel sizes: the voxels' spacing along the shown axes (sagittal pixels 0.7 x 2 mm).
    const render::SliceGeometry gs = geometry(cv, SliceAxis::kSagittal);
    CHECK(gs.right[1] == 0.7);
    CHECK(gs.down[2] == -2.0);
    CHECK(gs.normal[0] == 0.5);
    CHECK(gs.corner[2] == doctest::Approx(origin[2] + 2.0 * (d.z - 1)));
    // A plane decodes only the cells it crosses: one cell layer.
    CHECK(sa.cells_decoded == uint64_t((d.y + 3) / 4) * ((d.z + 3) / 4));
}

TEST_CASE("every signed-permutation direction shows the same patient-frame picture") {
    // Volume A is laid out along the patient axes; B holds the same voxels at the same
    // patient points with index axis c along patient axis perm[c], reversed when sign < 0.
    const Dims da{13, 9, 7};
    const TestVolume a = test::make_volume(VoxelType::kI16, da, 3);
    const double spacing_a[3] = {0.6, 0.9, 1.7}, origin_a[3] = {-4, 8, 15};
    const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    const CompressedVolume cva = open_volume(placed(a, spacing_a, origin_a, identity), test::lossless());
    const uint32_t dims_a[3] = {da.x, da.y, da.z};

    const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
    int cases = 0;
    for (const auto& perm : perms)
        for (int signs = 0; signs < 8; ++signs) {
            CAPTURE(perm[0]);
            CAPTURE(perm[1]);
            CAPTURE(perm[2]);
            CAPTURE(signs);
            uint32_t db[3];
            double spacing[3], origin[3] = {origin_a[0], origin_a[1], origin_a[2]}, direction[9] = {};
            for (int c = 0; c < 3; ++c) {
                const int p = perm[c];
                const double s = (signs >> c & 1) ? -1 : 1;
                db[c] = dims_a[p];
                spacing[c] = spacing_a[p];
                direction[3 * p + c] = s;
                if (s < 0) origin[p] += (db[c] - 1) * spacing[c];
            }
            TestVolume b = test::blank(VoxelType::kI16, Dims{db[0], db[1], db[2]});
            uint64_t i = 0;
            for (uint32_t k = 0; k < db[2]; ++k)
                for (uint32_t j = 0; j < db[1]; ++j)
                    for (uint32_t l = 0; l < db[0]; ++l, ++i) {
                        const uint32_t ib[3] = {l, j, k};
                        uint32_t ia[3];
                        for (int c = 0; c < 3; ++c) ia[perm[c]] = (signs >> c & 1) ? db[c] - 1 - ib[c] : ib[c];
                        const uint64_t at = (uint64_t(ia[2]) * da.y + ia[1]) * da.x + ia[0];
                        std::memcpy(&b.bytes[2 * i], &a.bytes[2 * at], 2);
                    }
            const CompressedVolume cvb = open_volume(placed(b, spacing, origin, direction), test::lossless());
            for (SliceAxis axis : kAxes) {
                CAPTURE(std::string(render::slice_axis_name(axis)));
                const render::SliceGeometry ga = geometry(cva, axis), gb = geometry(cvb, axis);
                CHECK_FALSE(gb.resampled);
                REQUIRE(gb.width == ga.width);
                REQUIRE(gb.height == ga.height);
                REQUIRE(gb.count == ga.count);
                for (int c = 0; c < 3; ++c) {
                    CHECK(gb.corner[c] == doctest::Approx(ga.corner[c]));
                    CHECK(gb.right[c] == ga.right[c]);
                    CHECK(gb.down[c] == ga.down[c]);
                    CHECK(gb.normal[c] == ga.normal[c]);
                }
                uint64_t differ = 0;
                for (uint32_t k = 0; k < ga.count; ++k)
                    differ += slice_of(cva, axis, k).values != slice_of(cvb, axis, k).values;
                CHECK(differ == 0);
            }
            ++cases;
        }
    CHECK(cases == 48);
}

namespace {

// f(p) = g . p + h, exactly reproduced by trilinear interpolation inside the volume.
constexpr double kGrad[3] = {0.7, -1.3, 2.1};
constexpr double kOffset = 5;
double linear(const std::array<double, 3>& p) {
    return kGrad[0] * p[0] + kGrad[1] * p[1] + kGrad[2] * p[2] + kOffset;
}

// A float volume holding the linear field at each voxel's patient point.
TestVolume linear_volume(const Dims& d, const double spacing[3], const double origin[3], const double dir[9]) {
    TestVolume t = test::blank(VoxelType::kF32, d);
    uint64_t i = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x, ++i) {
                const double idx[3] = {x * spacing[0], y * spacing[1], z * spacing[2]};
                std::array<double, 3> p;
                for (int r = 0; r < 3; ++r)
                    p[r] = origin[r] + dir[3 * r] * idx[0] + dir[3 * r + 1] * idx[1] + dir[3 * r + 2] * idx[2];
                t.set(i, float(linear(p)));
            }
    return t;
}

// 30 degrees about z, or the product of rotations about x, y and z (a general direction).
void rotation(bool general, double out[9]) {
    const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
    const double rz[9] = {c, -s, 0, s, c, 0, 0, 0, 1};
    if (!general) {
        std::memcpy(out, rz, sizeof rz);
        return;
    }
    const double cx = std::cos(0.35), sx = std::sin(0.35), cy = std::cos(-0.2), sy = std::sin(-0.2);
    const double rx[9] = {1, 0, 0, 0, cx, -sx, 0, sx, cx}, ry[9] = {cy, 0, sy, 0, 1, 0, -sy, 0, cy};
    double t[9] = {};
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k)
            for (int j = 0; j < 3; ++j) t[3 * r + k] += ry[3 * r + j] * rx[3 * j + k];
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) {
            out[3 * r + k] = 0;
            for (int j = 0; j < 3; ++j) out[3 * r + k] += rz[3 * r + j] * t[3 * j + k];
        }
}

}  // namespace

TEST_CASE("oblique slices resample a linear field exactly at each pixel's patient point") {
    const Dims d{21, 18, 11};
    const double spacing[3] = {0.8, 1.1, 1.5}, origin[3] = {5, -3, 2};
    for (bool general : {false, true}) {
        CAPTURE(general);
        double dir[9];
        rotation(general, dir);
        const TestVolume t = linear_volume(d, spacing, origin, dir);
        const CompressedVolume cv = open_volume(placed(t, spacing, origin, dir), test::lossless());
        const uint64_t all_cells = uint64_t((d.x + 3) / 4) * ((d.y + 3) / 4) * ((d.z + 3) / 4);
        for (SliceAxis axis : kAxes) {
            CAPTURE(std::string(render::slice_axis_name(axis)));
            const render::SliceGeometry g = geometry(cv, axis);
            CHECK(g.resampled);
            // Pixels of the smallest spacing, along the display's patient axes.
            const double len = std::hypot(g.right[0], g.right[1], g.right[2]);
            CHECK(len == doctest::Approx(0.8));
            uint64_t checked = 0, wrong = 0, misplaced = 0;
            for (uint32_t k = 0; k < g.count; k += 3) {
                const render::SliceImage s = slice_of(cv, axis, k);
                // An end slice may touch the volume at an edge between pixel centres only.
                bool any = false;
                for (float x : s.values) any = any || !std::isnan(x);
                CHECK((s.cells_decoded > 0) == any);
                CHECK(s.cells_decoded <= all_cells);
                CHECK(identical(slice_of(cv, axis, k, 2).values, s.values));  // threads change nothing
                for (uint32_t v = 0; v < s.height; ++v)
                    for (uint32_t u = 0; u < s.width; ++u) {
                        const float got = s.values[uint64_t(v) * s.width + u];
                        const auto q = render::voxel_index(g, u, v, k);
                        bool in = true, deep = true;  // inside; inside by a margin
                        const uint32_t n[3] = {d.x, d.y, d.z};
                        for (int c = 0; c < 3; ++c) {
                            in = in && q[c] >= -1e-6 && q[c] <= n[c] - 1 + 1e-6;
                            deep = deep && q[c] >= 1e-3 && q[c] <= n[c] - 1 - 1e-3;
                        }
                        if (std::isnan(got)) {
                            misplaced += deep;
                            continue;
                        }
                        misplaced += !in;
                        ++checked;
                        const double want = linear(render::patient_point(g, u, v, k));
                        wrong += std::abs(got - want) > 1e-4 * (1 + std::abs(want));
                    }
            }
            CHECK(checked > 100);
            CHECK(wrong == 0);
            CHECK(misplaced == 0);
        }
    }
}

TEST_CASE("a slice index out of range, or an unknown axis, is refused") {
    const TestVolume t = test::make_volume(VoxelType::kU8, Dims{10, 12, 14}, 1);
    const double spacing[3] = {1, 1, 1}, origin[3] = {0, 0, 0};
    double oblique[9];
    rotation(false, oblique);
    const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    for (const double* dir : {identity, static_cast<const double*>(oblique)}) {
        const CompressedVolume cv = open_volume(placed(t, spacing, origin, dir), test::lossless());
        for (SliceAxis axis : kAxes) {
            const uint32_t n = geometry(cv, axis).count;
            CHECK(render::slice(cv, axis, n - 1).ok());
            auto bad = render::slice(cv, axis, n);
            REQUIRE_FALSE(bad.ok());
            CHECK(bad.status().code() == ErrorCode::kInvalidArgument);
            CHECK(render::slice(cv, axis, UINT32_MAX).status().code() == ErrorCode::kInvalidArgument);
        }
        CHECK(render::slice(cv, SliceAxis(3), 0).status().code() == ErrorCode::kInvalidArgument);
    }
    // kTooLarge for a plane above kMaxSlicePixels, from the header alone.
    VolumeInfo big;
    big.dims = Dims{1u << 16, 1u << 16, 4};
    auto g = render::slice_geometry(big, SliceAxis::kAxial);
    REQUIRE_FALSE(g.ok());
    CHECK(g.status().code() == ErrorCode::kTooLarge);
    CHECK(render::slice_geometry(big, SliceAxis::kCoronal).ok());
}

namespace {

// Brute force: the level-2 decode, each cell weighted by its voxels inside the volume.
std::vector<uint64_t> cell_average_histogram(const CompressedVolume& cv, double lo, double hi, uint32_t bins,
                                             uint64_t& nan_voxels) {
    const Dims c = cv.dims_at_level(2), d = cv.info().dims;
    TestVolume avg{cv.info().type, c, std::vector<uint8_t>(c.count() * voxel_size(cv.info().type))};
    REQUIRE(cv.decode(avg.bytes.data(), avg.bytes.size(), 1, 2).ok());
    std::vector<uint64_t> counts(bins);
    nan_voxels = 0;
    uint64_t i = 0;
    for (uint32_t z = 0; z < c.z; ++z)
        for (uint32_t y = 0; y < c.y; ++y)
            for (uint32_t x = 0; x < c.x; ++x, ++i) {
                const uint64_t w = uint64_t(std::min(4u, d.x - 4 * x)) * std::min(4u, d.y - 4 * y) *
                                   std::min(4u, d.z - 4 * z);
                const double a = test::value_at(avg, i);
                if (std::isnan(a)) {
                    nan_voxels += w;
                    continue;
                }
                const double b = std::floor((a - lo) / (hi - lo) * bins);
                counts[size_t(std::clamp(b, 0.0, double(bins - 1)))] += w;
            }
    return counts;
}

void check_histogram(const CompressedVolume& cv, uint32_t bins) {
    auto h = render::histogram(cv, bins);
    REQUIRE_MESSAGE(h.ok(), h.status().message());
    const Dims g = cv.info().block_grid;
    double lo = INFINITY, hi = -INFINITY;
    for (uint32_t z = 0; z < g.z; ++z)
        for (uint32_t y = 0; y < g.y; ++y)
            for (uint32_t x = 0; x < g.x; ++x) {
                if (std::isfinite(cv.block_min(x, y, z))) lo = std::min(lo, double(cv.block_min(x, y, z)));
                if (std::isfinite(cv.block_max(x, y, z))) hi = std::max(hi, double(cv.block_max(x, y, z)));
            }
    CHECK(h->lo == lo);
    CHECK(h->hi == hi);
    REQUIRE(h->counts.size() == bins);
    uint64_t nan_voxels = 0;
    CHECK(h->counts == cell_average_histogram(cv, lo, hi, bins, nan_voxels));
    uint64_t sum = 0;
    for (uint64_t n : h->counts) sum += n;
    CHECK(sum + nan_voxels == cv.info().dims.count());
}

}  // namespace

TEST_CASE("the histogram counts cell averages by their voxels inside the volume") {
    SUBCASE("i16, lossy, odd sizes (edge cells count fewer voxels)") {
        const TestVolume t = test::make_volume(VoxelType::kI16, Dims{37, 23, 35}, 11);
        const CompressedVolume cv = open_volume(t.view(), test::lossy(7));
        check_histogram(cv, 256);
        check_histogram(cv, 7);
        check_histogram(cv, 1);
    }
    SUBCASE("f32 with NaN cells: they are left out of the counts") {
        TestVolume t = test::make_volume(VoxelType::kF32, Dims{30, 17, 20}, 5);
        for (uint64_t i = 0; i < t.dims.count(); i += 997) t.set(i, std::numeric_limits<float>::quiet_NaN());
        const CompressedVolume cv = open_volume(t.view(), test::lossy(7));
        auto h = render::histogram(cv, 64);
        REQUIRE(h.ok());
        uint64_t sum = 0;
        for (uint64_t n : h->counts) sum += n;
        CHECK(sum < t.dims.count());  // the NaN cells are out
        CHECK(sum > 0);
        check_histogram(cv, 64);
    }
    SUBCASE("a constant volume puts everything in the first bin") {
        TestVolume t = test::blank(VoxelType::kU8, Dims{9, 9, 9});
        std::fill(t.bytes.begin(), t.bytes.end(), uint8_t(42));
        const CompressedVolume cv = open_volume(t.view(), test::lossless());
        auto h = render::histogram(cv, 16);
        REQUIRE(h.ok());
        CHECK(h->lo == 42);
        CHECK(h->hi == 42);
        CHECK(h->counts[0] == 729);
    }
    SUBCASE("bins outside 1..2^20 are refused") {
        const TestVolume t = test::make_volume(VoxelType::kU8, Dims{8, 8, 8}, 2);
        const CompressedVolume cv = open_volume(t.view(), test::lossless());
        CHECK(render::histogram(cv, 0).status().code() == ErrorCode::kInvalidArgument);
        CHECK(render::histogram(cv, (1u << 20) + 1).status().code() == ErrorCode::kInvalidArgument);
    }
}

namespace {

// Slices first, middle and last of each axis agree with the full decode of a real scan.
void check_real_slices(const std::string& name, const EncodeOptions& opt) {
    auto path = test::data_file(name);
    if (!path) return;
    auto vol = io::read_volume(*path, std::nullopt);
    REQUIRE_MESSAGE(vol.ok(), vol.status().message());
    const CompressedVolume cv = open_volume(vol->view(), opt);
    const TestVolume full = test::decode_all(cv);
    const Dims d = cv.info().dims;
    for (SliceAxis axis : kAxes) {
        CAPTURE(std::string(render::slice_axis_name(axis)));
        const render::SliceGeometry g = geometry(cv, axis);
        REQUIRE_FALSE(g.resampled);  // these scans have the identity direction
        for (uint32_t k : {0u, g.count / 2, g.count - 1}) {
            CAPTURE(k);
            const render::SliceImage s = slice_of(cv, axis, k, 2);
            uint64_t bad = 0;
            for (uint32_t v = 0; v < s.height; ++v)
                for (uint32_t u = 0; u < s.width; ++u)
                    bad += !same(s.values[uint64_t(v) * s.width + u],
                                 test::value_at(full, identity_voxel(d, axis, u, v, k)));
            CHECK(bad == 0);
        }
    }
    check_histogram(cv, 256);
}

}  // namespace

TEST_SUITE("data") {
    TEST_CASE("headsq: slices agree with the full decode") { check_real_slices("headsq.nrrd", test::lossy(7)); }

    TEST_CASE("vhm_head: slices at keep 7 agree with the full decode") {
        check_real_slices("vhm_head.nhdr", test::lossy(7));
    }
}
