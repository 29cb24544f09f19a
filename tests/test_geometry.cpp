// The renderer in the patient frame: a volume stored mirrored, with its axes permuted or
// rotated, or moved by its origin, renders the same picture as the same anatomy stored
// plainly (the index grid is not what is shown), and a sheared direction still projects
// its blocks where its rays go.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "test_util.h"
#include "wvol/render.h"
#include "wvol/wvol.h"

namespace wvol::test {
namespace {

using render::Camera;
using render::Image;
using render::RenderOptions;
using render::TransferFunction;

// A volume with its placement: what the tests restage.
struct Placed {
    TestVolume t;
    double spacing[3] = {1, 1, 1};
    double origin[3] = {0, 0, 0};
    double direction[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    VolumeView view() const {
        VolumeView v = t.view();
        std::copy(spacing, spacing + 3, v.spacing);
        std::copy(origin, origin + 3, v.origin);
        std::copy(direction, direction + 9, v.direction);
        return v;
    }
};

int16_t voxel_of(const TestVolume& t, uint32_t x, uint32_t y, uint32_t z) {
    int16_t v;
    std::memcpy(&v, &t.bytes[2 * ((uint64_t(z) * t.dims.y + y) * t.dims.x + x)], 2);
    return v;
}

// Anatomy that no flip, turn or swap of axes maps onto itself: two blobs of different
// size and value off every symmetry plane, on a faint ramp, in a box of unequal sides.
Placed patient() {
    Placed p;
    p.t = blank(VoxelType::kI16, {37, 30, 26});
    p.spacing[0] = 1.0, p.spacing[1] = 1.25, p.spacing[2] = 0.8;
    uint64_t i = 0;
    for (uint32_t z = 0; z < p.t.dims.z; ++z)
        for (uint32_t y = 0; y < p.t.dims.y; ++y)
            for (uint32_t x = 0; x < p.t.dims.x; ++x, ++i) {
                const double px = x * p.spacing[0], py = y * p.spacing[1], pz = z * p.spacing[2];
                auto r2 = [&](double cx, double cy, double cz) {
                    return (px - cx) * (px - cx) + (py - cy) * (py - cy) + (pz - cz) * (pz - cz);
                };
                double v = 10.0 * x + 5.0 * z;  // a faint fog, denser to the left
                if (r2(26, 12, 13) < 36) v = 1000;
                if (r2(10, 24, 7) < 16) v = 1600;
                p.t.set<int16_t>(i, int16_t(v));
            }
    return p;
}

// The same anatomy stored on another grid: `dims`, `spacing`, `origin` and `direction` for
// the new index axes; each new voxel copies the plain volume's voxel at its patient point
// (which must be one of the plain volume's voxel centres).
Placed restage(const Placed& plain, Dims dims, const double spacing[3], const double origin[3],
               const double direction[9]) {
    Placed p;
    p.t = blank(VoxelType::kI16, dims);
    std::copy(spacing, spacing + 3, p.spacing);
    std::copy(origin, origin + 3, p.origin);
    std::copy(direction, direction + 9, p.direction);
    const uint32_t lim[3] = {plain.t.dims.x, plain.t.dims.y, plain.t.dims.z};
    uint64_t i = 0, off_grid = 0;
    for (uint32_t k = 0; k < dims.z; ++k)
        for (uint32_t j = 0; j < dims.y; ++j)
            for (uint32_t n = 0; n < dims.x; ++n, ++i) {
                const double a[3] = {n * spacing[0], j * spacing[1], k * spacing[2]};
                uint32_t at[3];
                for (int r = 0; r < 3; ++r) {
                    const double pr = origin[r] + direction[3 * r] * a[0] + direction[3 * r + 1] * a[1] +
                                      direction[3 * r + 2] * a[2];
                    const double q = std::round(pr / plain.spacing[r]);
                    off_grid += std::abs(pr / plain.spacing[r] - q) > 1e-9 || q < 0 || q >= lim[r];
                    at[r] = uint32_t(std::clamp(q, 0.0, double(lim[r] - 1)));
                }
                p.t.set<int16_t>(i, voxel_of(plain.t, at[0], at[1], at[2]));
            }
    REQUIRE_MESSAGE(off_grid == 0, "the restaged grid must cover the plain one's voxel centres");
    return p;
}

TransferFunction tissue() {
    TransferFunction tf;
    tf.name = "test";
    tf.color = {{0, 0.2, 0.3, 0.9}, {1000, 1, 0.6, 0.3}, {1600, 1, 1, 1}};
    tf.opacity = {{0, 0}, {700, 0.02}, {900, 0.6}, {1600, 0.9}};
    tf.shade = true;
    return tf;
}

RenderOptions small_image() {
    RenderOptions o;
    o.width = 72;
    o.height = 64;
    o.tile = 16;
    o.threads = 2;
    return o;
}

Image must_render(const VolumeView& v, const Camera& c, const RenderOptions& o = small_image()) {
    auto im = render::render(v, c, tissue(), o);
    REQUIRE_MESSAGE(im.ok(), im.status().message());
    return std::move(im).value();
}

Image must_render(const CompressedVolume& v, const Camera& c, const RenderOptions& o = small_image()) {
    auto im = render::render(v, c, tissue(), o);
    REQUIRE_MESSAGE(im.ok(), im.status().message());
    return std::move(im).value();
}

bool has_content(const Image& im) {
    return std::count_if(im.rgba.begin(), im.rgba.end(), [](float f) { return f > 0.05f; }) > 200;
}

// The cameras the views give, both perspective and orthographic, for `g`.
std::vector<Camera> cameras(const render::VolumeGeometry& g) {
    std::vector<Camera> c;
    c.push_back(render::camera_view(g, "front").value());
    c.push_back(render::camera_view(g, "left", 30, true).value());
    c.push_back(render::camera_orbit(g, 35, 20));
    c.push_back(render::camera_orbit(g, -120, -30, 25, true));
    return c;
}

// `stored` shows the plain volume's picture from every camera, through the raw and the
// lossless compressed paths; the picture of stored's voxels taken at the default placement
// (the index grid) does not.
void check_same_patient(const Placed& plain, const Placed& stored) {
    const VolumeView pv = plain.view(), sv = stored.view();
    VolumeView grid = sv;  // the stored voxels as if the index axes were the patient's
    std::fill(grid.origin, grid.origin + 3, 0.0);
    std::copy(plain.direction, plain.direction + 9, grid.direction);
    auto enc = encode(sv, lossless());
    REQUIRE(enc.ok());
    auto cv = CompressedVolume::from_bytes(enc->bytes.data(), enc->bytes.size());
    REQUIRE(cv.ok());
    const std::vector<Camera> plain_cams = cameras(pv), stored_cams = cameras(cv->info());
    const std::vector<Camera> grid_cams = cameras(grid);
    for (size_t c = 0; c < plain_cams.size(); ++c) {
        INFO("camera ", c);
        // The views frame the patient, so both volumes get the same camera.
        CHECK(plain_cams[c].at.x == doctest::Approx(stored_cams[c].at.x));
        CHECK(plain_cams[c].at.y == doctest::Approx(stored_cams[c].at.y));
        CHECK(plain_cams[c].at.z == doctest::Approx(stored_cams[c].at.z));
        CHECK(plain_cams[c].eye.y == doctest::Approx(stored_cams[c].eye.y));
        const Image want = must_render(pv, plain_cams[c]);
        REQUIRE(has_content(want));
        CHECK(render::image_psnr(want, must_render(sv, plain_cams[c])) > 60);
        CHECK(render::image_psnr(want, must_render(*cv, plain_cams[c])) > 60);
        // Not a check that cannot fail: the index grid's own picture differs (least for
        // a mirror along the line of sight, which only turns the depth order round).
        CHECK(render::image_psnr(want, must_render(grid, grid_cams[c])) < 50);
    }
}

TEST_CASE("patient frame: a mirrored x axis renders the patient, not the index grid") {
    const Placed plain = patient();
    const Dims d = plain.t.dims;
    // Index x runs towards the patient's right (-x), from the left edge.
    const double origin[3] = {(d.x - 1) * plain.spacing[0], 0, 0};
    const double flip[9] = {-1, 0, 0, 0, 1, 0, 0, 0, 1};
    check_same_patient(plain, restage(plain, d, plain.spacing, origin, flip));
}

TEST_CASE("patient frame: permuted index axes (x and y swapped) render the patient") {
    const Placed plain = patient();
    const Dims d = plain.t.dims;
    // Index axis 0 runs along patient y, axis 1 along patient x: a reflection, det -1.
    const double spacing[3] = {plain.spacing[1], plain.spacing[0], plain.spacing[2]};
    const double origin[3] = {0, 0, 0};
    const double swap[9] = {0, 1, 0, 1, 0, 0, 0, 0, 1};
    check_same_patient(plain, restage(plain, {d.y, d.x, d.z}, spacing, origin, swap));
}

TEST_CASE("patient frame: a direction turned 90 degrees renders the patient") {
    const Placed plain = patient();
    const Dims d = plain.t.dims;
    SUBCASE("about z") {
        // Index axis 0 along patient +y, axis 1 along -x (from the patient's left edge).
        const double spacing[3] = {plain.spacing[1], plain.spacing[0], plain.spacing[2]};
        const double origin[3] = {(d.x - 1) * plain.spacing[0], 0, 0};
        const double turn[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};
        check_same_patient(plain, restage(plain, {d.y, d.x, d.z}, spacing, origin, turn));
    }
    SUBCASE("about x, then the front view looks along index z") {
        // Index axis 1 along patient +z, axis 2 along -y (from the posterior edge).
        const double spacing[3] = {plain.spacing[0], plain.spacing[2], plain.spacing[1]};
        const double origin[3] = {0, (d.y - 1) * plain.spacing[1], 0};
        const double turn[9] = {1, 0, 0, 0, 0, -1, 0, 1, 0};
        check_same_patient(plain, restage(plain, {d.x, d.z, d.y}, spacing, origin, turn));
    }
}

TEST_CASE("patient frame: moving the origin and the camera together leaves the image") {
    const Placed plain = patient();
    Placed moved = plain;
    const double shift[3] = {-312.5, 87.25, 1040};
    std::copy(shift, shift + 3, moved.origin);
    for (const Camera& c : cameras(plain.view())) {
        Camera m = c;
        m.eye = {c.eye.x + shift[0], c.eye.y + shift[1], c.eye.z + shift[2]};
        m.at = {c.at.x + shift[0], c.at.y + shift[1], c.at.z + shift[2]};
        const Image want = must_render(plain.view(), c);
        CHECK(render::image_psnr(want, must_render(moved.view(), m)) > 60);
        // The origin is not ignored: the unmoved camera looks past the moved volume.
        CHECK(render::image_psnr(want, must_render(moved.view(), c)) < 30);
    }
    // The named views follow the origin.
    const Camera a = render::camera_view(plain.view(), "front").value();
    const Camera b = render::camera_view(moved.view(), "front").value();
    CHECK(b.at.x == doctest::Approx(a.at.x + shift[0]));
    CHECK(b.at.y == doctest::Approx(a.at.y + shift[1]));
    CHECK(b.at.z == doctest::Approx(a.at.z + shift[2]));
    CHECK(b.eye.y - b.at.y == doctest::Approx(a.eye.y - a.at.y));
}

TEST_CASE("patient frame: a sheared direction projects blocks where its rays go") {
    // Columns of unit length, not orthogonal (a gantry-tilt-like shear of y into z): the
    // object-order renderer culls blocks by their projection, the ray-order reference
    // culls nothing, so they agree only if the projection is that of the rays.
    Placed p = patient();
    const double c = std::cos(0.35), s = std::sin(0.35);
    const double shear[9] = {1, 0, 0, 0, c, 0, 0, s, 1};
    std::copy(shear, shear + 9, p.direction);
    p.origin[0] = 40, p.origin[1] = -25, p.origin[2] = 300;
    RenderOptions o = small_image();
    for (const Camera& cam : cameras(p.view())) {
        RenderOptions r = o;
        r.method = render::Method::kRayOrder;
        const Image ray = must_render(p.view(), cam, r);
        REQUIRE(has_content(ray));
        CHECK(render::image_psnr(ray, must_render(p.view(), cam, o)) > 45);
    }
}

TEST_CASE("patient frame: a singular direction is an error") {
    Placed p = patient();
    const double flat[9] = {1, 0, 0, 0, 1, 0, 0, 0, 0};
    std::copy(flat, flat + 9, p.direction);
    auto im = render::render(p.view(), render::camera_view(patient().view(), "front").value(), tissue(),
                             small_image());
    REQUIRE(!im.ok());
    CHECK(im.status().code() == ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace wvol::test
