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
    // No wraparound: a wrapped int16 sum would miss by ~65536. Thresholding may
    // overshoot (a dropped detail no longer cancels its siblings), but within twice
    // the value range, plus one unit of rounding.
    const double range = q.original_max - q.original_min;
    CHECK(q.max_abs_error <= 2 * range * (1 + 1e-6) + 1);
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
