// Levels of detail in the renderer (RenderOptions::lod): level 0 through the level-of-detail
// path is the plain render, coarse levels reproduce what averages can, the automatic choice
// decodes less on small images within its budget, and mixed levels leave no cracks.
#include <doctest/doctest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "budget_check.h"
#include "test_util.h"
#include "wvol/block_grid.h"
#include "wvol/image_io.h"
#include "wvol/render.h"
#include "wvol/wvol.h"

namespace wvol::test {
namespace {

using render::Camera;
using render::Image;
using render::RenderOptions;
using render::RenderStats;
using render::TransferFunction;

// A volume whose voxel at distance s from the centre holds value(s), of type T.
template <class T, class Value>
TestVolume radial(VoxelType type, Dims d, Value value) {
    TestVolume t = blank(type, d);
    uint64_t i = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x, ++i) {
                const double dx = x - (d.x - 1) / 2.0, dy = y - (d.y - 1) / 2.0, dz = z - (d.z - 1) / 2.0;
                t.set<T>(i, value(std::sqrt(dx * dx + dy * dy + dz * dz)));
            }
    return t;
}

// A ball of radius `r` voxels with a smooth radial falloff (1000 at the centre, 0 at the
// surface, negative outside), the kind of field coarse levels can approximate.
TestVolume soft_ball(Dims d, double r) {
    return radial<int16_t>(VoxelType::kI16, d,
                           [&](double s) { return int16_t(std::clamp(1000 * (1 - s / r), -1000.0, 1000.0)); });
}

TransferFunction surface_tf(double from) {
    TransferFunction tf;
    tf.name = "surface";
    tf.color = {{-1000, 0.9, 0.8, 0.7}, {1000, 1, 1, 1}};
    tf.opacity = {{from, 0}, {from + 100, 0.6}};
    tf.shade = true;
    return tf;
}

CompressedVolume compress(const TestVolume& v, double keep) {
    EncodeOptions eo;
    eo.keep_percent = keep;
    auto enc = encode(v.view(), eo);
    REQUIRE_MESSAGE(enc.ok(), enc.status().message());
    auto cv = CompressedVolume::from_bytes(enc->bytes.data(), enc->bytes.size());
    REQUIRE_MESSAGE(cv.ok(), cv.status().message());
    return std::move(cv).value();
}

Image must(Result<Image> im) {
    REQUIRE_MESSAGE(im.ok(), im.status().message());
    return std::move(im).value();
}

TEST_CASE("lod: level 0 through the level-of-detail path equals the plain render bit for bit") {
    const Dims d{70, 50, 45};
    const CompressedVolume cv = compress(soft_ball(d, 20), 7);
    const double sp[3] = {1, 1, 1};
    const Camera cam = render::camera_orbit({d, sp}, 25, 15);
    RenderOptions o;
    o.width = 80;
    o.height = 60;
    o.tile = 16;
    o.threads = 1;  // per-thread caches: decode counts depend on how tiles are shared
    RenderStats plain, via_auto;
    const Image a = must(render::render(cv, cam, surface_tf(0), o, &plain));
    // A budget no averaged voxel meets: every block at level 0 by the auto path's plan.
    o.lod = render::kLodAuto;
    o.lod_error = 1e-6;
    const Image b = must(render::render(cv, cam, surface_tf(0), o, &via_auto));
    CHECK(via_auto.blocks_at_level[1] + via_auto.blocks_at_level[2] == 0);
    CHECK(via_auto.blocks_decoded > 0);
    REQUIRE(a.rgba.size() == b.rgba.size());
    CHECK(std::memcmp(a.rgba.data(), b.rgba.data(), a.rgba.size() * sizeof(float)) == 0);
    CHECK(plain.coefficients_decoded == via_auto.coefficients_decoded);
}

TEST_CASE("lod: coarse levels reproduce a linear field exactly, across block faces") {
    // Averages of a linear field are its values at the groups' centres, and their trilinear
    // blend is the field again: levels 1 and 2 must give the level-0 image wherever the
    // samples lie away from the volume's faces (there the averages are clamped). Blocks on
    // both sides of every interior face are used, so a wrong neighbour in the blend shows.
    const Dims d{64, 64, 64};
    TestVolume v = blank(VoxelType::kF32, d);
    uint64_t i = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x, ++i) v.set<float>(i, float(40 * z + 0.5 * x + 0.25 * y));
    TransferFunction tf;
    tf.name = "band";
    tf.color = {{0, 0.2, 0.5, 1}, {2600, 1, 0.6, 0.2}};
    // Visible for z in about 8 .. 55 only: samples near the z faces show nothing.
    tf.opacity = {{300, 0}, {320, 0.02}, {2200, 0.05}, {2220, 0}};
    tf.shade = true;
    Camera cam;
    cam.orthographic = true;
    cam.eye = {31.5, 31.5, -100};
    cam.at = {31.5, 31.5, 0};
    cam.up = {0, 1, 0};
    cam.ortho_half_height = 15;  // the middle: no ray near the x and y faces
    RenderOptions o;
    o.width = o.height = 40;
    o.tile = 16;
    o.ert_threshold = 2;
    // Values and gradients are linear between a coarse block's reconstructions; where the
    // TF is smooth one classification stands for a segment's steps, which differs from
    // compositing them one by one by a few 1e-3 at most (at step 1 along the grid, where the
    // segments fall alike, not at all). Askew views and longer steps cut segments at faces.
    for (const double step : {1.0, 2.5}) {
        for (const bool askew : {false, true}) {
            Camera c = cam;
            if (askew) c.eye = {25, 38, -100};
            o.step = step;
            o.lod = 0;
            const Image ref = must(render::render(v.view(), c, tf, o));
            for (int level : {1, 2}) {
                o.lod = level;
                RenderStats st;
                const Image im = must(render::render(v.view(), c, tf, o, &st));
                INFO("step ", step, ", askew ", askew, ", level ", level);
                CHECK(st.blocks_at_level[level] > 0);
                CHECK(st.samples_at_level[level] > 0);
                CHECK(render::image_psnr(ref, im) >= (step == 1 && !askew ? 70 : 50));
            }
        }
    }
    o.step = 1;
    // The check can fail: a non-linear field is not reproduced.
    TestVolume bumpy = soft_ball(d, 25);
    o.lod = 0;
    const Image bref = must(render::render(bumpy.view(), cam, surface_tf(0), o));
    o.lod = 2;
    CHECK(render::image_psnr(bref, must(render::render(bumpy.view(), cam, surface_tf(0), o))) < 70);
}

TEST_CASE("lod: auto on a tiny image decodes less and stays within its budget") {
    const Dims d{96, 96, 96};
    const CompressedVolume cv = compress(soft_ball(d, 40), 7);
    const double sp[3] = {1, 1, 1};
    const TransferFunction tf = surface_tf(200);
    for (uint32_t size : {24u, 40u}) {
        const Camera cam = render::camera_orbit({d, sp}, 30, 20);
        RenderOptions o;
        o.width = o.height = size;
        o.tile = 16;
        o.threads = 1;
        RenderStats full, lod;
        const Image ref = must(render::render(cv, cam, tf, o, &full));
        o.lod = render::kLodAuto;
        o.lod_error = 1;
        const Image im = must(render::render(cv, cam, tf, o, &lod));
        INFO("size ", size, ": coefficients ", lod.coefficients_decoded, " against ", full.coefficients_decoded,
             ", blocks at levels 1/2: ", lod.blocks_at_level[1], "/", lod.blocks_at_level[2], ", PSNR ",
             render::image_psnr(ref, im));
        CHECK(lod.blocks_at_level[1] + lod.blocks_at_level[2] > 0);
        // Fewer cells of voxels, and less decode work in all: a level-2 cell is one
        // coefficient (auto decodes more of those than level 0 decodes cells of voxels,
        // since a coarse block blends its neighbours' averages too).
        CHECK(lod.cells_at_level[0] < full.cells_decoded);
        CHECK(lod.coefficients_decoded < full.coefficients_decoded);
        // Within the budget: no averaged voxel wider than a pixel, and an image that differs
        // from the full-resolution one by detail below a pixel only.
        CHECK(lod.lod_footprint_px <= 1.0);
        CHECK(lod.lod_footprint_px > 0.0);
        CHECK(render::image_psnr(ref, im) >= 30);
    }
    // Over budget, forcing level 2 on a larger image costs accuracy that auto keeps.
    const Camera cam = render::camera_orbit({d, sp}, 30, 20);
    RenderOptions o;
    o.width = o.height = 160;
    o.ert_threshold = 2;  // no early termination: every step of every ray
    const Image ref = must(render::render(cv, cam, tf, o));
    o.lod = render::kLodAuto;
    const double auto_psnr = render::image_psnr(ref, must(render::render(cv, cam, tf, o)));
    o.lod = 2;
    const double forced_psnr = render::image_psnr(ref, must(render::render(cv, cam, tf, o)));
    CHECK(forced_psnr < auto_psnr);
}

TEST_CASE("lod: blocks at different levels leave no cracks") {
    // Close perspective: near blocks at level 0, far ones coarser. An opaque ball must stay
    // opaque wherever the full-resolution image is opaque well inside its silhouette.
    const Dims d{128, 128, 128};
    TestVolume v = soft_ball(d, 60);
    const CompressedVolume cv = compress(v, 10);
    Camera cam;
    cam.eye = {63.5, -40, 63.5};
    cam.at = {63.5, 63.5, 63.5};
    cam.up = {0, 0, 1};
    cam.fov_deg = 50;
    RenderOptions o;
    o.width = o.height = 96;
    o.tile = 16;
    TransferFunction tf = surface_tf(100);
    tf.opacity = {{100, 0}, {150, 1}};
    const Image ref = must(render::render(cv, cam, tf, o));
    o.lod = render::kLodAuto;
    // A budget between the near and the far blocks' footprints.
    o.lod_error = 5;
    RenderStats st;
    const Image im = must(render::render(cv, cam, tf, o, &st));
    INFO("blocks at levels 0/1/2: ", st.blocks_at_level[0], "/", st.blocks_at_level[1], "/", st.blocks_at_level[2]);
    CHECK(int(st.blocks_at_level[0] > 0) + int(st.blocks_at_level[1] > 0) + int(st.blocks_at_level[2] > 0) >= 2);
    // Pixels opaque in `ref` with all their neighbours, and how many of those `im` leaves
    // less than opaque.
    auto cracks_in = [&](const Image& im, uint64_t& interior) {
        uint64_t cracks = 0;
        interior = 0;
        for (uint32_t y = 1; y + 1 < o.height; ++y)
            for (uint32_t x = 1; x + 1 < o.width; ++x) {
                bool inside = true;
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx)
                        inside = inside && ref.rgba[(size_t(y + dy) * o.width + x + dx) * 4 + 3] > 0.98f;
                if (!inside) continue;
                ++interior;
                cracks += im.rgba[(size_t(y) * o.width + x) * 4 + 3] < 0.9f;
            }
        return cracks;
    };
    uint64_t interior = 0;
    CHECK(cracks_in(im, interior) == 0);
    CHECK(interior > 1000);
    // Nor do coarse levels alone: their cell culling must keep every cell a sample reads.
    for (int level : {1, 2}) {
        o.lod = level;
        const Image coarse = must(render::render(cv, cam, tf, o));
        const uint64_t holes = cracks_in(coarse, interior);
        INFO("level ", level);
        CHECK(holes == 0);
    }
}

// A ball with a sharp surface (a 1-voxel tanh edge, 1000 inside, 0 outside): coarse levels
// blur it, so a level change at a block face moves the surface, and the shading shows it.
TestVolume sharp_ball(Dims d, double r) {
    return radial<float>(VoxelType::kF32, d, [&](double s) { return float(500 - 500 * std::tanh(s - r)); });
}

// The largest difference (any of r, g, b) between horizontal or vertical neighbours among
// pixels whose 9x9 neighbourhood is opaque in both images: steps inside the ball's disc,
// where a seam shows as a line, away from its silhouette (which coarse levels move).
double max_interior_step(const Image& im, const Image& mask) {
    constexpr int kMargin = 4;
    const uint32_t w = im.width, h = im.height;
    auto opaque = [&](uint32_t x, uint32_t y) {
        for (int dy = -kMargin; dy <= kMargin; ++dy)
            for (int dx = -kMargin; dx <= kMargin; ++dx) {
                const size_t i = (size_t(y + dy) * w + x + dx) * 4 + 3;
                if (mask.rgba[i] < 0.98f || im.rgba[i] < 0.98f) return false;
            }
        return true;
    };
    double worst = 0;
    for (uint32_t y = kMargin; y + kMargin + 1 < h; ++y)
        for (uint32_t x = kMargin; x + kMargin + 1 < w; ++x) {
            if (!opaque(x, y) || !opaque(x + 1, y) || !opaque(x, y + 1)) continue;
            const float* p = &im.rgba[(size_t(y) * w + x) * 4];
            for (int c = 0; c < 3; ++c)
                worst = std::max({worst, double(std::fabs(p[c] - p[4 + c])),
                                  double(std::fabs(p[c] - p[size_t(w) * 4 + c]))});
        }
    return worst;
}

// With WVOL_TEST_IMAGES set to a folder, `im` as a PNG there (for looking at a seam).
void keep_image(const std::string& name, const Image& im) {
    const char* dir = std::getenv("WVOL_TEST_IMAGES");
    if (!dir || !*dir) return;
    const Status st = io::write_rgba_image(std::string(dir) + "/" + name + ".png", im.width, im.height,
                                           im.rgba.data(), true);
    CHECK_MESSAGE(st.ok(), st.message());
}

TEST_CASE("lod: blocks forced to alternate levels leave no seam at their faces") {
    // A 3D checkerboard of two levels: every face of the ball's blocks joins them. Each level
    // alone renders a smooth disc; a seam is a step in the shading where the levels meet,
    // larger than any step either level's image has alone (the design before the join had
    // 0.34 against 0.14 at levels 0 and 2).
    const Dims d{64, 64, 64};
    const TestVolume v = sharp_ball(d, 26);
    const double sp[3] = {1, 1, 1};
    const Camera cam = render::camera_orbit({d, sp}, 30, 20);
    TransferFunction tf;
    tf.name = "ball";
    tf.color = {{0, 0.9, 0.8, 0.7}, {1000, 0.9, 0.8, 0.7}};
    tf.opacity = {{400, 0}, {600, 1}};
    RenderOptions o;
    o.width = o.height = 160;
    o.ert_threshold = 2;  // no early termination: every step of every ray
    o.tile = 16;
    const BlockGrid g(d);
    auto render_at = [&](auto level_of) {
        RenderOptions lo = o;
        lo.lod_blocks.resize(g.count());
        for (uint64_t b = 0; b < g.count(); ++b) lo.lod_blocks[b] = uint8_t(level_of(g.coords(b)));
        return must(render::render(v.view(), cam, tf, lo));
    };
    const Image level0 = must(render::render(v.view(), cam, tf, o));
    double alone[3];
    for (int l = 0; l < 3; ++l) {
        const Image im = render_at([&](GridCoord) { return l; });
        alone[l] = max_interior_step(im, level0);
        keep_image("seam-level" + std::to_string(l), im);
    }
    for (const auto& levels : {std::pair{0, 1}, std::pair{0, 2}, std::pair{1, 2}}) {
        const int fine = levels.first, coarse = levels.second;  // not bindings: clang 14 cannot capture those
        const Image mixed = render_at([&](GridCoord c) { return (c.x + c.y + c.z) % 2 ? coarse : fine; });
        keep_image("seam-levels" + std::to_string(fine) + std::to_string(coarse), mixed);
        const double step = max_interior_step(mixed, level0), smooth = std::max(alone[fine], alone[coarse]);
        INFO("levels ", fine, " and ", coarse, ": largest step ", step, " against ", smooth, " alone");
        CHECK(step <= 1.15 * smooth);
    }
}

TEST_CASE("lod: a frame time budget coarsens while frames run over it and refines when they fit") {
    // Close up in perspective, so blocks' footprints spread over a range: the budget can
    // coarsen some and keep others.
    const Dims d{128, 128, 128};
    const CompressedVolume cv = compress(soft_ball(d, 60), 10);
    Camera cam;
    cam.eye = {63.5, -110, 120};
    cam.at = {63.5, 63.5, 63.5};
    cam.up = {0, 0, 1};
    cam.fov_deg = 40;
    // Translucent: rays cross the whole ball, so a frame's time is its samples'.
    TransferFunction tf = surface_tf(100);
    tf.opacity = {{0, 0}, {1000, 0.03}};
    render::VolumeRenderer r(cv);
    RenderOptions o;
    o.width = o.height = 160;
    o.ert_threshold = 2;  // no early termination: every step of every ray
    o.tile = 16;
    o.threads = 2;
    check_frame_budget(r, cam, tf, o);
}

TEST_CASE("lod: bad level-of-detail options are errors") {
    const Dims d{20, 20, 20};
    const CompressedVolume cv = compress(soft_ball(d, 8), 7);
    const double sp[3] = {1, 1, 1};
    const Camera cam = render::camera_orbit({d, sp}, 0, 0);
    RenderOptions o;
    o.width = o.height = 16;
    o.lod = 3;
    CHECK(!render::render(cv, cam, surface_tf(0), o).ok());
    o.lod = render::kLodAuto;
    o.lod_error = 0;
    CHECK(!render::render(cv, cam, surface_tf(0), o).ok());
    o.lod_error = 1;
    o.method = render::Method::kRayOrder;
    CHECK(!render::render(cv, cam, surface_tf(0), o).ok());
}

}  // namespace
}  // namespace wvol::test
