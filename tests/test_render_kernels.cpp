// The renderer's two sampling kernels (RenderOptions::kernel) against each other, and the
// image quality of every CT preset against the ray-order reference of the original.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "data_files.h"
#include "test_util.h"
#include "wvol/eval/phantom.h"
#include "wvol/render.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::test {
namespace {

using render::Camera;
using render::Image;
using render::Kernel;
using render::RenderOptions;
using render::RenderStats;

template <class Vol>
Image render_with(const Vol& v, const Camera& cam, const render::TransferFunction& tf, RenderOptions o,
                  Kernel k, RenderStats* st = nullptr) {
    o.kernel = k;
    auto im = render::render(v, cam, tf, o, st);
    REQUIRE_MESSAGE(im.ok(), im.status().message());
    return std::move(im).value();
}

bool same_bits(const Image& a, const Image& b) {
    return a.rgba.size() == b.rgba.size() &&
           std::memcmp(a.rgba.data(), b.rgba.data(), a.rgba.size() * sizeof(float)) == 0;
}

// The cameras the kernels are compared under: the named views, orbits at odd angles,
// orthographic too, so rays cross blocks along every axis in both directions.
std::vector<Camera> cameras(const VolumeView& v) {
    std::vector<Camera> cams;
    for (const char* name : {"front", "left", "top"}) {
        auto c = render::camera_view(v, name);
        REQUIRE(c.ok());
        cams.push_back(*c);
    }
    cams.push_back(render::camera_orbit(v, 35, 25));
    cams.push_back(render::camera_orbit(v, -130, -40, 50));
    cams.push_back(render::camera_orbit(v, 200, 60, 30, true));
    return cams;
}

io::Volume head(uint32_t size) {
    eval::PhantomOptions po;
    po.size = size;
    return eval::make_head_phantom(po);
}

}  // namespace

TEST_SUITE("render-simd") {
    TEST_CASE("render kernels: AVX2 and scalar give the same image to the bit, raw and from .wvol") {
        if (!render::kernel_available(Kernel::kAvx2)) {
            skip("the AVX2 kernel: this CPU has no AVX2 or the build has WVOL_SIMD off");
            return;
        }
        const io::Volume v = head(72);
        const CompressedVolume cv = encode_keep(v.view(), 7);
        int compared = 0;
        for (const std::string& name : render::transfer_function_preset_names()) {
            auto tf = render::transfer_function_preset(name);
            REQUIRE(tf.ok());
            for (const Camera& cam : cameras(v.view())) {
                RenderOptions o;
                o.width = 72;
                o.height = 56;
                o.threads = 2;
                o.tile = compared % 2 ? 16 : 32;
                o.ert_threshold = compared % 3 ? 0.99 : 1.0;  // early termination off too
                render::TransferFunction t = *tf;
                t.shade = compared % 4 != 3;
                RenderStats ss, sv;
                const Image scalar = render_with(v.view(), cam, t, o, Kernel::kScalar, &ss);
                const Image avx2 = render_with(v.view(), cam, t, o, Kernel::kAvx2, &sv);
                CHECK_MESSAGE(same_bits(scalar, avx2), name << ", camera " << compared);
                CHECK(!ss.simd);
                CHECK(sv.simd);
                CHECK(ss.samples == sv.samples);
                CHECK(ss.samples_shaded == sv.samples_shaded);
                CHECK(ss.rays_terminated == sv.rays_terminated);
                // From the compressed file: the same arithmetic, so the same bits too (the
                // aim allows 0.05 dB against the reference).
                const Image ref = render_with(
                    v.view(), cam, t,
                    [&] {
                        RenderOptions r = o;
                        r.method = render::Method::kRayOrder;
                        return r;
                    }(),
                    Kernel::kScalar);
                const Image cs = render_with(cv, cam, t, o, Kernel::kScalar);
                const Image ca = render_with(cv, cam, t, o, Kernel::kAvx2);
                CHECK(same_bits(cs, ca));
                const double ps = render::image_psnr(ref, cs), pa = render::image_psnr(ref, ca);
                CHECK((ps == pa || std::fabs(ps - pa) <= 0.05));
                ++compared;
            }
        }
        CHECK(compared == 18);
    }
}

TEST_SUITE("render-simd") {
    // Gradients whose squares are subnormal (shaded flat by both kernels): the AVX2 kernel
    // computes every lane's lighting before it blends the flat ones in, and a subnormal
    // square once sent a lane's table index to INT_MIN.
    TEST_CASE("render kernels: subnormal and huge gradients shade alike in both kernels") {
        if (!render::kernel_available(Kernel::kAvx2)) {
            skip("the AVX2 kernel: this CPU has no AVX2 or the build has WVOL_SIMD off");
            return;
        }
        const Dims d{40, 36, 34};
        std::vector<float> data(d.count());
        for (uint32_t z = 0; z < d.z; ++z)
            for (uint32_t y = 0; y < d.y; ++y)
                for (uint32_t x = 0; x < d.x; ++x) {
                    const double r = std::hypot(x - 20.0, y - 18.0, z - 17.0);
                    // A ball of 1e-19 in a shell of steps of 1e-21, and one of 3e38 beside it.
                    float v = r < 12 ? 1e-19f * float(1 + (x + y + z) % 3) : 1e-21f * float((x * 7 + y) % 5);
                    if (x > 32 && y > 28) v = 3e38f;
                    data[(size_t(z) * d.y + y) * d.x + x] = v;
                }
        VolumeView view;
        view.type = VoxelType::kF32;
        view.dims = d;
        view.data = data.data();
        render::TransferFunction tf;
        tf.name = "tiny";
        tf.color = {{0, 1, 0.8, 0.6}};
        tf.opacity = {{0, 0}, {1e-19, 0.5}, {1e38, 0.7}};
        tf.opacity_unit_distance = 1;
        tf.shade = true;
        for (const Camera& cam : cameras(view)) {
            RenderOptions o;
            o.width = 48;
            o.height = 40;
            o.threads = 2;
            RenderStats st;
            const Image a = render_with(view, cam, tf, o, Kernel::kScalar);
            const Image b = render_with(view, cam, tf, o, Kernel::kAvx2, &st);
            CHECK(st.samples_shaded > 0);
            CHECK(same_bits(a, b));
        }
    }
}

TEST_CASE("render kernels: auto takes AVX2 where it runs; scalar is always there") {
    CHECK(render::kernel_available(Kernel::kScalar));
    CHECK(render::kernel_available(Kernel::kAuto));
    const io::Volume v = head(24);
    auto cam = render::camera_view(v.view(), "front");
    auto tf = render::transfer_function_preset("bone");
    REQUIRE((cam.ok() && tf.ok()));
    RenderOptions o;
    o.width = o.height = 32;
    RenderStats st;
    auto im = render::render(v.view(), *cam, *tf, o, &st);
    REQUIRE(im.ok());
    CHECK(st.simd == render::kernel_available(Kernel::kAvx2));
    o.kernel = Kernel::kAvx2;
    auto forced = render::render(v.view(), *cam, *tf, o);
    if (render::kernel_available(Kernel::kAvx2))
        CHECK(forced.ok());
    else
        CHECK(forced.status().code() == ErrorCode::kUnsupported);
}

// Every preset on the phantom: object order on the raw volume is the reference's image
// (the same samples in the same arithmetic), and keep 20 stays close to it (at 64^3 the
// phantom's detail is dense: keep 7 gives 28-35 dB here, 41-60 dB on vhm_head, below).
TEST_CASE("render quality: every preset, raw and keep 20, against the ray-order reference") {
    const io::Volume v = head(64);
    const CompressedVolume cv = encode_keep(v.view(), 20);
    for (const std::string& name : render::transfer_function_preset_names()) {
        auto tf = render::transfer_function_preset(name);
        REQUIRE(tf.ok());
        auto front = render::camera_view(v.view(), "front");
        REQUIRE(front.ok());
        for (const Camera& cam : {*front, render::camera_orbit(v.view(), 35, 25)}) {
            RenderOptions o;
            o.width = 64;
            o.height = 96;
            RenderOptions r = o;
            r.method = render::Method::kRayOrder;
            const Image ref = render_with(v.view(), cam, *tf, r, Kernel::kAuto);
            const Image raw = render_with(v.view(), cam, *tf, o, Kernel::kAuto);
            const Image k20 = render_with(cv, cam, *tf, o, Kernel::kAuto);
            const double p_raw = render::image_psnr(ref, raw), p_k20 = render::image_psnr(ref, k20);
            MESSAGE(name << ": raw " << p_raw << " dB, keep 20 " << p_k20 << " dB");
            CHECK(p_raw >= 120);
            CHECK(p_k20 >= 45);
        }
    }
}

TEST_SUITE("data") {
    // bench/RESULTS.md's images: keep 7 of vhm_head, 512x1024, front, against the
    // reference of the original. Each bound is the figure measured before the sampling
    // kernels changed, less 0.1 dB: a change of the renderer that costs more must say so.
    TEST_CASE("vhm_head: every preset's keep-7 image within 0.1 dB of its recorded PSNR") {
        auto path = data_file("vhm_head.nhdr");
        if (!path) return;
        auto v = io::read_volume(*path, std::nullopt);
        REQUIRE(v.ok());
        const CompressedVolume cv = encode_keep(v->view(), 7);
        auto cam = render::camera_view(v->view(), "front");
        REQUIRE(cam.ok());
        const struct {
            const char* tf;
            double psnr_db;
        } recorded[] = {{"skin", 46.95}, {"bone", 59.65}, {"muscle", 40.81}};
        for (const auto& rec : recorded) {
            auto tf = render::transfer_function_preset(rec.tf);
            REQUIRE(tf.ok());
            RenderOptions o;
            o.threads = 2;
            RenderOptions r = o;
            r.method = render::Method::kRayOrder;
            const Image ref = render_with(v->view(), *cam, *tf, r, Kernel::kAuto);
            const Image k7 = render_with(cv, *cam, *tf, o, Kernel::kAuto);
            const double p = render::image_psnr(ref, k7);
            MESSAGE(rec.tf << ": keep 7 " << p << " dB (recorded " << rec.psnr_db << ")");
            CHECK(p >= rec.psnr_db - 0.1);
        }
    }
}

}  // namespace wvol::test
