// The codec on the real CT volumes in ../shared/data.
#include <doctest/doctest.h>
#include <zstd.h>

#include <cmath>
#include <cstdio>

#include "budget_check.h"
#include "data_files.h"
#include "test_util.h"
#include "wvol/render.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

using namespace wvol;
using wvol::test::lossless;
using wvol::test::lossy;

namespace {

io::Volume load(const std::string& path) {
    auto v = io::read_volume(path, std::nullopt);
    REQUIRE_MESSAGE(v.ok(), v.status().message());
    return std::move(v).value();
}

struct RoundTrip {
    Encoded enc;
    std::vector<uint8_t> decoded;
    VolumeInfo info;
};

RoundTrip round_trip(const io::Volume& v, EncodeOptions opt) {
    auto e = encode(v.view(), opt);
    REQUIRE_MESSAGE(e.ok(), e.status().message());
    auto cv = CompressedVolume::from_bytes(e->bytes.data(), e->bytes.size());
    REQUIRE_MESSAGE(cv.ok(), cv.status().message());
    RoundTrip r{std::move(e).value(), std::vector<uint8_t>(v.data.size()), cv->info()};
    REQUIRE(cv->decode(r.decoded.data(), r.decoded.size()).ok());
    // Headers bound the decoded data in every block (checked on a 4-voxel lattice).
    const Dims d = v.dims;
    uint64_t unbounded = 0;
    for (uint32_t z = 0; z < d.z; z += 3)
        for (uint32_t y = 0; y < d.y; y += 3)
            for (uint32_t x = 0; x < d.x; x += 3) {
                double a = cv->voxel(x, y, z);
                unbounded += a < cv->block_min(x / 16, y / 16, z / 16) || a > cv->block_max(x / 16, y / 16, z / 16);
            }
    CHECK(unbounded == 0);
    return r;
}

}  // namespace

TEST_SUITE("data") {
    TEST_CASE("tooth16 (big-endian, odd sizes): lossless is bit-exact, lossy bounded") {
        auto path = test::data_file("tooth16.nhdr");
        if (!path) return;
        io::Volume v = load(*path);
        RoundTrip r = round_trip(v, lossless());
        CHECK(r.decoded == v.data);
        RoundTrip l = round_trip(v, lossy(7));
        CHECK(l.enc.stats.error.psnr_db > 40);
    }

    TEST_CASE("headsq and cthead: lossless is bit-exact, lossy error falls with keep") {
        for (const char* name : {"headsq.nrrd", "cthead.nhdr"}) {
            CAPTURE(name);
            auto path = test::data_file(name);
            if (!path) continue;
            io::Volume v = load(*path);
            CHECK(round_trip(v, lossless()).decoded == v.data);
            double prev = INFINITY;
            for (double k : {3.0, 7.0, 10.0}) {
                RoundTrip r = round_trip(v, lossy(k));
                ErrorStats s = compare_volumes(v.view(), VolumeView{r.decoded.data(), v.type, v.dims});
                CHECK(s.rmse == doctest::Approx(r.enc.stats.error.rmse));
                CHECK(s.rmse < prev);
                prev = s.rmse;
            }
        }
    }

    TEST_CASE("vhm_head: a frame time budget is kept within 20% on a loaded run") {
        // Where levels of detail pay (bench/RESULTS.md: level 2 at 128² takes a fifth of
        // level 0's time), so a budget between the two is within reach.
        auto path = test::data_file("vhm_head.nhdr");
        if (!path) return;
        io::Volume v = load(*path);
        EncodeOptions eo;
        eo.keep_percent = 7;
        auto enc = encode(v.view(), eo);
        REQUIRE(enc.ok());
        auto cv = CompressedVolume::from_bytes(enc->bytes.data(), enc->bytes.size());
        REQUIRE(cv.ok());
        auto cam = render::camera_view(v.view(), "front");
        auto tf = render::transfer_function_preset("bone");
        REQUIRE((cam.ok() && tf.ok()));
        render::VolumeRenderer r(*cv);
        render::RenderOptions o;
        o.width = o.height = 128;
        o.threads = 2;
        CHECK(test::check_frame_budget(r, *cam, *tf, o));  // the timing was checked
    }

    TEST_CASE("vhm_head: keep 7 reaches PSNR 58 dB at ratio 18; lossless beats zstd -19") {
        auto path = test::data_file("vhm_head.nhdr");
        if (!path) return;
        io::Volume v = load(*path);
        RoundTrip k7 = round_trip(v, lossy(7));
        MESSAGE("keep 7: ratio " << k7.info.ratio() << ", PSNR " << k7.enc.stats.error.psnr_db << " dB");
        CHECK(k7.enc.stats.error.psnr_db >= 58);
        CHECK(k7.info.ratio() >= 18);
        // The aims above sit far below what this encoder reaches (62.85 dB at 24.86:1,
        // bench/RESULTS.md), so they would let a real loss through (doubling the step gives
        // 61.2 dB and passes them). A change that moves this point must say so here.
        CHECK(k7.enc.stats.error.psnr_db >= 62.5);
        CHECK(k7.info.ratio() >= 24.5);

        RoundTrip ll = round_trip(v, lossless());
        CHECK(ll.decoded == v.data);
        ZSTD_CCtx* cctx = ZSTD_createCCtx();
        REQUIRE(cctx);
        ZSTD_CCtx_setParameter(cctx, ZSTD_c_compressionLevel, 19);
        ZSTD_CCtx_setParameter(cctx, ZSTD_c_nbWorkers, 2);  // ignored by single-threaded builds
        std::vector<uint8_t> z(ZSTD_compressBound(v.data.size()));
        size_t zn = ZSTD_compress2(cctx, z.data(), z.size(), v.data.data(), v.data.size());
        ZSTD_freeCCtx(cctx);
        REQUIRE_FALSE(ZSTD_isError(zn));
        double zstd_ratio = double(v.data.size()) / double(zn);
        MESSAGE("lossless ratio " << ll.info.ratio() << " vs zstd -19 " << zstd_ratio);
        CHECK(ll.info.ratio() >= zstd_ratio);
    }
}
