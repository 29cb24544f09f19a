// Stability where methods fail: every adversarial case of eval/stability.h, at several
// keeps and lossless, must round-trip with no wraparound, finite (or explicitly
// infinite) metrics, a bounded file size and min-max headers that bound the data.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>

#include "wvol/eval/quality.h"
#include "wvol/eval/stability.h"
#include "wvol/wvol.h"

namespace wvol::test {
namespace {

// The size bound every file meets (formats/wvol.md, "Size bound"): the raw voxels, plus
// per block a 16-byte index entry and a record kind byte, per chunk a 32-byte table
// entry, and 136 bytes of header and checksum.
uint64_t size_bound(uint64_t raw_bytes, uint64_t blocks, uint64_t chunks) {
    return raw_bytes + 17 * blocks + 32 * chunks + 136;
}

// See check_case: the sum over one voxel's 15 coefficients of the largest error each can
// carry, from the encoder's threshold and the file's steps.
double error_bound(const Encoded& enc, VoxelType type, const eval::Quality& q) {
    const double t = enc.stats.threshold;
    // The steps of the cell averages, level-2 and level-1 details: header offsets 56, 60
    // and 64, float32 (formats/wvol.md, "Header").
    auto header_f32 = [&](size_t at) {
        float f;
        std::memcpy(&f, enc.bytes.data() + at, 4);
        return double(f);
    };
    const double s_avg = header_f32(56), s2 = header_f32(60), s1 = header_f32(64);
    double bound = s_avg / 2 + 7 * std::max(t / 8, s2 / 2) + 7 * std::max(t / std::sqrt(8.0), s1 / 2);
    // Integers round to nearest once; float32 arithmetic errs by a few ulps of the values.
    const double magnitude = std::max(std::fabs(q.original_min), std::fabs(q.original_max));
    bound += type == VoxelType::kF32 ? 1e-5 * magnitude : 0.5;
    return bound * (1 + 1e-6);
}

bool same_nonfinite(float a, float b) {
    if (std::isnan(a)) return std::isnan(b);
    return a == b;
}

void check_case(const std::string& name, double keep, bool lossless) {
    const eval::StabilityCase c = eval::make_stability_case(name);
    REQUIRE(c.name == name);
    const VolumeView in = c.volume.view();
    CAPTURE(name);
    CAPTURE(keep);
    CAPTURE(lossless);
    EncodeOptions opt;
    opt.keep_percent = keep;
    opt.lossless = lossless;
    auto enc = encode(in, opt);
    REQUIRE_MESSAGE(enc.ok(), enc.status().message());
    REQUIRE(validate(enc->bytes.data(), enc->bytes.size()).ok());
    auto cv = CompressedVolume::from_bytes(enc->bytes.data(), enc->bytes.size());
    REQUIRE(cv.ok());
    CHECK(enc->bytes.size() <= size_bound(in.bytes(), cv->info().blocks, cv->info().chunks));
    std::vector<uint8_t> out(in.bytes());
    REQUIRE(cv->decode(out.data(), out.size()).ok());
    VolumeView dec = in;
    dec.data = out.data();

    const eval::Quality q = eval::measure_quality(in, dec);
    CHECK(!std::isnan(q.rmse));
    CHECK(!std::isnan(q.max_abs_error));
    CHECK(!std::isnan(q.psnr_db));
    CHECK(!std::isnan(q.snr_db));
    if (lossless) {
        CHECK(std::memcmp(out.data(), in.data, out.size()) == 0);
        CHECK(q.psnr_db == INFINITY);
    }
    // Non-finite voxels keep their class (NaN, +Inf, -Inf); finite ones stay finite.
    CHECK(q.nonfinite_kept == q.nonfinite_original);
    CHECK(q.finite_became_nonfinite == 0);
    // The error every voxel is guaranteed. A voxel is its cell average plus 7 level-2 and
    // 7 level-1 details, each with sign +-1 (formats/wvol.md, "Transform 1"), so its error
    // is at most the sum of those 15 coefficients' errors: half a step for a kept one,
    // below threshold / weight for a dropped one (weights 8 and sqrt 8), plus the final
    // rounding. Exact blocks are exact. This catches wraparound, a coefficient dropped
    // above the threshold, and a mis-signed or mis-scaled inverse.
    const double range = q.original_max - q.original_min;
    if (!lossless) CHECK(q.max_abs_error <= error_bound(*enc, in.type, q));
    // Keeping every detail leaves only quantization: within a unit for integers, a
    // thousandth of the range for floats (subnormals included).
    if (keep == 100 && !lossless) CHECK(q.max_abs_error <= (in.type == VoxelType::kF32 ? 1e-3 * range : 1.0));

    // Headers bound the data, block by block (validate() checks exactness too).
    const Dims d = in.dims;
    const size_t vs = voxel_size(in.type);
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x) {
                const uint64_t i = (uint64_t(z) * d.y + y) * d.x + x;
                double v;
                switch (in.type) {
                    case VoxelType::kU8: v = out[i]; break;
                    case VoxelType::kI16: { int16_t t; std::memcpy(&t, &out[i * vs], 2); v = t; break; }
                    case VoxelType::kU16: { uint16_t t; std::memcpy(&t, &out[i * vs], 2); v = t; break; }
                    default: {
                        float t, o;
                        std::memcpy(&t, &out[i * vs], 4);
                        std::memcpy(&o, static_cast<const uint8_t*>(in.data) + i * vs, 4);
                        if (!std::isfinite(o)) {
                            if (!same_nonfinite(o, t)) FAIL_CHECK("non-finite voxel changed at " << x << "," << y << "," << z);
                            continue;
                        }
                        v = t;
                    }
                }
                const float lo = cv->block_min(x / 16, y / 16, z / 16), hi = cv->block_max(x / 16, y / 16, z / 16);
                if (!(v >= lo && v <= hi)) {
                    FAIL_CHECK("voxel " << v << " at " << x << "," << y << "," << z << " outside its block's header ["
                                        << lo << ", " << hi << "]");
                    return;
                }
            }
}

TEST_CASE("stability: every adversarial case round-trips at keeps 1, 5, 20, 100 and lossless") {
    for (const std::string& name : eval::stability_case_names()) {
        for (double keep : {1.0, 5.0, 20.0, 100.0}) check_case(name, keep, false);
        check_case(name, 100, true);
    }
}

TEST_CASE("stability: the suite is deterministic and has the cases the issue names") {
    auto names = eval::stability_case_names();
    CHECK(names.size() >= 20);
    for (const char* n : {"noise_i16", "constant_i16", "impulse_i16", "checker1_i16", "step_block_u16", "ramp_i16",
                          "extremes_i16", "extremes_u16", "extremes_f32", "subnormal_f32", "nan_inf_f32", "size_1x1x1",
                          "size_1x1x300", "size_17x1x300"}) {
        auto a = eval::make_stability_case(n), b = eval::make_stability_case(n);
        REQUIRE(a.name == n);
        CHECK(a.volume.data == b.volume.data);
    }
    CHECK(eval::make_stability_case("no_such_case").name.empty());
}

}  // namespace
}  // namespace wvol::test
