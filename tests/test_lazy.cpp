// Lazily opened volumes (OpenOptions::lazy): every read equals the eager volume's, from
// many threads at once, with a cache smaller than one chunk; damage found at first touch
// is reported, never read out of bounds.
#include <doctest/doctest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include "temp_dir.h"
#include "test_util.h"
#include "wvol/wvol.h"

using namespace wvol;
using wvol::test::TestVolume;

namespace {

CompressedVolume must_open(const std::vector<uint8_t>& bytes, bool lazy, uint64_t cache_bytes) {
    OpenOptions o;
    o.lazy = lazy;
    o.cache_bytes = cache_bytes;
    auto cv = CompressedVolume::from_bytes(bytes.data(), bytes.size(), o);
    REQUIRE_MESSAGE(cv.ok(), cv.status().message());
    return std::move(cv).value();
}

std::vector<uint8_t> decode_level(const CompressedVolume& cv, int level, int threads) {
    const Dims d = cv.dims_at_level(level);
    std::vector<uint8_t> out(d.count() * voxel_size(cv.info().type));
    const Status s = cv.decode(out.data(), out.size(), threads, level);
    REQUIRE_MESSAGE(s.ok(), s.message());
    return out;
}

bool same_bits(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

// Thread t of n compares every n-th voxel, cell and block at every level, and a run of
// random regions, with the eager volume; returns the mismatches.
uint64_t compare_share(const CompressedVolume& eager, const CompressedVolume& lazy, int t, int n) {
    uint64_t bad = 0;
    const size_t vs = voxel_size(eager.info().type);
    for (int level = 0; level <= 2; ++level) {
        const Dims d = eager.dims_at_level(level);
        for (uint32_t z = 0; z < d.z; ++z)
            for (uint32_t y = 0; y < d.y; ++y)
                for (uint32_t x = uint32_t((z + y + t) % n); x < d.x; x += uint32_t(n))
                    bad += !same_bits(eager.voxel(x, y, z, level), lazy.voxel(x, y, z, level));
        const Dims cells{(eager.info().dims.x + 3) / 4, (eager.info().dims.y + 3) / 4, (eager.info().dims.z + 3) / 4};
        uint8_t a[64 * 4], b[64 * 4];
        uint64_t i = 0;
        for (uint32_t z = 0; z < cells.z; ++z)
            for (uint32_t y = 0; y < cells.y; ++y)
                for (uint32_t x = 0; x < cells.x; ++x, ++i) {
                    if (int(i % uint64_t(n)) != t) continue;
                    eager.cell(x, y, z, a, level);
                    lazy.cell(x, y, z, b, level);
                    bad += std::memcmp(a, b, (64u >> (3 * level)) * vs) != 0;
                }
        const Dims g = eager.info().block_grid;
        std::vector<uint8_t> ba(4096 * vs), bb(4096 * vs);
        for (uint64_t k = uint64_t(t); k < g.count(); k += uint64_t(n)) {
            const uint32_t bx = uint32_t(k % g.x), by = uint32_t(k / g.x % g.y), bz = uint32_t(k / (uint64_t(g.x) * g.y));
            eager.block(bx, by, bz, ba.data(), level);
            lazy.block(bx, by, bz, bb.data(), level);
            bad += std::memcmp(ba.data(), bb.data(), (4096u >> (3 * level)) * vs) != 0;
        }
        std::mt19937 rng(uint32_t(1000 * level + t));
        for (int r = 0; r < 6; ++r) {
            auto span = [&](uint32_t len, uint32_t& lo, uint32_t& hi) {
                lo = uint32_t(rng() % len);
                hi = lo + 1 + uint32_t(rng() % (len - lo));
            };
            Box box;
            span(d.x, box.x0, box.x1);
            span(d.y, box.y0, box.y1);
            span(d.z, box.z0, box.z1);
            const size_t bytes = uint64_t(box.x1 - box.x0) * (box.y1 - box.y0) * (box.z1 - box.z0) * vs;
            std::vector<uint8_t> ra(bytes), rb(bytes);
            REQUIRE(eager.region(box, ra.data(), bytes, level).ok());
            REQUIRE(lazy.region(box, rb.data(), bytes, level).ok());
            bad += ra != rb;
        }
    }
    return bad;
}

struct Case {
    const char* name;
    TestVolume volume;
    EncodeOptions options;
};

std::vector<Case> cases() {
    std::vector<Case> out;
    const Dims d{37, 29, 41};  // no axis a multiple of 16
    EncodeOptions lossy = wvol::test::lossy(7);
    lossy.blocks_per_chunk = 3;
    EncodeOptions lossless = wvol::test::lossless();
    lossless.blocks_per_chunk = 5;
    EncodeOptions bounded = lossy;
    bounded.max_error = 200;
    EncodeOptions zstd = lossy;
    zstd.entropy = EntropyStage::kZstd;
    out.push_back({"i16 lossy", wvol::test::make_volume(VoxelType::kI16, d, 1), lossy});
    out.push_back({"u8 lossless", wvol::test::make_volume(VoxelType::kU8, d, 2), lossless});
    out.push_back({"u16 bounded", wvol::test::make_volume(VoxelType::kU16, d, 3, true), bounded});
    out.push_back({"f32 zstd stage", wvol::test::make_volume(VoxelType::kF32, d, 4, true), zstd});
    // NaN and Inf make exact blocks, whose levels are means of their voxels.
    TestVolume f = wvol::test::make_volume(VoxelType::kF32, d, 5);
    for (uint64_t i = 0; i < d.count(); i += 977) f.set(i, i % 2 ? NAN : INFINITY);
    out.push_back({"f32 with NaN", f, lossy});
    return out;
}

}  // namespace

TEST_CASE("lazily opened gives every voxel, cell, block, region and level of eager under eight threads") {
    for (const Case& c : cases()) {
        CAPTURE(c.name);
        const Encoded e = wvol::test::must_encode(c.volume.view(), c.options);
        const CompressedVolume eager = must_open(e.bytes, false, 0);
        // A cache of one byte holds only the newest chunk: every other read evicts.
        const CompressedVolume lazy = must_open(e.bytes, true, 1);
        CHECK(lazy.info().lazy);
        CHECK(lazy.info().chunks == eager.info().chunks);
        CHECK(lazy.info().constant_blocks == eager.info().constant_blocks);
        constexpr int kThreads = 8;
        std::atomic<uint64_t> bad{0};
        std::vector<std::thread> pool;
        for (int t = 0; t < kThreads; ++t)
            pool.emplace_back([&, t] { bad += compare_share(eager, lazy, t, kThreads); });
        for (auto& th : pool) th.join();
        CHECK(bad.load() == 0);
        for (int level = 0; level <= 2; ++level)
            CHECK(decode_level(lazy, level, kThreads) == decode_level(eager, level, 1));
        CHECK(lazy.verify_headers().ok());
        CHECK(lazy.read_error().ok());
        const CacheStats s = lazy.cache_stats();
        CHECK(s.resident_chunks == 1);
        CHECK(s.evictions > 0);
        CHECK(s.expansions == s.evictions + 1);
        CHECK(eager.cache_stats().expansions == 0);
    }
}

TEST_CASE("a lazy cache large enough expands each chunk once") {
    const Case c = cases()[0];
    const Encoded e = wvol::test::must_encode(c.volume.view(), c.options);
    const CompressedVolume lazy = must_open(e.bytes, true, uint64_t(1) << 30);
    decode_level(lazy, 0, 4);
    decode_level(lazy, 1, 4);
    const CacheStats s = lazy.cache_stats();
    CHECK(s.expansions == lazy.info().chunks);
    CHECK(s.resident_chunks == lazy.info().chunks);
    CHECK(s.evictions == 0);
    CHECK(s.peak_bytes == s.resident_bytes);
}

TEST_CASE("a lazily opened file with a damaged chunk reports it when read") {
    const Case c = cases()[0];
    std::vector<uint8_t> bytes = wvol::test::must_encode(c.volume.view(), c.options).bytes;
    bytes.back() ^= 0x40;  // in the last chunk's stored bytes
    OpenOptions eager_opt;
    CHECK(CompressedVolume::from_bytes(bytes.data(), bytes.size(), eager_opt).status().code() ==
          ErrorCode::kChecksumMismatch);
    const CompressedVolume lazy = must_open(bytes, true, 1);
    CHECK(lazy.read_error().ok());
    const Dims d = lazy.info().dims;
    (void)lazy.voxel(0, 0, 0);
    CHECK(lazy.read_error().ok());  // the first chunk is whole
    const double v = lazy.voxel(d.x - 1, d.y - 1, d.z - 1);  // a defined value, not a fault
    CHECK(std::isfinite(v));
    CHECK(lazy.read_error().code() == ErrorCode::kChecksumMismatch);
    std::vector<uint8_t> out(lazy.info().original_bytes);
    const Status s = lazy.decode(out.data(), out.size());
    CHECK(s.code() == ErrorCode::kChecksumMismatch);
    CHECK(s.message().find("chunk") != std::string::npos);
}

TEST_CASE("a lazy open checks the header and tables") {
    const Case c = cases()[1];
    const std::vector<uint8_t> bytes = wvol::test::must_encode(c.volume.view(), c.options).bytes;
    OpenOptions o;
    o.lazy = true;
    for (size_t n : {size_t(0), size_t(7), size_t(100), size_t(300), bytes.size() - 1}) {
        CAPTURE(n);
        CHECK(CompressedVolume::from_bytes(bytes.data(), n, o).status().code() == ErrorCode::kTruncated);
    }
    std::vector<uint8_t> bad = bytes;
    bad[200] ^= 1;  // in the block index: the index checksum fails
    CHECK(CompressedVolume::from_bytes(bad.data(), bad.size(), o).status().code() == ErrorCode::kChecksumMismatch);
}

TEST_CASE("a lazily opened file that shrinks under it reports the read") {
    const Case c = cases()[0];
    const Encoded e = wvol::test::must_encode(c.volume.view(), c.options);
    wvol::test::TempDir dir;
    const std::string path = dir.write("v.wvol", std::string(e.bytes.begin(), e.bytes.end()));
    OpenOptions o;
    o.lazy = true;
    o.cache_bytes = 1;
    auto cv = CompressedVolume::open(path, o);
    REQUIRE_MESSAGE(cv.ok(), cv.status().message());
    const CompressedVolume eager = must_open(e.bytes, false, 0);
    CHECK(decode_level(*cv, 0, 2) == decode_level(eager, 0, 1));
    std::filesystem::resize_file(path, e.bytes.size() / 2);
    // The chunks past the cut are read again (the cache holds one), and fail.
    std::vector<uint8_t> out(cv->info().original_bytes);
    CHECK(cv->decode(out.data(), out.size(), 1).code() == ErrorCode::kTruncated);
    CHECK(cv->read_error().code() == ErrorCode::kTruncated);
}
