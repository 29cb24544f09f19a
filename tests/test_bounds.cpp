// Guaranteed bounds and size targets (EncodeOptions::max_error, target_bytes), and the
// output range of major-3 files: a bound holds voxel by voxel on every adversarial case,
// real CT and float data with subnormals and +-FLT_MAX; a size target is never exceeded
// and lands within 1%; no decoded voxel leaves the input's [min, max]; the header's bound
// and range are checked when a file is opened.
#include <xxhash.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "data_files.h"
#include "doctest/doctest.h"
#include "test_util.h"
#include "wvol/eval/stability.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

using namespace wvol;

namespace {

using wvol::test::must_encode;

double at(const VolumeView& v, uint64_t i) {
    switch (v.type) {
        case VoxelType::kU8: return static_cast<const uint8_t*>(v.data)[i];
        case VoxelType::kI16: return static_cast<const int16_t*>(v.data)[i];
        case VoxelType::kU16: return static_cast<const uint16_t*>(v.data)[i];
        case VoxelType::kF32: return static_cast<const float*>(v.data)[i];
    }
    return 0;
}

struct Decoded {
    double max_error = 0;      // over the finite originals
    uint64_t over = 0;         // voxels over the bound
    uint64_t out_of_range = 0; // decoded finite voxels outside the input's finite [min, max]
    uint64_t class_changed = 0;  // non-finite originals not decoded as the same class
};

// Every voxel of `e` decoded and compared with `v`.
Decoded compare(const Encoded& e, const VolumeView& v, double bound) {
    auto cv = CompressedVolume::from_bytes(e.bytes.data(), e.bytes.size());
    REQUIRE_MESSAGE(cv.ok(), cv.status().message());
    REQUIRE(cv->verify_headers().ok());
    const test::TestVolume out = test::decode_all(*cv);
    const VolumeView dv = out.view();
    double lo = INFINITY, hi = -INFINITY;
    const uint64_t n = v.dims.count();
    for (uint64_t i = 0; i < n; ++i)
        if (std::isfinite(at(v, i))) lo = std::min(lo, at(v, i)), hi = std::max(hi, at(v, i));
    Decoded d;
    for (uint64_t i = 0; i < n; ++i) {
        const double a = at(v, i), b = at(dv, i);
        if (!std::isfinite(a)) {
            d.class_changed += !(std::isnan(a) ? std::isnan(b) : a == b);
            continue;
        }
        const double err = std::isfinite(b) ? std::fabs(a - b) : INFINITY;
        d.max_error = std::max(d.max_error, err);
        d.over += err > bound;
        d.out_of_range += std::isfinite(b) && (b < lo || b > hi);
    }
    return d;
}

// A bound that means something for the case: a fraction of its finite range.
double bound_for(const VolumeView& v, double fraction) {
    double lo = INFINITY, hi = -INFINITY;
    for (uint64_t i = 0; i < v.dims.count(); ++i)
        if (std::isfinite(at(v, i))) lo = std::min(lo, at(v, i)), hi = std::max(hi, at(v, i));
    const double range = hi > lo ? hi - lo : 1;
    const double b = range * fraction;
    return v.type == VoxelType::kF32 ? b : std::max(1.0, std::floor(b));
}

void check_bound(const VolumeView& v, double bound, double keep = 0) {
    EncodeOptions o;
    o.max_error = bound;
    o.keep_percent = keep;
    const Encoded e = must_encode(v, o);
    CAPTURE(bound);
    CAPTURE(keep);
    CAPTURE(e.stats.keep_percent);
    const Decoded d = compare(e, v, bound);
    CHECK(d.over == 0);
    CHECK(d.max_error <= bound);
    CHECK(d.out_of_range == 0);
    CHECK(d.class_changed == 0);
    CHECK(e.stats.error.max_abs_error <= bound);
    auto cv = CompressedVolume::from_bytes(e.bytes.data(), e.bytes.size());
    REQUIRE(cv.ok());
    CHECK(cv->info().max_error == bound);
    CHECK(cv->info().version_major == 3);
}

void check_size(const VolumeView& v, uint64_t target) {
    EncodeOptions o;
    o.target_bytes = target;
    const Encoded e = must_encode(v, o);
    CAPTURE(target);
    CAPTURE(e.stats.keep_percent);
    CHECK(e.bytes.size() <= target);
    // Within 1% unless everything is kept and still smaller.
    if (e.stats.keep_percent < 100) CHECK(double(e.bytes.size()) >= 0.99 * double(target));
}

}  // namespace

TEST_SUITE("bounds") {
    TEST_CASE("a max-error bound holds voxel by voxel on every adversarial case") {
        for (const std::string& name : eval::stability_case_names()) {
            const eval::StabilityCase c = eval::make_stability_case(name);
            CAPTURE(name);
            const VolumeView v = c.volume.view();
            for (double f : {0.001, 0.2}) check_bound(v, bound_for(v, f));
            check_bound(v, bound_for(v, 0.02), 5.0);  // a keep, bounded
        }
    }

    TEST_CASE("a max-error bound holds on float data with subnormals and +-FLT_MAX") {
        test::TestVolume t = test::make_volume(VoxelType::kF32, {40, 33, 35}, 5);
        float* f = reinterpret_cast<float*>(t.bytes.data());
        const uint64_t n = t.dims.count();
        for (uint64_t i = 0; i < n; ++i) {
            if (i % 997 == 0) f[i] = std::numeric_limits<float>::max();
            if (i % 991 == 0) f[i] = -std::numeric_limits<float>::max();
            if (i > n / 2) f[i] = std::numeric_limits<float>::denorm_min() * float(i % 64);  // subnormal half
        }
        for (double b : {1e-44, 1e-40, 0.5, 20.0}) check_bound(t.view(), b);
    }

    TEST_CASE("every voxel type: the bound holds and tighter bounds cost more") {
        for (VoxelType type : {VoxelType::kU8, VoxelType::kI16, VoxelType::kU16, VoxelType::kF32}) {
            CAPTURE(int(type));
            const test::TestVolume v = test::make_volume(type, {48, 40, 37}, 9);
            uint64_t last = 0;
            for (double f : {0.1, 0.01, 0.001}) {
                const double b = bound_for(v.view(), f);
                check_bound(v.view(), b);
                EncodeOptions o;
                o.max_error = b;
                o.keep_percent = 0;
                const uint64_t size = must_encode(v.view(), o).bytes.size();
                CHECK(size >= last);
                last = size;
            }
        }
    }

    TEST_CASE("decoded voxels stay inside the input's range, and constant blocks are exact") {
        // Padding at -3024 beside a sharp edge: the Haar's ringing would undershoot it.
        test::TestVolume t = test::blank(VoxelType::kI16, {48, 48, 32});
        int16_t* p = reinterpret_cast<int16_t*>(t.bytes.data());
        for (uint64_t i = 0; i < t.dims.count(); ++i) {
            const uint64_t x = i % 48, y = i / 48 % 48;
            p[i] = x < 20 ? int16_t(-3024) : int16_t(900 + (x * 37 + y * 11) % 400);
        }
        for (double keep : {1.0, 7.0, 30.0}) {
            const Encoded e = must_encode(t.view(), test::lossy(keep));
            CAPTURE(keep);
            const Decoded d = compare(e, t.view(), INFINITY);
            CHECK(d.out_of_range == 0);
            auto cv = CompressedVolume::from_bytes(e.bytes.data(), e.bytes.size());
            REQUIRE(cv.ok());
            CHECK(cv->voxel(0, 0, 0) == -3024);
            CHECK(cv->block_min(0, 0, 0) == -3024);
            CHECK(cv->block_max(0, 0, 0) == -3024);
        }
        for (const std::string& name : eval::stability_case_names()) {
            const eval::StabilityCase c = eval::make_stability_case(name);
            CAPTURE(name);
            for (double keep : {1.0, 20.0}) {
                CAPTURE(keep);
                CHECK(compare(must_encode(c.volume.view(), test::lossy(keep)), c.volume.view(), INFINITY)
                          .out_of_range == 0);
            }
        }
    }

    TEST_CASE("a size target is never exceeded and lands within 1%") {
        for (VoxelType type : {VoxelType::kU8, VoxelType::kI16, VoxelType::kU16, VoxelType::kF32}) {
            CAPTURE(int(type));
            const test::TestVolume v = test::make_volume(type, {96, 80, 64}, 13);
            const uint64_t at7 = must_encode(v.view(), test::lossy(7)).bytes.size();
            for (double f : {0.6, 1.0, 1.8}) check_size(v.view(), uint64_t(double(at7) * f));
        }
        // Larger than the whole volume at keep 100: everything kept, and under.
        const test::TestVolume v = test::make_volume(VoxelType::kI16, {32, 32, 32}, 2);
        EncodeOptions o;
        o.target_bytes = 10 * v.bytes.size();
        const Encoded e = must_encode(v.view(), o);
        CHECK(e.bytes.size() <= o.target_bytes);
        CHECK(e.stats.keep_percent == 100);
    }

    TEST_CASE("bounds and size targets are refused where they make no sense") {
        const test::TestVolume v = test::make_volume(VoxelType::kI16, {32, 32, 32}, 3);
        auto code = [&](EncodeOptions o) {
            auto e = encode(v.view(), o);
            return e.ok() ? ErrorCode::kOk : e.status().code();
        };
        EncodeOptions o;
        o.target_bytes = 100;  // below the tables alone
        CHECK(code(o) == ErrorCode::kInvalidArgument);
        o = {};
        o.target_bytes = 100000;
        o.target_rmse = 2;
        CHECK(code(o) == ErrorCode::kInvalidArgument);
        o = test::lossless();
        o.max_error = 2;
        CHECK(code(o) == ErrorCode::kInvalidArgument);
        o = {};
        for (double bad : {-1.0, double(NAN), double(INFINITY)}) {
            o.max_error = bad;
            CHECK(code(o) == ErrorCode::kInvalidArgument);
        }
        o = {};
        o.max_error = 4;
        o.target_rmse = 3;  // a target searches among bounded files
        CHECK(code(o) == ErrorCode::kOk);
    }

    TEST_CASE("a corrupt bound or output range fails at open") {
        const test::TestVolume v = test::make_volume(VoxelType::kI16, {32, 32, 32}, 4);
        EncodeOptions o;
        o.max_error = 8;
        const Encoded e = must_encode(v.view(), o);
        auto opens_after = [&](auto&& change) {
            std::vector<uint8_t> b = e.bytes;
            change(b);
            const size_t t = 128 + 16 * 8 + 32 * 1;  // 8 blocks, 1 chunk
            const uint64_t h = XXH64(b.data(), t, 0);
            std::memcpy(&b[t], &h, 8);
            auto cv = CompressedVolume::from_bytes(b.data(), b.size());
            return cv.ok() ? ErrorCode::kOk : cv.status().code();
        };
        CHECK(opens_after([](std::vector<uint8_t>&) {}) == ErrorCode::kOk);
        auto put_f64 = [](std::vector<uint8_t>& b, size_t at, double x) { std::memcpy(&b[at], &x, 8); };
        auto put_f32 = [](std::vector<uint8_t>& b, size_t at, float x) { std::memcpy(&b[at], &x, 4); };
        CHECK(opens_after([&](auto& b) { put_f64(b, 108, NAN); }) == ErrorCode::kCorrupt);
        CHECK(opens_after([&](auto& b) { put_f64(b, 108, -1.0); }) == ErrorCode::kCorrupt);
        CHECK(opens_after([&](auto& b) { put_f32(b, 116, 5.0f), put_f32(b, 120, 4.0f); }) == ErrorCode::kCorrupt);
        CHECK(opens_after([&](auto& b) { put_f32(b, 120, INFINITY); }) == ErrorCode::kCorrupt);
        CHECK(opens_after([&](auto& b) { b[104] = 0; }) == ErrorCode::kCorrupt);  // range without its flag
        CHECK(opens_after([&](auto& b) { b[104] = 3; }) == ErrorCode::kCorrupt);  // an unknown flag
        CHECK(opens_after([&](auto& b) { b[124] = 1; }) == ErrorCode::kCorrupt);  // reserved
    }
}

TEST_SUITE("data") {
    TEST_CASE("cthead: max-error bounds hold voxel by voxel, size targets within 1%") {
        auto path = test::data_file("cthead.nhdr");
        if (!path) return;
        auto v = io::read_volume(*path, std::nullopt);
        REQUIRE(v.ok());
        for (double b : {1.0, 64.0}) check_bound(v->view(), b);
        check_bound(v->view(), 8.0, 7.0);
        check_size(v->view(), 500000);
    }

    // One pass at a keep (the search is cthead's, above): the sanitizer build runs this too.
    TEST_CASE("vhm_head: a max-error bound holds voxel by voxel") {
        auto path = test::data_file("vhm_head.nhdr");
        if (!path) return;
        auto v = io::read_volume(*path, std::nullopt);
        REQUIRE(v.ok());
        check_bound(v->view(), 16.0, 7.0);
    }
}
