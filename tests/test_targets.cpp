// Quality targets (EncodeOptions::target_rmse, target_psnr_db): one encode reaches the
// RMSE within 1% and the PSNR within 0.05 dB, on generated volumes of every type and on the
// shared CT volumes, and the file records the keep it chose.
#include <cmath>

#include "data_files.h"
#include "doctest/doctest.h"
#include "test_util.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

using namespace wvol;

namespace {

using wvol::test::must_encode;

// The file's own RMSE against the input, from its decoded voxels (compare_volumes, not
// the encoder's per-block sums).
double decoded_rmse(const Encoded& e, const VolumeView& v) {
    auto cv = CompressedVolume::from_bytes(e.bytes.data(), e.bytes.size());
    REQUIRE(cv.ok());
    const test::TestVolume out = test::decode_all(*cv);
    return compare_volumes(v, out.view()).rmse;
}

void check_rmse_target(const VolumeView& v, double target) {
    EncodeOptions o;
    o.target_rmse = target;
    const Encoded e = must_encode(v, o);
    CAPTURE(target);
    CAPTURE(e.stats.keep_percent);
    CHECK(std::fabs(e.stats.error.rmse / target - 1) <= 0.01);
    CHECK(std::fabs(decoded_rmse(e, v) - e.stats.error.rmse) <= 1e-9 * target + 1e-12);
    auto cv = CompressedVolume::from_bytes(e.bytes.data(), e.bytes.size());
    REQUIRE(cv.ok());
    CHECK(cv->info().keep_percent == float(e.stats.keep_percent));
}

void check_psnr_target(const VolumeView& v, double target) {
    EncodeOptions o;
    o.target_psnr_db = target;
    const Encoded e = must_encode(v, o);
    CAPTURE(target);
    CHECK(std::fabs(e.stats.error.psnr_db - target) <= 0.05);
}

}  // namespace

TEST_SUITE("quality targets") {
    TEST_CASE("an RMSE and a PSNR target are met on every voxel type") {
        for (VoxelType type : {VoxelType::kU8, VoxelType::kI16, VoxelType::kU16, VoxelType::kF32}) {
            CAPTURE(int(type));
            const wvol::test::TestVolume v = wvol::test::make_volume(type, {64, 64, 48}, 21);
            // The keep-7 RMSE sets the scale; then targets a factor apart either way.
            EncodeOptions o;
            o.keep_percent = 7;
            const double at7 = must_encode(v.view(), o).stats.error.rmse;
            REQUIRE(at7 > 0);
            for (double f : {0.6, 1.0, 1.7}) check_rmse_target(v.view(), at7 * f);
            const double psnr7 = must_encode(v.view(), o).stats.error.psnr_db;
            for (double d : {-4.0, 3.0}) check_psnr_target(v.view(), psnr7 + d);
        }
    }

    TEST_CASE("targets are refused where they make no sense") {
        const wvol::test::TestVolume v = wvol::test::make_volume(VoxelType::kI16, {32, 32, 32}, 3);
        auto refused = [&](EncodeOptions o) {
            auto e = encode(v.view(), o);
            return !e.ok() && e.status().code() == ErrorCode::kInvalidArgument;
        };
        EncodeOptions o;
        o.target_rmse = 2;
        o.target_psnr_db = 50;
        CHECK(refused(o));
        o = {};
        o.target_rmse = -1;
        CHECK(refused(o));
        o.target_rmse = NAN;
        CHECK(refused(o));
        o = wvol::test::lossless();
        o.target_psnr_db = 40;
        CHECK(refused(o));
        o = {};
        o.target_rmse = 2;
        o.keep_percent = 0;  // ignored with a target
        CHECK_FALSE(refused(o));
    }
}

TEST_SUITE("data") {
    TEST_CASE("cthead: RMSE and PSNR targets within 1% and 0.05 dB") {
        auto path = test::data_file("cthead.nhdr");
        if (!path) return;
        auto v = io::read_volume(*path, std::nullopt);
        REQUIRE(v.ok());
        for (double rmse : {14.5, 20.8, 41.0}) check_rmse_target(v->view(), rmse);
        for (double psnr : {40.0, 45.0, 50.0}) check_psnr_target(v->view(), psnr);
    }

    TEST_CASE("vhm_head: RMSE and PSNR targets within 1% and 0.05 dB") {
        auto path = test::data_file("vhm_head.nhdr");
        if (!path) return;
        auto v = io::read_volume(*path, std::nullopt);
        REQUIRE(v.ok());
        check_rmse_target(v->view(), 2.6);
        check_psnr_target(v->view(), 60.0);
    }
}
