// Levels of detail in the renderer (RenderOptions::lod): level 0 through the level-of-detail
// path is the plain render, coarse levels reproduce what averages can, the automatic choice
// decodes less on small images within its budget, and mixed levels leave no cracks.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>

#include "test_util.h"
#include "wvol/render.h"
#include "wvol/wvol.h"

namespace wvol::test {
namespace {

using render::Camera;
using render::Image;
using render::RenderOptions;
using render::RenderStats;
using render::TransferFunction;

// A ball of radius `r` voxels with a smooth radial falloff (1000 at the centre, 0 at the
// surface, negative outside), the kind of field coarse levels can approximate.
TestVolume soft_ball(Dims d, double r) {
    TestVolume t = blank(VoxelType::kI16, d);
    uint64_t i = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x, ++i) {
                const double dx = x - (d.x - 1) / 2.0, dy = y - (d.y - 1) / 2.0, dz = z - (d.z - 1) / 2.0;
                const double v = 1000 * (1 - std::sqrt(dx * dx + dy * dy + dz * dz) / r);
                t.set<int16_t>(i, int16_t(std::clamp(v, -1000.0, 1000.0)));
            }
    return t;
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
    const Camera cam = render::camera_orbit(d, sp, 25, 15);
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
    const Image ref = must(render::render(v.view(), cam, tf, o));
    for (int level : {1, 2}) {
        o.lod = level;
        RenderStats st;
        const Image im = must(render::render(v.view(), cam, tf, o, &st));
        CHECK(st.blocks_at_level[level] > 0);
        CHECK(render::image_psnr(ref, im) >= 70);
    }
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
        const Camera cam = render::camera_orbit(d, sp, 30, 20);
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
    const Camera cam = render::camera_orbit(d, sp, 30, 20);
    RenderOptions o;
    o.width = o.height = 160;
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
    uint64_t interior = 0, cracks = 0;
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
    CHECK(interior > 1000);
    CHECK(cracks == 0);
}

TEST_CASE("lod: bad level-of-detail options are errors") {
    const Dims d{20, 20, 20};
    const CompressedVolume cv = compress(soft_ball(d, 8), 7);
    const double sp[3] = {1, 1, 1};
    const Camera cam = render::camera_orbit(d, sp, 0, 0);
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
