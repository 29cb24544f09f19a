// The peer codecs of `wvol report`: every voxel type in and out, zfp's tolerance
// rounding and scale, non-finite float input, zstd's exact round trip.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "data_files.h"
#include "test_util.h"
#include "wvol/eval/peers.h"
#include "wvol/eval/quality.h"

namespace wvol::test {
namespace {

TEST_SUITE_BEGIN("peers");

template <class T>
std::vector<T> smooth_field(Dims d, double amplitude, double offset) {
    std::vector<T> v(d.count());
    size_t i = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x)
                v[i++] =
                    T(offset + amplitude * std::sin(0.3 * x) * std::cos(0.2 * y) * std::sin(0.25 * z + 1));
    return v;
}


template <class T>
void check_type(VoxelType type, double amplitude, double offset) {
    CAPTURE(voxel_type_name(type));
    const Dims d{19, 13, 9};  // not multiples of zfp's 4^3 blocks
    const auto data = smooth_field<T>(d, amplitude, offset);
    const VolumeView in = view_of(data, type, d);

    auto zs = eval::zstd_raw(in, 3, 1);
    REQUIRE(zs.ok());
    CHECK(zs->decoded.size() == in.bytes());
    CHECK(std::memcmp(zs->decoded.data(), data.data(), in.bytes()) == 0);
    auto zs2 = eval::zstd_raw(in, 3, 2);
    REQUIRE(zs2.ok());
    CHECK(std::memcmp(zs2->decoded.data(), data.data(), in.bytes()) == 0);

    if (!eval::zfp_available()) return skip("zfp is not built in (install libzfp-dev, then reconfigure)");
    for (double scale : {1.0, 1.5}) {
        CAPTURE(scale);
        auto z = eval::zfp_accuracy(in, 3.0, scale, 1);
        REQUIRE(z.ok());
        CHECK(z->tolerance == doctest::Approx(2.0 / scale));  // 3 rounds down to 2^1
        CHECK(z->tolerance == doctest::Approx(eval::zfp_effective_tolerance(3.0, scale)));
        REQUIRE(z->decoded.size() == in.bytes());
        VolumeView out = in;
        out.data = z->decoded.data();
        const auto q = eval::measure_quality(in, out);
        // The fixed-accuracy bound, plus rounding back to an integer type.
        CHECK(q.max_abs_error <= z->tolerance + (type == VoxelType::kF32 ? 1e-3 : 0.5));
        CHECK(z->bytes > 0);
    }
}

TEST_CASE("peers: zstd is exact and zfp keeps its tolerance for every voxel type") {
    check_type<uint8_t>(VoxelType::kU8, 120, 128);
    check_type<int16_t>(VoxelType::kI16, 3000, -200);
    check_type<uint16_t>(VoxelType::kU16, 30000, 32768);
    check_type<float>(VoxelType::kF32, 1e4, 0.5);
}

TEST_CASE("peers: zfp refuses NaN and Inf unless asked, and never crashes on them") {
    const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
    const Dims d{8, 8, 8};
    auto data = smooth_field<float>(d, 10, 0);
    data[3] = nan;
    data[100] = inf;
    data[200] = -inf;
    const VolumeView in = view_of(data, VoxelType::kF32, d);
    auto zs = eval::zstd_raw(in, 19, 1);
    REQUIRE(zs.ok());
    CHECK(std::memcmp(zs->decoded.data(), data.data(), in.bytes()) == 0);
    if (!eval::zfp_available()) return skip("zfp is not built in (install libzfp-dev, then reconfigure)");
    auto z = eval::zfp_accuracy(in, 0.1);
    CHECK(z.status().code() == ErrorCode::kNonFinite);
    CHECK(z.status().message().find("3 non-finite") == 0);
    auto forced = eval::zfp_accuracy(in, 0.1, 1, 1, /*allow_nonfinite=*/true);
    REQUIRE(forced.ok());
    CHECK(forced->decoded.size() == in.bytes());
    // Finite input that overflows float once scaled counts as non-finite too.
    std::vector<float> big(d.count(), std::numeric_limits<float>::max());
    CHECK(eval::zfp_accuracy(view_of(big, VoxelType::kF32, d), 1, 1.5).status().code() ==
          ErrorCode::kNonFinite);
    CHECK(eval::zfp_accuracy(view_of(big, VoxelType::kF32, d), 1, 1).ok());
    CHECK(eval::zfp_accuracy(in, 0).status().code() == ErrorCode::kInvalidArgument);
    CHECK(eval::zfp_accuracy(in, 1, 0).status().code() == ErrorCode::kInvalidArgument);
}

TEST_SUITE_END();

}  // namespace
}  // namespace wvol::test
