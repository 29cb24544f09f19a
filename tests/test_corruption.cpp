// The corruption sweep (ctest "corruption"): single-byte damage and truncation of a
// reference .wvol of a few hundred KB. The header, block index and chunk table are
// covered by the index checksum and every chunk by its own, so no byte is unused: every
// flip must be refused with a clean error (the checksums see 100% of them), and every
// truncation too. A flip that opened would have to decode identically; none may.
// Below it, in the unit suite: decompression bombs under a memory budget.
#include <doctest/doctest.h>
#include <malloc.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#include <xxhash.h>
#include <zstd.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "data_files.h"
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
        return s + ", opened " + std::to_string(opened) + " (" + std::to_string(opened_differently) +
               " decoding differently)";
    }
};

// Opens `b` with byte i XORed with x, then restores the byte.
Outcome open_flipped(std::vector<uint8_t>& b, size_t i, uint8_t x, const Reference& ref) {
    b[i] ^= x;
    Outcome o = try_open(b.data(), b.size(), ref);
    b[i] ^= x;
    return o;
}

// Every damaged file refused, each with a message.
void check_all_refused(const Tally& tally) {
    MESSAGE(tally.str());
    CHECK(tally.opened == 0);
    CHECK(tally.without_message == 0);
}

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
            for (uint8_t x : {uint8_t(0x01), uint8_t(0x80), uint8_t(0xFF)}) tally.add(open_flipped(b, i, x, ref));
        check_all_refused(tally);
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
            tally.add(open_flipped(b, i, uint8_t(how(rng)), ref));
        }
        check_all_refused(tally);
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
        check_all_refused(tally);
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

// ---------------------------------------------------------------------------------
// Decompression bombs: small files that claim huge sizes are refused before any large
// allocation. Each is opened in a child whose address space may grow by a fixed budget
// only (RLIMIT_DATA), so an allocation beyond it shows as kOutOfMemory instead of passing.
// ---------------------------------------------------------------------------------

namespace {

void put_u32(std::vector<uint8_t>& b, size_t at, uint32_t v) { std::memcpy(&b[at], &v, 4); }
void put_u64(std::vector<uint8_t>& b, size_t at, uint64_t v) { std::memcpy(&b[at], &v, 8); }

// Recomputes the index checksum at T = H + 16 B + 32 C, for a file whose tables are all
// present; a bomb must fail on what it claims, not on a stale checksum.
void reseal(std::vector<uint8_t>& b, uint64_t blocks, uint64_t chunks) {
    const size_t t = 128 + 16 * blocks + 32 * chunks;
    put_u64(b, t, XXH64(b.data(), t, 0));
}

// Private writable memory (heap, anonymous mappings): what RLIMIT_DATA bounds. Unlike
// the address space it also counts a malloc arena growing inside its reservation.
uint64_t data_bytes() {
    std::ifstream in("/proc/self/status");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("VmData:", 0) == 0) return std::stoull(line.substr(7)) * 1024;
    return 0;
}

// Opens `bytes` in a child allowed `budget` more bytes of address space; the child's
// ErrorCode as an int (kOk: it opened), or -1 if it crashed.
int open_code_within(const std::vector<uint8_t>& bytes, uint64_t budget) {
    const pid_t pid = ::fork();
    if (pid < 0) return -2;
    if (pid == 0) {
        // Large allocations as fresh mappings, so that they count against the limit
        // rather than reuse free heap the parent left behind.
        ::mallopt(M_MMAP_THRESHOLD, 128 * 1024);
        ::malloc_trim(0);
        const uint64_t now = data_bytes();
        struct rlimit lim {rlim_t(now + budget), rlim_t(now + budget)};
        if (now == 0 || ::setrlimit(RLIMIT_DATA, &lim) != 0) ::_exit(100);
        OpenOptions o;
        o.threads = 1;
        auto cv = CompressedVolume::from_bytes(bytes.data(), bytes.size(), o);
        ::_exit(cv.ok() ? 0 : int(cv.status().code()));
    }
    int status = 0;
    if (::waitpid(pid, &status, 0) != pid || !WIFEXITED(status)) return -1;
    return WEXITSTATUS(status);
}

// 16 x 16 x 16384 u8, all zero: 1024 blocks in one chunk (the format's largest chunk).
std::vector<uint8_t> one_big_chunk_file() {
    std::vector<uint8_t> v(size_t(16) * 16 * 16384, 0);
    EncodeOptions o = test::lossy(7);
    o.blocks_per_chunk = 1024;
    auto e = encode(test::view_of(v, VoxelType::kU8, {16, 16, 16384}), o);
    REQUIRE(e.ok());
    return e->bytes;
}

constexpr uint64_t kMiB = uint64_t(1) << 20;

}  // namespace

TEST_SUITE("bad input") {
    // Its own suite and ctest entry: under sanitizers it is a reported skip, since their
    // shadow memory and allocator defeat RLIMIT_DATA.
    TEST_CASE("decompression bombs are refused before any large allocation" * doctest::test_suite("memory-limits")) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
        return wvol::test::skip("RLIMIT_DATA cannot bound a sanitizer build");
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
        return wvol::test::skip("RLIMIT_DATA cannot bound a sanitizer build");
#endif
#endif
        const std::vector<uint8_t> good = one_big_chunk_file();
        const uint32_t blocks = 1024, chunks = 1;
        const size_t t = 128 + 16 * blocks + 32 * chunks;
        REQUIRE(good.size() < 64 * 1024);
        // The control: the real file opens within a 16 MiB budget.
        CHECK(open_code_within(good, 16 * kMiB) == 0);

        SUBCASE("dimensions of 2^32 - 1 cubed") {
            std::vector<uint8_t> b = good;
            for (size_t i = 16; i < 28; ++i) b[i] = 0xFF;
            CHECK(open_code_within(b, 16 * kMiB) == int(ErrorCode::kTooLarge));
        }
        SUBCASE("2^33 voxels (under the voxel limit), 2^21 blocks, in a few KB") {
            std::vector<uint8_t> b = good;
            put_u32(b, 16, 2048);
            put_u32(b, 20, 2048);
            put_u32(b, 24, 2048);
            put_u32(b, 84, (uint32_t(1) << 21) / 1024);  // chunk_count consistent with B
            // The index would need 32 MiB: the file cannot hold it.
            CHECK(open_code_within(b, 16 * kMiB) == int(ErrorCode::kTruncated));
        }
        SUBCASE("a chunk whose zstd frame claims more than the format allows") {
            std::vector<uint8_t> b = good;
            put_u32(b, t - 32 + 12, 1024 * 41609 + 1);  // raw_size
            reseal(b, blocks, chunks);
            const int code = open_code_within(b, 16 * kMiB);
            CHECK(code != 0);
            CHECK(code != int(ErrorCode::kOutOfMemory));
            CHECK(code != -1);
        }
        SUBCASE("a 2 KB zstd frame that expands to the largest legal chunk, 42 MB") {
            // 1024 records of 41609 zero bytes: each declares itself a constant block
            // and then has bytes left over, so the file is corrupt, but only after the
            // reader has inflated the chunk, which the format allows to be this large.
            const size_t raw = size_t(1024) * 41609;
            std::vector<uint8_t> zeros(raw, 0);
            std::vector<uint8_t> frame(ZSTD_compressBound(raw));
            const size_t n = ZSTD_compress(frame.data(), frame.size(), zeros.data(), raw, 19);
            REQUIRE_FALSE(ZSTD_isError(n));
            frame.resize(n);
            std::vector<uint8_t> b(good.begin(), good.begin() + long(t + 8));
            for (uint32_t i = 0; i < blocks; ++i) {
                put_u32(b, 128 + 16 * i, i * 41609);
                put_u32(b, 128 + 16 * i + 4, 41609);
            }
            put_u64(b, 72, 0);                   // kept_details
            put_u64(b, 88, raw);                 // payload_bytes
            put_u64(b, 96, t + 8 + n);           // file_bytes
            put_u32(b, t - 32 + 8, uint32_t(n));  // stored_size
            put_u32(b, t - 32 + 12, uint32_t(raw));
            put_u64(b, t - 32 + 16, XXH64(frame.data(), n, 0));
            b[t - 32 + 24] = 1;  // zstd (the encoder models this chunk: codec 2)
            b.insert(b.end(), frame.begin(), frame.end());
            reseal(b, blocks, chunks);
            MESSAGE("chunk bomb: " << b.size() << " bytes claiming a " << raw << "-byte chunk of " << blocks
                                   << " u8 blocks (" << blocks * 4096 << " bytes decoded)");
            // Refused cleanly within the chunk's size plus 16 MiB...
            CHECK(open_code_within(b, raw + 16 * kMiB) == int(ErrorCode::kCorrupt));
            // ...and, when memory is shorter than the chunk, with kOutOfMemory, not a crash.
            CHECK(open_code_within(b, 24 * kMiB) == int(ErrorCode::kOutOfMemory));
        }
    }
}
