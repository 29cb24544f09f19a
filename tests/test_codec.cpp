// Codec round trips, error behaviour and header bounds, through the public API.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include <xxhash.h>

#include "test_util.h"
#include "wvol/wvol.h"

using namespace wvol;
using wvol::test::TestVolume;
using wvol::test::lossless;
using wvol::test::lossy;

namespace {

const VoxelType kTypes[] = {VoxelType::kU8, VoxelType::kI16, VoxelType::kU16, VoxelType::kF32};

Encoded must_encode(const VolumeView& v, EncodeOptions opt) {
    auto e = encode(v, opt);
    REQUIRE_MESSAGE(e.ok(), e.status().message());
    return std::move(e).value();
}
Encoded must_encode(const TestVolume& v, EncodeOptions opt) { return must_encode(v.view(), opt); }

CompressedVolume must_open(const Encoded& e) {
    auto cv = CompressedVolume::from_bytes(e.bytes.data(), e.bytes.size());
    REQUIRE_MESSAGE(cv.ok(), cv.status().message());
    return std::move(cv).value();
}

// Every voxel through voxel() equals the full decode, and block headers bound it exactly.
void check_access_and_bounds(const CompressedVolume& cv, const TestVolume& dec) {
    const Dims d = cv.info().dims;
    const Dims g = cv.info().block_grid;
    std::vector<double> bmin(g.x * g.y * g.z, INFINITY), bmax(g.x * g.y * g.z, -INFINITY);
    uint64_t i = 0, voxel_mismatch = 0, unbounded = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x, ++i) {
                double v = wvol::test::value_at(dec, i);
                double a = cv.voxel(x, y, z);
                if (!(a == v || (std::isnan(a) && std::isnan(v)))) ++voxel_mismatch;
                if (std::isnan(v)) continue;
                uint64_t b = (uint64_t(z / 16) * g.y + y / 16) * g.x + x / 16;
                bmin[b] = std::min(bmin[b], v);
                bmax[b] = std::max(bmax[b], v);
                if (v < cv.block_min(x / 16, y / 16, z / 16) || v > cv.block_max(x / 16, y / 16, z / 16)) ++unbounded;
            }
    CHECK(voxel_mismatch == 0);
    CHECK(unbounded == 0);
    // The headers are the decoded min and max, not looser bounds.
    uint64_t loose = 0;
    for (uint32_t bz = 0; bz < g.z; ++bz)
        for (uint32_t by = 0; by < g.y; ++by)
            for (uint32_t bx = 0; bx < g.x; ++bx) {
                uint64_t b = (uint64_t(bz) * g.y + by) * g.x + bx;
                if (std::isinf(bmin[b])) continue;  // all NaN
                loose += cv.block_min(bx, by, bz) != float(bmin[b]) || cv.block_max(bx, by, bz) != float(bmax[b]);
            }
    CHECK(loose == 0);
}

}  // namespace

TEST_CASE("lossless round trip is bit-exact for every type and edge size") {
    const uint32_t sizes[] = {1, 15, 16, 17, 33};
    for (VoxelType t : kTypes) {
        for (int axis = 0; axis < 4; ++axis) {
            for (uint32_t s : sizes) {
                Dims d = axis == 3 ? Dims{s, s, s} : Dims{axis == 0 ? s : 5, axis == 1 ? s : 6, axis == 2 ? s : 3};
                CAPTURE(voxel_type_name(t));
                CAPTURE(d.x);
                CAPTURE(d.y);
                CAPTURE(d.z);
                TestVolume v = wvol::test::make_volume(t, d, s * 7 + uint32_t(axis), /*extremes=*/true);
                Encoded e = must_encode(v, lossless());
                CompressedVolume cv = must_open(e);
                CHECK(cv.info().dims == d);
                CHECK(cv.info().type == t);
                CHECK(cv.info().lossless);
                TestVolume dec = wvol::test::decode_all(cv);
                CHECK(dec.bytes == v.bytes);
                CHECK(e.stats.error.rmse == 0);
                CHECK(std::isinf(e.stats.error.psnr_db));
                if (d.count() <= 33 * 33 * 33) check_access_and_bounds(cv, dec);
            }
        }
    }
}

TEST_CASE("float lossless keeps NaN, infinities, negative zero and subnormals bit for bit") {
    Dims d{9, 8, 7};
    TestVolume v = wvol::test::make_volume(VoxelType::kF32, d, 3, true);
    float specials[] = {NAN, -NAN, INFINITY, -INFINITY, -0.0f, 1e-45f, -1e-40f, 3.4e38f, -3.4e38f};
    for (size_t i = 0; i < std::size(specials); ++i) std::memcpy(&v.bytes[4 * (i * 37 % d.count())], &specials[i], 4);
    uint32_t payload_nan = 0x7FC01234;
    std::memcpy(&v.bytes[4 * 100], &payload_nan, 4);
    CompressedVolume cv = must_open(must_encode(v, lossless()));
    CHECK(wvol::test::decode_all(cv).bytes == v.bytes);
}

TEST_CASE("float lossless stores the NaN whose ordered integer is INT32_MIN") {
    TestVolume v{VoxelType::kF32, {4, 4, 4}, std::vector<uint8_t>(4 * 64, 0xFF)};
    CompressedVolume cv = must_open(must_encode(v, lossless()));
    CHECK(wvol::test::decode_all(cv).bytes == v.bytes);
}

TEST_CASE("lossy float keeps NaN and Inf bit for bit, in exact blocks, and codes the rest lossily") {
    TestVolume v = wvol::test::make_volume(VoxelType::kF32, {40, 20, 20}, 1);
    const uint32_t payload_nan = 0x7FC0BEEFu;  // a NaN with a payload, to see the bits survive
    float nan, inf = INFINITY, huge = 3e38f;
    std::memcpy(&nan, &payload_nan, 4);
    std::memcpy(&v.bytes[4 * (3 + 40 * 2 + 800 * 1)], &nan, 4);   // block (0, 0, 0)
    std::memcpy(&v.bytes[4 * (39 + 40 * 19 + 800 * 19)], &inf, 4);  // block (2, 1, 1)
    std::memcpy(&v.bytes[4 * (20 + 40 * 5 + 800 * 5)], &huge, 4);   // block (1, 0, 0): sums would overflow
    Encoded e = must_encode(v, lossy(5));
    CHECK(e.stats.exact_blocks == 3);
    CHECK(std::isfinite(e.stats.error.rmse));
    CompressedVolume cv = must_open(e);
    CHECK(cv.info().version_major == 3);  // modelled chunks; 2 with EntropyStage::kZstd
    CHECK(cv.info().exact_blocks == 3);
    TestVolume d = wvol::test::decode_all(cv);
    uint64_t exact_voxels = 0, lossy_differs = 0;
    for (uint64_t i = 0; i < v.dims.count(); ++i) {
        uint32_t a, b;
        std::memcpy(&a, &v.bytes[4 * i], 4);
        std::memcpy(&b, &d.bytes[4 * i], 4);
        const uint32_t x = uint32_t(i % 40), y = uint32_t(i / 40 % 20), z = uint32_t(i / 800);
        const uint32_t blk = x / 16 + 3 * (y / 16 + 2 * (z / 16));
        if (blk == 0 || blk == 1 || blk == 2 + 3 * (1 + 2 * 1)) {
            exact_voxels += a == b;
            CHECK(a == b);
        } else {
            lossy_differs += a != b;
        }
    }
    CHECK(exact_voxels == 16 * 16 * 16 * 2 + 8 * 4 * 4);
    CHECK(lossy_differs > 0);  // the other blocks really are lossy
    // Levels of an exact block are still means of its decoded voxels: NaN where one is NaN.
    CHECK(std::isnan(cv.voxel(1, 1, 0, 1)));
    CHECK(std::isfinite(cv.voxel(3, 3, 3, 1)));
    CHECK(cv.block_max(2, 1, 1) == INFINITY);
    CHECK(validate(e.bytes.data(), e.bytes.size()).ok());
}

TEST_CASE("files are labelled with the lowest major their features need: 1.0 without exact blocks") {
    TestVolume v = wvol::test::blank(VoxelType::kI16, {32, 32, 32});
    for (uint64_t i = 0; i < v.dims.count(); ++i) v.set<int16_t>(i, int16_t(i % 32 + 3 * (i / 32 % 32) + i / 1024));
    const TestVolume ct = wvol::test::make_volume(VoxelType::kI16, {48, 48, 32}, 2);
    for (EncodeOptions o : {lossy(7), lossless()}) {
        o.entropy = EntropyStage::kZstd;
        CHECK(must_open(must_encode(v, o)).info().version_major == 1);
        // Modelled chunks need 3.0 (the ramp above is one the model does not shrink).
        o.entropy = EntropyStage::kModel;
        if (!o.lossless) CHECK(must_open(must_encode(ct, o)).info().version_major == 3);
    }
}

TEST_CASE("geometry: a placed volume makes a minor-1 file, the default a minor-0 one") {
    TestVolume v = wvol::test::make_volume(VoxelType::kI16, {20, 17, 9}, 5);
    VolumeView view = v.view();
    view.spacing[2] = 2.5;
    const Encoded plain = must_encode(view, lossy(7));
    CHECK(must_open(plain).info().version_minor == 0);
    CHECK(plain.bytes[12] == 128);
    const double origin[3] = {-10.25, 3, 1e5};
    const double direction[9] = {0, 1, 0, -1, 0, 0, 0, 0, 1};
    std::copy(origin, origin + 3, view.origin);
    std::copy(direction, direction + 9, view.direction);
    for (bool ll : {false, true}) {
        const Encoded placed = must_encode(view, ll ? lossless() : lossy(7));
        const CompressedVolume cv = must_open(placed);
        const VolumeInfo& i = cv.info();
        CHECK(i.version_minor == 1);
        CHECK(placed.bytes[12] == 224);
        CHECK(i.spacing[2] == 2.5);
        CHECK(std::equal(i.origin, i.origin + 3, origin));
        CHECK(std::equal(i.direction, i.direction + 9, direction));
        CHECK(validate(placed.bytes.data(), placed.bytes.size()).ok());
        if (!ll) {
            // Only the header differs: the same records, 96 bytes later.
            CHECK(placed.bytes.size() == plain.bytes.size() + 96);
            CHECK(wvol::test::decode_all(cv).bytes == wvol::test::decode_all(must_open(plain)).bytes);
        }
    }
    SUBCASE("bad placements are refused") {
        VolumeView bad = view;
        bad.origin[1] = NAN;
        auto e = encode(bad, lossy(7));
        REQUIRE(!e.ok());
        CHECK(e.status().code() == ErrorCode::kInvalidArgument);
        bad = view;
        bad.direction[8] = 0;  // third column zero: singular
        e = encode(bad, lossy(7));
        REQUIRE(!e.ok());
        CHECK(e.status().message().find("direction") != std::string::npos);
    }
}

TEST_CASE("incompressible blocks are stored verbatim: noise never grows the file") {
    TestVolume v = wvol::test::blank(VoxelType::kI16, {48, 48, 48});
    uint64_t state = 1;
    for (uint64_t i = 0; i < v.dims.count(); ++i) {
        state = state * 6364136223846793005ull + 1442695040888963407ull;
        v.set<int16_t>(i, int16_t(state >> 48));
    }
    for (bool ll : {false, true}) {
        Encoded e = must_encode(v, ll ? lossless() : lossy(100));
        CHECK(e.stats.stored_blocks == 27);
        CHECK(e.bytes.size() <= v.bytes.size() + 17 * 27 + 32 + 136);
        CompressedVolume cv = must_open(e);
        CHECK(wvol::test::decode_all(cv).bytes == v.bytes);
        CHECK(cv.voxel(47, 47, 47) == double(int16_t(state >> 48)));
    }
}

TEST_CASE("lossy error falls as keep rises") {
    for (VoxelType t : {VoxelType::kI16, VoxelType::kF32}) {
        TestVolume v = wvol::test::make_volume(t, {48, 40, 36}, 11);
        double prev_rmse = INFINITY;
        uint64_t prev_bytes = 0;
        for (double keep : {1.0, 3.0, 5.0, 7.0, 10.0, 20.0, 50.0}) {
            CAPTURE(keep);
            Encoded e = must_encode(v, lossy(keep));
            CompressedVolume cv = must_open(e);
            TestVolume dec = wvol::test::decode_all(cv);
            ErrorStats s = compare_volumes(v.view(), dec.view());
            // The encoder's own report is the error of what the decoder produces.
            CHECK(s.rmse == doctest::Approx(e.stats.error.rmse).epsilon(1e-9));
            CHECK(s.max_abs_error == e.stats.error.max_abs_error);
            CHECK(s.rmse < prev_rmse);
            CHECK(e.bytes.size() > prev_bytes);
            prev_rmse = s.rmse;
            prev_bytes = e.bytes.size();
            check_access_and_bounds(cv, dec);
        }
    }
}

TEST_CASE("lossy decode matches voxel access and headers for every type and odd sizes") {
    for (VoxelType t : kTypes)
        for (Dims d : {Dims{1, 1, 1}, Dims{17, 1, 30}, Dims{33, 17, 15}}) {
            CAPTURE(voxel_type_name(t));
            TestVolume v = wvol::test::make_volume(t, d, 5, t != VoxelType::kF32);
            for (double keep : {3.0, 100.0}) {
                CompressedVolume cv = must_open(must_encode(v, lossy(keep)));
                check_access_and_bounds(cv, wvol::test::decode_all(cv));
            }
        }
}

TEST_CASE("kept detail count follows the requested percentage") {
    TestVolume v = wvol::test::make_volume(VoxelType::kI16, {64, 32, 32}, 2);
    for (double keep : {1.0, 7.0, 25.0}) {
        Encoded e = must_encode(v, lossy(keep));
        double want = keep / 100.0 * double(e.stats.detail_slots);
        // Exact up to rounding, unless fewer details are nonzero.
        CHECK(double(e.stats.kept_details) == doctest::Approx(want).epsilon(0.001));
        CHECK(must_open(e).info().kept_details == e.stats.kept_details);
    }
}

TEST_CASE("encoding is deterministic and independent of the thread count") {
    TestVolume v = wvol::test::make_volume(VoxelType::kI16, {70, 40, 33}, 9);
    for (bool ll : {false, true}) {
        EncodeOptions a = ll ? lossless() : lossy(5);
        EncodeOptions b = a;
        a.threads = 1;
        b.threads = 3;
        CHECK(must_encode(v, a).bytes == must_encode(v, b).bytes);
        CHECK(must_encode(v, a).bytes == must_encode(v, a).bytes);
    }
}

TEST_CASE("decode gives the same result on any thread count") {
    TestVolume v = wvol::test::make_volume(VoxelType::kU16, {50, 34, 40}, 4);
    CompressedVolume cv = must_open(must_encode(v, lossy(7)));
    CHECK(wvol::test::decode_all(cv, 1).bytes == wvol::test::decode_all(cv, 4).bytes);
}

TEST_CASE("a constant volume compresses to almost nothing and decodes exactly") {
    TestVolume v{VoxelType::kI16, {40, 40, 40}, std::vector<uint8_t>(40 * 40 * 40 * 2)};
    for (size_t i = 0; i < v.bytes.size(); i += 2) {
        int16_t x = -1000;
        std::memcpy(&v.bytes[i], &x, 2);
    }
    for (bool ll : {false, true}) {
        Encoded e = must_encode(v, ll ? lossless() : lossy(7));
        CompressedVolume cv = must_open(e);
        CHECK(wvol::test::decode_all(cv).bytes == v.bytes);
        CHECK(e.bytes.size() < 1200);
        CHECK(cv.info().constant_blocks == cv.info().blocks);
        // Constant records: a kind byte and one average each, no cell mask. zstd hides a
        // general record's 64 averages from the file size, not from these counts.
        CHECK(cv.info().record_bytes.averages <= 4 * cv.info().blocks);
        CHECK(cv.info().record_bytes.significance == 0);
        CHECK(e.stats.error.rmse == 0);
    }
}

TEST_CASE("extreme integer values neither wrap nor overflow") {
    for (VoxelType t : {VoxelType::kI16, VoxelType::kU16, VoxelType::kU8}) {
        // A checkerboard of the type's min and max: all energy in the finest details.
        TestVolume v{t, {20, 18, 17}, {}};
        v.bytes.resize(v.dims.count() * voxel_size(t));
        uint64_t i = 0;
        for (uint32_t z = 0; z < v.dims.z; ++z)
            for (uint32_t y = 0; y < v.dims.y; ++y)
                for (uint32_t x = 0; x < v.dims.x; ++x, ++i) {
                    bool hi = (x + y + z) & 1;
                    if (t == VoxelType::kI16) { int16_t q = hi ? 32767 : -32768; std::memcpy(&v.bytes[2 * i], &q, 2); }
                    if (t == VoxelType::kU16) { uint16_t q = hi ? 65535 : 0; std::memcpy(&v.bytes[2 * i], &q, 2); }
                    if (t == VoxelType::kU8) v.bytes[i] = hi ? 255 : 0;
                }
        CHECK(wvol::test::decode_all(must_open(must_encode(v, lossless()))).bytes == v.bytes);
        Encoded e = must_encode(v, lossy(100));
        CompressedVolume cv = must_open(e);
        TestVolume dec = wvol::test::decode_all(cv);
        check_access_and_bounds(cv, dec);
        double range = t == VoxelType::kU8 ? 255 : 65535;
        CHECK(e.stats.error.max_abs_error < range * 0.01);
        CHECK_FALSE(std::isnan(e.stats.error.psnr_db));
    }
}

TEST_CASE("invalid encode options are refused") {
    TestVolume v = wvol::test::make_volume(VoxelType::kU8, {4, 4, 4}, 1);
    for (double keep : {0.0, -1.0, 100.5, double(NAN)}) {
        auto e = encode(v.view(), lossy(keep));
        CHECK(e.status().code() == ErrorCode::kInvalidArgument);
    }
    EncodeOptions o = lossy(5);
    o.max_voxels = 10;
    CHECK(encode(v.view(), o).status().code() == ErrorCode::kTooLarge);
    VolumeView bad = v.view();
    bad.dims.y = 0;
    CHECK(encode(bad, lossy(5)).status().code() == ErrorCode::kInvalidArgument);
    bad = v.view();
    bad.spacing[1] = NAN;
    CHECK(encode(bad, lossy(5)).status().code() == ErrorCode::kInvalidArgument);
}

TEST_CASE("spacing is carried through the file") {
    TestVolume v = wvol::test::make_volume(VoxelType::kI16, {5, 6, 7}, 1);
    VolumeView view = v.view();
    view.spacing[0] = 0.5;
    view.spacing[1] = 0.75;
    view.spacing[2] = 2.5;
    auto e = encode(view, lossy(5));
    REQUIRE(e.ok());
    CompressedVolume cv = must_open(e.value());
    CHECK(cv.info().spacing[0] == 0.5);
    CHECK(cv.info().spacing[1] == 0.75);
    CHECK(cv.info().spacing[2] == 2.5);
}

TEST_SUITE("bad input") {
    Encoded reference() {
        TestVolume v = wvol::test::make_volume(VoxelType::kI16, {40, 35, 20}, 8);
        EncodeOptions o = lossy(7);
        o.blocks_per_chunk = 4;
        return must_encode(v, o);
    }

    ErrorCode open_code(const std::vector<uint8_t>& bytes) {
        auto cv = CompressedVolume::from_bytes(bytes.data(), bytes.size());
        return cv.ok() ? ErrorCode::kOk : cv.status().code();
    }

    TEST_CASE("every truncation fails cleanly") {
        Encoded e = reference();
        for (size_t n = 0; n < e.bytes.size(); ++n) {
            std::vector<uint8_t> cut(e.bytes.begin(), e.bytes.begin() + long(n));
            ErrorCode c = open_code(cut);
            CAPTURE(n);
            CHECK((c == ErrorCode::kTruncated || c == ErrorCode::kBadMagic));
        }
    }

    TEST_CASE("every flipped byte is detected") {
        Encoded e = reference();
        uint64_t undetected = 0;
        for (size_t i = 0; i < e.bytes.size(); ++i) {
            std::vector<uint8_t> b = e.bytes;
            b[i] ^= 0x5A;
            if (open_code(b) == ErrorCode::kOk) ++undetected;
        }
        CHECK(undetected == 0);
    }

    TEST_CASE("wrong magic, unknown major version, absurd dimensions") {
        Encoded e = reference();
        std::vector<uint8_t> b = e.bytes;
        b[1] = 'X';
        CHECK(open_code(b) == ErrorCode::kBadMagic);
        b = e.bytes;
        b[8] = 4;  // major version 4
        auto cv = CompressedVolume::from_bytes(b.data(), b.size());
        CHECK(cv.status().code() == ErrorCode::kUnsupportedVersion);
        CHECK(cv.status().message().find("version 4.0") != std::string::npos);
        b = e.bytes;
        for (int i = 16; i < 28; ++i) b[i] = 0xFF;  // 4294967295^3 voxels
        CHECK(open_code(b) == ErrorCode::kTooLarge);
        OpenOptions small;
        small.max_voxels = 1000;
        CHECK(CompressedVolume::from_bytes(e.bytes.data(), e.bytes.size(), small).status().code() == ErrorCode::kTooLarge);
        std::vector<uint8_t> junk = e.bytes;
        junk.push_back(0);
        CHECK(open_code(junk) == ErrorCode::kCorrupt);
        CHECK(validate(e.bytes.data(), e.bytes.size()).ok());
        b = e.bytes;
        b[16] = 0xF5, b[17] = b[18] = b[19] = 0xFF;  // x = 2^32 - 11: the block count must not wrap
        b[20] = 1, b[21] = b[22] = b[23] = 0;
        b[24] = 1, b[25] = b[26] = b[27] = 0;
        CHECK(open_code(b) == ErrorCode::kCorrupt);  // 2^28 blocks, but the chunk count says otherwise
    }

    // Rewrites the header checksum after an edit, as a crafted file would.
    void reseal(std::vector<uint8_t>& b) {
        uint64_t nblocks = 3 * 3 * 2, nchunks = (nblocks + 3) / 4;
        size_t end = 128 + 16 * nblocks + 32 * nchunks;
        uint64_t h = XXH64(b.data(), end, 0);
        for (int i = 0; i < 8; ++i) b[end + i] = uint8_t(h >> (8 * i));
    }

    TEST_CASE("validate catches a min-max header that does not match the voxels") {
        Encoded e = reference();
        std::vector<uint8_t> b = e.bytes;
        float wrong = 5000;  // block 0's max, above anything it decodes to
        std::memcpy(&b[128 + 12], &wrong, 4);
        reseal(b);
        CHECK(open_code(b) == ErrorCode::kOk);  // opening trusts the sealed index
        Status s = validate(b.data(), b.size());
        CHECK(s.code() == ErrorCode::kCorrupt);
        CHECK(s.message().find("block 0 min-max") != std::string::npos);
    }

    TEST_CASE("reserved header bytes must be zero in files of a known minor version") {
        Encoded e = reference();
        std::vector<uint8_t> b = e.bytes;
        b[125] = 1;  // reserved at every major (major 3 uses 104-123)
        reseal(b);
        CHECK(open_code(b) == ErrorCode::kCorrupt);
        // Minor 1 is known too (and needs its 224-byte header). A later minor may use the
        // field: "testvectors: a file of a later minor version opens".
        b[10] = 1;
        reseal(b);
        CHECK(open_code(b) == ErrorCode::kCorrupt);
    }
}
