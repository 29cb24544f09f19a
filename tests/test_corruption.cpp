// The corruption sweep (ctest "corruption"): single-byte damage and truncation of a
// reference .wvol of a few hundred KB. The header, block index and chunk table are
// covered by the index checksum and every chunk by its own, so no byte is unused: every
// flip must be refused with a clean error (the checksums see 100% of them), and every
// truncation too. A flip that opened would have to decode identically; none may.
#include <doctest/doctest.h>

#include <cstdint>
#include <cstring>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "test_util.h"
#include "wvol/wvol.h"

using namespace wvol;

namespace {

struct Reference {
    std::vector<uint8_t> bytes;
    size_t payload_start = 0;  // T + 8: the first chunk's first byte
    std::vector<uint8_t> decoded;
};

// Smooth structure, noise and sharp edges: 144 x 128 x 80 i16, keep 15%, 4 blocks a chunk
// (405 blocks, 102 chunks).
const Reference& reference() {
    static const Reference ref = [] {
        Reference r;
        test::TestVolume v = test::make_volume(VoxelType::kI16, {144, 128, 80}, 2026);
        EncodeOptions o = test::lossy(15);
        o.blocks_per_chunk = 4;
        auto e = encode(v.view(), o);
        REQUIRE(e.ok());
        r.bytes = e->bytes;
        auto cv = CompressedVolume::from_bytes(r.bytes.data(), r.bytes.size());
        REQUIRE(cv.ok());
        const uint64_t blocks = cv->info().blocks;
        const uint64_t chunks = cv->info().chunks;
        r.payload_start = 128 + 16 * blocks + 32 * chunks + 8;
        r.decoded.resize(cv->info().original_bytes);
        REQUIRE(cv->decode(r.decoded.data(), r.decoded.size(), 1).ok());
        return r;
    }();
    return ref;
}

// Opens `bytes` (one thread: the first bad chunk is the one reported); OK only when the
// file opened and decoded to exactly the reference's voxels.
struct Outcome {
    ErrorCode code = ErrorCode::kOk;
    bool decoded_identically = false;
    std::string message;
};

Outcome try_open(const uint8_t* data, size_t size, const Reference& ref) {
    OpenOptions o;
    o.threads = 1;
    Outcome out;
    auto cv = CompressedVolume::from_bytes(data, size, o);
    if (!cv.ok()) {
        out.code = cv.status().code();
        out.message = cv.status().message();
        return out;
    }
    std::vector<uint8_t> voxels(cv->info().original_bytes);
    out.decoded_identically = voxels.size() == ref.decoded.size() &&
                              cv->decode(voxels.data(), voxels.size(), 1).ok() && voxels == ref.decoded;
    return out;
}

// Tallies refusals by code, for the log; counts flips that opened.
struct Tally {
    std::map<std::string, uint64_t> by_code;
    uint64_t opened = 0, opened_differently = 0, without_message = 0, total = 0;
    void add(const Outcome& o) {
        ++total;
        if (o.code == ErrorCode::kOk) {
            ++opened;
            opened_differently += !o.decoded_identically;
            return;
        }
        ++by_code[error_code_name(o.code)];
        without_message += o.message.empty();
    }
    std::string str() const {
        std::string s = std::to_string(total) + " damaged files:";
        for (const auto& [code, n] : by_code) s += " " + code + " " + std::to_string(n);
        return s + ", opened " + std::to_string(opened);
    }
};

}  // namespace

TEST_SUITE("corruption") {
    TEST_CASE("the reference is a few hundred KB with a header region and a payload") {
        const Reference& ref = reference();
        MESSAGE("reference: " << ref.bytes.size() << " bytes, header + index + tables " << ref.payload_start);
        CHECK(ref.bytes.size() > 100000);
        CHECK(ref.bytes.size() < 1000000);
        CHECK(ref.payload_start < ref.bytes.size());
    }

    TEST_CASE("every byte of the header, block index and chunk table, three ways each") {
        const Reference& ref = reference();
        std::vector<uint8_t> b = ref.bytes;
        Tally tally;
        for (size_t i = 0; i < ref.payload_start; ++i)
            for (uint8_t x : {uint8_t(0x01), uint8_t(0x80), uint8_t(0xFF)}) {
                b[i] ^= x;
                tally.add(try_open(b.data(), b.size(), ref));
                b[i] ^= x;
            }
        MESSAGE(tally.str());
        CHECK(tally.opened == 0);
        CHECK(tally.without_message == 0);
        CHECK(tally.total == 3 * ref.payload_start);
    }

    TEST_CASE("10 000 random single-byte flips in the payload") {
        const Reference& ref = reference();
        std::vector<uint8_t> b = ref.bytes;
        std::mt19937_64 rng(7);
        std::uniform_int_distribution<size_t> where(ref.payload_start, b.size() - 1);
        std::uniform_int_distribution<int> how(1, 255);
        Tally tally;
        for (int n = 0; n < 10000; ++n) {
            const size_t i = where(rng);
            const uint8_t x = uint8_t(how(rng));
            b[i] ^= x;
            tally.add(try_open(b.data(), b.size(), ref));
            b[i] ^= x;
        }
        MESSAGE(tally.str());
        CHECK(tally.opened == 0);
        CHECK(tally.without_message == 0);
        CHECK(tally.by_code["checksum-mismatch"] == 10000);  // caught before zstd sees it
    }

    TEST_CASE("every truncation length") {
        const Reference& ref = reference();
        Tally tally;
        for (size_t n = 0; n < ref.bytes.size(); ++n) {
            // Every 61st length in a buffer of exactly n bytes, so that a read past the
            // end is a sanitizer finding; the rest as a prefix of the whole file.
            if (n % 61 == 0) {
                std::vector<uint8_t> cut(ref.bytes.begin(), ref.bytes.begin() + long(n));
                tally.add(try_open(cut.data(), cut.size(), ref));
            } else {
                tally.add(try_open(ref.bytes.data(), n, ref));
            }
        }
        MESSAGE(tally.str());
        CHECK(tally.opened == 0);
        CHECK(tally.without_message == 0);
        CHECK(tally.by_code["truncated"] + tally.by_code["bad-magic"] == ref.bytes.size());
    }

    TEST_CASE("validate() agrees with the reader on damaged files") {
        const Reference& ref = reference();
        std::vector<uint8_t> b = ref.bytes;
        std::mt19937_64 rng(11);
        std::uniform_int_distribution<size_t> where(0, b.size() - 1);
        for (int n = 0; n < 300; ++n) {
            const size_t i = where(rng);
            b[i] ^= 0x10;
            OpenOptions o;
            o.threads = 1;
            CAPTURE(i);
            CHECK_FALSE(validate(b.data(), b.size(), o).ok());
            b[i] ^= 0x10;
        }
        CHECK(validate(b.data(), b.size()).ok());
    }
}
