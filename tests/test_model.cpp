// The modelled entropy stage (chunk codec 2, format 3.0): it stores the same records as
// zstd, smaller, and a damaged stream is refused without a crash.
#include <xxhash.h>

#include <cstring>
#include <random>

#include "doctest/doctest.h"
#include "test_util.h"
#include "wvol/wvol.h"

using namespace wvol;
using wvol::test::TestVolume;

namespace {

Encoded must_encode(const TestVolume& v, const EncodeOptions& opt) {
    auto e = encode(v.view(), opt);
    REQUIRE_MESSAGE(e.ok(), e.status().message());
    return std::move(e).value();
}

CompressedVolume must_open(const Encoded& e) {
    auto cv = CompressedVolume::from_bytes(e.bytes.data(), e.bytes.size());
    REQUIRE_MESSAGE(cv.ok(), cv.status().message());
    return std::move(cv).value();
}

EncodeOptions with_entropy(EncodeOptions o, EntropyStage e) {
    o.entropy = e;
    o.threads = 2;
    return o;
}

std::vector<uint8_t> decoded(const CompressedVolume& cv) {
    std::vector<uint8_t> out(size_t(cv.info().original_bytes));
    REQUIRE(cv.decode(out.data(), out.size()).ok());
    return out;
}

// `bytes` (voxels of v's type) clamped to the range of v's finite voxels, as a lossy
// major-3 file's output range does; unchanged when !lossy. NaN stays NaN.
std::vector<uint8_t> clamped_to_input(std::vector<uint8_t> bytes, const TestVolume& v, bool lossy) {
    if (!lossy) return bytes;
    double lo = INFINITY, hi = -INFINITY;
    for (uint64_t i = 0; i < v.dims.count(); ++i) {
        const double x = wvol::test::value_at(v, i);
        if (std::isfinite(x)) lo = std::min(lo, x), hi = std::max(hi, x);
    }
    TestVolume out{v.type, v.dims, std::move(bytes)};
    for (uint64_t i = 0; i < v.dims.count(); ++i) {
        const double x = wvol::test::value_at(out, i);
        const double c = x < lo ? lo : (x > hi ? hi : x);
        if (c == x) continue;
        switch (v.type) {
            case VoxelType::kU8: out.set<uint8_t>(i, uint8_t(c)); break;
            case VoxelType::kI16: out.set<int16_t>(i, int16_t(c)); break;
            case VoxelType::kU16: out.set<uint16_t>(i, uint16_t(c)); break;
            case VoxelType::kF32: out.set<float>(i, float(c)); break;
        }
    }
    return std::move(out.bytes);
}

struct Chunk {
    size_t entry;  // offset of its chunk-table entry
    uint64_t offset;
    uint32_t stored;
    uint8_t codec;
};

uint32_t u32(const std::vector<uint8_t>& b, size_t at) {
    uint32_t v;
    std::memcpy(&v, &b[at], 4);
    return v;
}

// The chunk table of a well-formed file, and where its index checksum lies.
std::vector<Chunk> chunks_of(const std::vector<uint8_t>& f, size_t& checksum_at) {
    const uint64_t nb = uint64_t((u32(f, 16) + 15) / 16) * ((u32(f, 20) + 15) / 16) * ((u32(f, 24) + 15) / 16);
    const uint32_t nc = u32(f, 84);
    const size_t table = u32(f, 12) + 16 * nb;
    std::vector<Chunk> out;
    for (uint32_t ci = 0; ci < nc; ++ci) {
        const size_t e = table + 32 * size_t(ci);
        uint64_t off;
        std::memcpy(&off, &f[e], 8);
        out.push_back({e, off, u32(f, e + 8), f[e + 24]});
    }
    checksum_at = table + 32 * size_t(nc);
    return out;
}

// Both checksums made right again after editing chunk c's stored bytes in place.
void reseal(std::vector<uint8_t>& f, const Chunk& c, size_t checksum_at) {
    const uint64_t h = XXH64(&f[c.offset], c.stored, 0);
    std::memcpy(&f[c.entry + 16], &h, 8);
    const uint64_t t = XXH64(f.data(), checksum_at, 0);
    std::memcpy(&f[checksum_at], &t, 8);
}

}  // namespace

TEST_SUITE("modelled entropy stage") {
    TEST_CASE("decodes what zstd's chunks decode, for every type and both transforms, and is smaller") {
        for (VoxelType type : {VoxelType::kU8, VoxelType::kI16, VoxelType::kU16, VoxelType::kF32}) {
            const TestVolume v = wvol::test::make_volume(type, {70, 45, 37}, 7);
            for (double keep : {0.0, 3.0, 10.0, 100.0}) {
                CAPTURE(int(type));
                CAPTURE(keep);
                const EncodeOptions base = keep == 0 ? wvol::test::lossless() : wvol::test::lossy(keep);
                const Encoded z = must_encode(v, with_entropy(base, EntropyStage::kZstd));
                const Encoded m = must_encode(v, with_entropy(base, EntropyStage::kModel));
                const CompressedVolume cz = must_open(z), cm = must_open(m);
                // Major 3 exactly when some chunk is modelled, which the writer does only
                // where that is smaller (noise stored verbatim stays zstd's, or stored), or
                // the header has an output range, as every lossy major-3 file does.
                const bool smaller = m.bytes.size() < z.bytes.size();
                CHECK(m.bytes.size() <= z.bytes.size());
                CHECK(cm.info().version_major == (smaller || keep > 0 ? 3 : cz.info().version_major));
                CHECK(cz.info().version_major < 3);
                if (keep == 3 || keep == 10) CHECK(double(m.bytes.size()) < 0.9 * double(z.bytes.size()));
                // The same voxels, but for the model file's clamp to the input's range.
                CHECK(decoded(cm) == clamped_to_input(decoded(cz), v, keep > 0));
                // The same records: the statistics taken from them agree.
                CHECK(cm.info().record_bytes.values == cz.info().record_bytes.values);
                CHECK(cm.info().kept_details == cz.info().kept_details);
                CHECK(cm.info().exact_blocks == cz.info().exact_blocks);
                CHECK(validate(m.bytes.data(), m.bytes.size()).ok());
            }
        }
    }

    TEST_CASE("exact blocks (NaN) and constant blocks keep their records") {
        TestVolume v = wvol::test::make_volume(VoxelType::kF32, {48, 32, 16}, 3);
        std::mt19937 rng(5);
        for (uint64_t i = 0; i < v.dims.count(); ++i) {
            const uint64_t x = i % 48, y = i / 48 % 32;
            if (x < 16 && y < 16) v.set<float>(i, std::uniform_real_distribution<float>(-1e6f, 1e6f)(rng));
            if (x >= 32 && y >= 16) v.set<float>(i, -1024.0f);
        }
        v.set<float>(20 + 48 * 3, NAN);
        const Encoded z = must_encode(v, with_entropy(wvol::test::lossy(7), EntropyStage::kZstd));
        const Encoded m = must_encode(v, with_entropy(wvol::test::lossy(7), EntropyStage::kModel));
        CHECK(z.stats.exact_blocks >= 1);
        CHECK(m.stats.exact_blocks == z.stats.exact_blocks);
        CHECK(m.stats.stored_blocks == z.stats.stored_blocks);
        CHECK(decoded(must_open(m)) == clamped_to_input(decoded(must_open(z)), v, true));
    }

    TEST_CASE("a damaged stream is refused as corrupt, never read out of bounds") {
        const TestVolume v = wvol::test::make_volume(VoxelType::kI16, {64, 48, 32}, 11);
        EncodeOptions o = with_entropy(wvol::test::lossy(7), EntropyStage::kModel);
        o.blocks_per_chunk = 4;
        const Encoded m = must_encode(v, o);
        size_t checksum_at = 0;
        const std::vector<Chunk> chunks = chunks_of(m.bytes, checksum_at);
        int modelled = 0, refused = 0, tried = 0;
        std::mt19937 rng(17);
        for (const Chunk& c : chunks) {
            if (c.codec != 2) continue;
            ++modelled;
            for (int t = 0; t < 40; ++t) {
                std::vector<uint8_t> f = m.bytes;
                const size_t at = c.offset + rng() % c.stored;
                f[at] ^= uint8_t(1 + rng() % 255);
                reseal(f, c, checksum_at);
                ++tried;
                auto cv = CompressedVolume::from_bytes(f.data(), f.size());
                if (!cv.ok()) {
                    CHECK(cv.status().code() == ErrorCode::kCorrupt);
                    ++refused;
                }
            }
        }
        REQUIRE(modelled >= 4);
        MESSAGE(refused, " of ", tried, " damaged streams refused at open");
        // A flip that still decodes to well-formed records is possible, but rare.
        CHECK(refused * 10 >= tried * 9);
    }
}
