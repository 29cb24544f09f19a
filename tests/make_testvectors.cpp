// wvol_make_testvectors OUTDIR [--overwrite]
//
// Writes the golden .wvol test vectors (formats/testvectors/README.md):
//   OUTDIR/v<major>.<minor>/*.wvol   small valid files of the current format version
//   OUTDIR/v<major>.<minor>/digests.txt
//   OUTDIR/must-fail/*.wvol          files that must be refused, one reason each
//   OUTDIR/must-fail/expected.txt
//
// Everything is deterministic: the volumes come from integer arithmetic and a fixed
// integer hash (no <random>, no libm), and the encoder runs with one thread. Golden files
// are never changed once written: a file that exists with other contents is an error
// unless --overwrite is given (only for a version that has not been released).
//
// A test tool, so it may use the codec's private layout.h to craft the must-fail files.
#include <xxhash.h>
#include <zstd.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "layout.h"
#include "digest.h"
#include "test_util.h"
#include "wvol/wvol.h"

namespace {

namespace fs = std::filesystem;
using namespace wvol;
namespace L = wvol::detail;

using Bytes = std::vector<uint8_t>;

[[noreturn]] void die(const std::string& msg) {
    std::fprintf(stderr, "wvol_make_testvectors: error: %s\n", msg.c_str());
    std::exit(1);
}

// ---------------------------------------------------------------------------------
// Deterministic volumes
// ---------------------------------------------------------------------------------

uint64_t mix64(uint64_t z) {  // splitmix64's finalizer
    z += 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

uint64_t hash4(uint64_t seed, uint32_t x, uint32_t y, uint32_t z) {
    return mix64(mix64(mix64(mix64(seed) ^ x) ^ y) ^ z);
}

// A volume in memory, native byte order, x fastest.
using Volume = wvol::test::TestVolume;

// A level in 0..65535 at (x, y, z): a ramp, two quadratic bumps (one negative), sharp
// plateaus at both ends of the range (so lossy decoding must clamp), and uniform integer
// noise of +-noise. Integer arithmetic only, so every platform builds the same volume.
int64_t level(const Dims& d, uint64_t seed, uint32_t x, uint32_t y, uint32_t z, int64_t noise) {
    auto norm = [](uint32_t c, uint32_t n) { return n > 1 ? int64_t(c) * 1024 / int64_t(n - 1) : 512; };
    const int64_t u = norm(x, d.x), v = norm(y, d.y), w = norm(z, d.z);
    int64_t s = 6000 + (u + 2 * v + w) * 6;
    auto bump = [&](int64_t cx, int64_t cy, int64_t cz, int64_t r, int64_t amp) {
        int64_t d2 = (u - cx) * (u - cx) + (v - cy) * (v - cy) + (w - cz) * (w - cz), r2 = r * r;
        if (d2 < r2) s += amp * (r2 - d2) / r2;
    };
    bump(300 + int64_t(seed % 7) * 40, 650, 400, 520, 30000);
    bump(800, 250, 700 - int64_t(seed % 5) * 60, 360, -14000);
    uint32_t band = x / 5 + y / 7 + z / 3;
    if (band % 6 == 0) s = 65535;
    if (band % 6 == 3 && (x + y) % 4 < 2) s = 0;
    if (noise > 0) s += int64_t(hash4(seed, x, y, z) % uint64_t(2 * noise + 1)) - noise;
    return std::clamp<int64_t>(s, 0, 65535);
}

Volume patterned(VoxelType type, Dims d, uint64_t seed, int64_t noise) {
    Volume vol = wvol::test::blank(type, d);
    uint64_t i = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x, ++i) {
                int64_t s = level(d, seed, x, y, z, noise);
                switch (type) {
                    case VoxelType::kU8: vol.set(i, uint8_t((s * 255 + 32767) / 65535)); break;
                    case VoxelType::kI16: vol.set(i, int16_t(s - 32768)); break;
                    case VoxelType::kU16: vol.set(i, uint16_t(s)); break;
                    // Multiples of 1/256 below 2^24 / 256 in magnitude: exact in float32.
                    case VoxelType::kF32: vol.set(i, float(int32_t(s * 37 - 1200000)) / 256.0f); break;
                }
            }
    return vol;
}

float float_from_bits(uint32_t bits) { return std::bit_cast<float>(bits); }

// Special float32 values, as bit patterns so that no arithmetic can change them.
const uint32_t kSpecialFloats[] = {
    0x7FC00000u,  // quiet NaN
    0xFFC00000u,  // negative quiet NaN
    0x7FC12345u,  // quiet NaN with a payload
    0x7F800001u,  // signaling NaN
    0xFFBFFFFFu,  // negative NaN, largest payload
    0x7F800000u,  // +Inf
    0xFF800000u,  // -Inf
    0x80000000u,  // -0
    0x00000000u,  // +0
    0x00000001u,  // smallest subnormal
    0x80000001u,  // negative smallest subnormal
    0x007FFFFFu,  // largest subnormal
    0x80400000u,  // a negative subnormal
    0x00800000u,  // FLT_MIN
    0x7F7FFFFFu,  // FLT_MAX
    0xFF7FFFFFu,  // -FLT_MAX
    0x3F800000u,  // 1
    0xBF800001u,  // just below -1
};

// Every 5th voxel is a special value (cycling through all of them), the rest patterned.
Volume float_specials(Dims d) {
    Volume vol = patterned(VoxelType::kF32, d, 6, 50);
    const size_t n_special = std::size(kSpecialFloats);
    for (uint64_t i = 0; i < d.count(); i += 5) vol.set(i, float_from_bits(kSpecialFloats[(i / 5) % n_special]));
    return vol;
}

// The first 16 voxels along x are NaN (a whole block of NaN: its min and max are NaN);
// the rest is patterned.
Volume float_nan_block(Dims d) {
    Volume vol = patterned(VoxelType::kF32, d, 7, 20);
    uint64_t i = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x, ++i)
                if (x < 16) vol.set(i, float_from_bits(x % 2 ? 0xFFC00000u : 0x7FC00000u));
    return vol;
}

template <class T>
Volume constant(VoxelType type, Dims d, T value) {
    Volume vol = wvol::test::blank(type, d);
    for (uint64_t i = 0; i < d.count(); ++i) vol.set(i, value);
    return vol;
}

// ---------------------------------------------------------------------------------
// Files
// ---------------------------------------------------------------------------------

Bytes read_file(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) die("cannot read " + path.string());
    return Bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

bool g_overwrite = false;

// Files are queued, and written only once every check has passed, so a failed run
// leaves the directory as it was.
struct Pending {
    fs::path path;
    Bytes data;
    bool list;  // a merged list (may grow; its old lines were checked by merge_list)
};
std::vector<Pending> g_pending;

void write_golden(const fs::path& path, const Bytes& data) { g_pending.push_back({path, data, false}); }

// Golden files never change: refuses (before writing anything) when a file exists with
// other contents.
void commit() {
    int conflicts = 0, written = 0, unchanged = 0;
    for (auto& [path, data, list] : g_pending)
        if (!list && fs::exists(path) && read_file(path) != data) {
            std::fprintf(stderr, "%s: %s exists with other contents\n", g_overwrite ? "overwriting" : "error",
                         path.string().c_str());
            ++conflicts;
        }
    if (conflicts && !g_overwrite)
        die("nothing written. Golden files never change: if the encoder or reader changed on purpose, add "
            "vectors for a new format version instead (or pass --overwrite for a version never released)");
    for (auto& [path, data, list] : g_pending) {
        if (fs::exists(path) && read_file(path) == data) {
            ++unchanged;
            continue;
        }
        fs::path tmp = path;
        tmp += ".tmp";
        {
            std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
            out.write(reinterpret_cast<const char*>(data.data()), std::streamsize(data.size()));
            if (!out) die("cannot write " + tmp.string());
        }
        fs::rename(tmp, path);
        ++written;
    }
    std::printf("%d file(s) written, %d unchanged\n", written, unchanged);
}

// Queues a list file ("<file> <fields...>" lines under a '#' header) as the union of its
// existing lines and `entries`, sorted by file. Lines may be added, never changed: an
// entry that differs from an existing line is an error (unless --overwrite).
void merge_list(const fs::path& path, const std::string& header, const std::map<std::string, std::string>& entries) {
    std::map<std::string, std::string> all;
    if (fs::exists(path)) {
        const Bytes text = read_file(path);
        std::istringstream in(std::string(text.begin(), text.end()));
        std::string line;
        while (std::getline(in, line)) {
            if (line.empty() || line[0] == '#') continue;
            size_t sp = line.find(' ');
            all[line.substr(0, sp)] = sp == std::string::npos ? "" : line.substr(sp + 1);
        }
    }
    int conflicts = 0;
    for (const auto& [file, fields] : entries) {
        auto it = all.find(file);
        if (it != all.end() && it->second != fields) {
            std::fprintf(stderr, "%s: %s lists %s as \"%s\", now it is \"%s\"\n", g_overwrite ? "overwriting" : "error",
                         path.string().c_str(), file.c_str(), it->second.c_str(), fields.c_str());
            ++conflicts;
        }
        all[file] = fields;
    }
    if (conflicts && !g_overwrite)
        die("nothing written. Recorded digests and expectations never change (pass --overwrite only for a "
            "version never released)");
    std::string text = header;
    for (const auto& [file, fields] : all) text += file + " " + fields + "\n";
    g_pending.push_back({path, Bytes(text.begin(), text.end()), true});
}


// ---------------------------------------------------------------------------------
// Layout access for crafting files
// ---------------------------------------------------------------------------------

struct Layout {
    uint64_t nblocks = 0;
    uint32_t nchunks = 0;
    uint64_t index = L::kHeaderBytes;  // first block-index entry
    uint64_t chunk_table = 0;          // first chunk-table entry
    uint64_t table_end = 0;            // where the header+index checksum is stored
    uint64_t chunk_entry(uint32_t ci) const { return chunk_table + uint64_t(ci) * L::kChunkEntryBytes; }
    uint64_t index_entry(uint64_t b) const { return index + b * L::kIndexEntryBytes; }
};

Layout layout_of(const Bytes& f) {
    Layout l;
    const uint8_t* h = f.data();
    auto blocks = [](uint32_t n) { return (uint64_t(n) + L::kBlock - 1) / L::kBlock; };
    l.nblocks = blocks(L::get_u32(h + L::hdr::kDimX)) * blocks(L::get_u32(h + L::hdr::kDimY)) *
                blocks(L::get_u32(h + L::hdr::kDimZ));
    l.nchunks = L::get_u32(h + L::hdr::kChunkCount);
    l.chunk_table = l.index + l.nblocks * L::kIndexEntryBytes;
    l.table_end = l.chunk_table + uint64_t(l.nchunks) * L::kChunkEntryBytes;
    return l;
}

// Recomputes the header+index checksum, at the place given by the original layout.
void fix_header_checksum(Bytes& f, const Layout& l) {
    L::put_u64(f.data() + l.table_end, XXH64(f.data(), l.table_end, 0));
}

struct ChunkInfo {
    uint64_t offset;
    uint32_t stored, raw;
    uint8_t codec;
};

ChunkInfo chunk_info(const Bytes& f, const Layout& l, uint32_t ci) {
    const uint8_t* e = f.data() + l.chunk_entry(ci);
    return {L::get_u64(e), L::get_u32(e + 8), L::get_u32(e + 12), e[24]};
}

// The uncompressed payload of chunk ci.
Bytes chunk_raw(const Bytes& f, const Layout& l, uint32_t ci) {
    ChunkInfo c = chunk_info(f, l, ci);
    Bytes raw(c.raw);
    if (c.codec == uint8_t(L::ChunkCodec::kStored)) {
        std::memcpy(raw.data(), f.data() + c.offset, c.raw);
    } else {
        size_t n = ZSTD_decompress(raw.data(), raw.size(), f.data() + c.offset, c.stored);
        if (ZSTD_isError(n) || n != c.raw) die("cannot decompress chunk " + std::to_string(ci));
    }
    return raw;
}

// Replaces the payload of the LAST chunk (so nothing after it moves) and fixes every
// size and checksum that depends on it.
void replace_last_chunk(Bytes& f, const Layout& l, const Bytes& stored, L::ChunkCodec codec, uint32_t raw_size) {
    uint32_t ci = l.nchunks - 1;
    ChunkInfo c = chunk_info(f, l, ci);
    if (c.offset + c.stored != f.size()) die("replace_last_chunk: chunk is not at the end");
    uint64_t payload = L::get_u64(f.data() + L::hdr::kPayloadBytes) - c.raw + raw_size;
    f.resize(c.offset);
    f.insert(f.end(), stored.begin(), stored.end());
    uint8_t* e = f.data() + l.chunk_entry(ci);
    L::put_u32(e + 8, uint32_t(stored.size()));
    L::put_u32(e + 12, raw_size);
    L::put_u64(e + 16, XXH64(stored.data(), stored.size(), 0));
    e[24] = uint8_t(codec);
    L::put_u64(f.data() + L::hdr::kPayloadBytes, payload);
    L::put_u64(f.data() + L::hdr::kFileBytes, f.size());
    fix_header_checksum(f, l);
}

Bytes zstd_frame(const Bytes& raw) {
    Bytes z(ZSTD_compressBound(raw.size()));
    size_t n = ZSTD_compress(z.data(), z.size(), raw.data(), raw.size(), 9);
    if (ZSTD_isError(n)) die("zstd compression failed");
    z.resize(n);
    return z;
}

// Frame without the Frame_Content_Size field.
Bytes zstd_frame_without_size(const Bytes& raw) {
    ZSTD_CCtx* cctx = ZSTD_createCCtx();
    if (!cctx) die("cannot create a zstd context");
    ZSTD_CCtx_setParameter(cctx, ZSTD_c_compressionLevel, 9);
    ZSTD_CCtx_setParameter(cctx, ZSTD_c_contentSizeFlag, 0);
    Bytes z(ZSTD_compressBound(raw.size()));
    size_t n = ZSTD_compress2(cctx, z.data(), z.size(), raw.data(), raw.size());
    ZSTD_freeCCtx(cctx);
    if (ZSTD_isError(n)) die("zstd compression failed");
    z.resize(n);
    return z;
}

// The records of the last chunk, one per block, and the rewrite of that chunk from them
// (index offsets and sizes, chunk sizes and hash, payload_bytes, file_bytes, checksum).
std::vector<Bytes> last_chunk_records(const Bytes& f, const Layout& l) {
    const Bytes raw = chunk_raw(f, l, l.nchunks - 1);
    const uint32_t bpc = L::get_u32(f.data() + L::hdr::kBlocksPerChunk);
    std::vector<Bytes> recs;
    for (uint64_t b = uint64_t(l.nchunks - 1) * bpc; b < l.nblocks; ++b) {
        const uint8_t* e = f.data() + l.index_entry(b);
        uint32_t off = L::get_u32(e), size = L::get_u32(e + 4);
        recs.emplace_back(raw.begin() + off, raw.begin() + off + size);
    }
    return recs;
}

enum class Pack { kStored, kZstd, kZstdNoSize, kZstdTwoFrames };

Bytes with_last_chunk(const Bytes& base, const Layout& l, const std::vector<Bytes>& recs, Pack pack) {
    Bytes f = base;
    const uint32_t bpc = L::get_u32(f.data() + L::hdr::kBlocksPerChunk);
    Bytes raw;
    uint64_t b = uint64_t(l.nchunks - 1) * bpc;
    for (const Bytes& r : recs) {
        uint8_t* e = f.data() + l.index_entry(b++);
        L::put_u32(e, uint32_t(raw.size()));
        L::put_u32(e + 4, uint32_t(r.size()));
        raw.insert(raw.end(), r.begin(), r.end());
    }
    const uint32_t n = uint32_t(raw.size());
    switch (pack) {
        case Pack::kStored: replace_last_chunk(f, l, raw, L::ChunkCodec::kStored, n); break;
        case Pack::kZstd: replace_last_chunk(f, l, zstd_frame(raw), L::ChunkCodec::kZstd, n); break;
        case Pack::kZstdNoSize: replace_last_chunk(f, l, zstd_frame_without_size(raw), L::ChunkCodec::kZstd, n); break;
        case Pack::kZstdTwoFrames: {
            Bytes z = zstd_frame(Bytes(raw.begin(), raw.begin() + n / 2));
            Bytes z2 = zstd_frame(Bytes(raw.begin() + n / 2, raw.end()));
            z.insert(z.end(), z2.begin(), z2.end());
            replace_last_chunk(f, l, z, L::ChunkCodec::kZstd, n);
            break;
        }
    }
    return f;
}

// Where the fields of a general block record are.
struct RecordMap {
    std::vector<size_t> average;  // start of each of the 64 average varints
    size_t cell_mask = 0;
    std::vector<size_t> cells;    // l2_mask byte of each listed cell
    std::vector<size_t> values;   // start of each value varint
    size_t end = 0;
};

RecordMap map_general_record(const Bytes& rec) {
    RecordMap m;
    L::ByteReader r{rec.data(), rec.data() + rec.size()};
    auto at = [&] { return size_t(r.p - rec.data()); };
    if (r.u8() != uint8_t(L::RecordKind::kGeneral)) die("map_general_record: not a general record");
    for (int c = 0; c < L::kCellsPerBlock; ++c) {
        m.average.push_back(at());
        r.svarint();
    }
    m.cell_mask = at();
    uint64_t mask = r.u64();
    size_t n_values = 0;
    for (int c = 0; c < L::kCellsPerBlock; ++c) {
        if (!(mask >> c & 1)) continue;
        m.cells.push_back(at());
        uint8_t l2 = r.u8(), presence = r.u8();
        n_values += size_t(__builtin_popcount(l2));
        for (int g = 0; g < 8; ++g)
            if (presence >> g & 1) n_values += size_t(__builtin_popcount(r.u8()));
    }
    for (size_t i = 0; i < n_values; ++i) {
        m.values.push_back(at());
        r.svarint();
    }
    m.end = at();
    if (r.bad || m.end != rec.size()) die("map_general_record: cannot parse the record");
    return m;
}

// Index of the first general record with details among `recs`.
size_t first_detailed_record(const std::vector<Bytes>& recs) {
    for (size_t i = 0; i < recs.size(); ++i)
        if (recs[i][0] == uint8_t(L::RecordKind::kGeneral) && !map_general_record(recs[i]).cells.empty()) return i;
    die("the must-fail base has no general block record with details");
}

// ---------------------------------------------------------------------------------
// Goldens
// ---------------------------------------------------------------------------------

struct Golden {
    std::string tag;  // optional part of the name after the mode, e.g. "nan-inf"
    Volume volume;
    bool lossless = false;
    int keep = 0;     // percent, lossy only
    uint32_t blocks_per_chunk = 64;
};

std::string version_string() {
    char buf[32];
    std::snprintf(buf, sizeof buf, "v%d.%d", kFormatMajor, kFormatMinor);
    return buf;
}

std::string golden_name(const Golden& g) {
    const Dims& d = g.volume.dims;
    std::string name = version_string() + "-" + voxel_type_name(g.volume.type) + "-" +
                       (g.lossless ? std::string("lossless") : "lossy-keep" + std::to_string(g.keep));
    if (!g.tag.empty()) name += "-" + g.tag;
    return name + "-" + std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z) + ".wvol";
}

std::vector<Golden> goldens() {
    std::vector<Golden> g;
    auto add = [&](std::string tag, Volume v, bool lossless, int keep, uint32_t bpc = 64) {
        g.push_back({std::move(tag), std::move(v), lossless, keep, bpc});
    };
    add("", patterned(VoxelType::kI16, {33, 17, 20}, 1, 300), false, 7);
    add("", patterned(VoxelType::kU8, {15, 16, 17}, 2, 600), true, 0);
    add("", patterned(VoxelType::kI16, {20, 20, 3}, 3, 2000), true, 0);
    add("", constant(VoxelType::kU16, {1, 1, 1}, uint16_t(65535)), true, 0);
    add("", patterned(VoxelType::kU16, {19, 6, 4}, 10, 3000), true, 0);
    add("", patterned(VoxelType::kU16, {16, 16, 16}, 4, 200), false, 3);
    add("", patterned(VoxelType::kF32, {20, 9, 7}, 5, 100), false, 10);
    add("nan-inf", float_specials({9, 9, 9}), true, 0);
    add("nan-block", float_nan_block({18, 5, 5}), true, 0);
    add("constant", constant(VoxelType::kI16, {40, 3, 5}, int16_t(-1234)), true, 0);
    add("", patterned(VoxelType::kI16, {17, 17, 1}, 8, 500), false, 100);
    // 6 blocks in chunks of 4: two chunks, the last one partial.
    add("bpc4", patterned(VoxelType::kU8, {48, 32, 16}, 9, 400), false, 5, 4);
    return g;
}

constexpr size_t kMaxGoldenBytes = 40 * 1024;
constexpr size_t kMaxTotalBytes = 300 * 1024;
// The must-fail files are derived from this golden (after the version prefix).
const char* const kMustFailBase = "-i16-lossy-keep100-17x17x1.wvol";

// Every option is set here, so a change of the library's defaults cannot change a golden.
EncodeOptions encode_options(const Golden& g, int threads) {
    EncodeOptions o;
    o.keep_percent = g.lossless ? 7.0 : double(g.keep);
    o.lossless = g.lossless;
    o.threads = threads;
    o.zstd_level = 9;
    o.blocks_per_chunk = g.blocks_per_chunk;
    o.max_voxels = uint64_t(1) << 34;
    o.step_ratio = 1.0;
    return o;
}

Bytes decode_bytes(const CompressedVolume& cv, int threads) {
    Bytes out(size_t(cv.info().original_bytes));
    Status s = cv.decode(out.data(), out.size(), threads);
    if (!s.ok()) die("decode failed: " + s.message());
    return out;
}

// Encodes, checks and writes every golden; returns the encoded files by name.
std::map<std::string, Bytes> make_goldens(const fs::path& dir) {
    std::map<std::string, Bytes> files;
    std::map<std::string, std::string> digests;
    size_t total = 0;
    bool have_stored = false, have_zstd = false, have_multi = false;
    for (const Golden& g : goldens()) {
        const std::string name = golden_name(g);
        auto enc = encode(g.volume.view(), encode_options(g, 1));
        if (!enc.ok()) die(name + ": encode failed: " + enc.status().message());
        const Bytes& file = enc->bytes;
        // The golden must not depend on the thread count of the encoder that made it.
        auto enc3 = encode(g.volume.view(), encode_options(g, 3));
        if (!enc3.ok() || enc3->bytes != file) die(name + ": encoder output depends on the thread count");
        if (file.size() > kMaxGoldenBytes) die(name + " is " + std::to_string(file.size()) + " bytes; keep goldens small");
        total += file.size();

        auto cv = CompressedVolume::from_bytes(file.data(), file.size());
        if (!cv.ok()) die(name + ": does not open: " + cv.status().message());
        const VolumeInfo& info = cv->info();
        if (!(info.dims == g.volume.dims) || info.type != g.volume.type || info.lossless != g.lossless ||
            info.version_major != kFormatMajor || info.version_minor != kFormatMinor)
            die(name + ": header does not describe the input");
        Bytes decoded = decode_bytes(*cv, 1);
        if (decode_bytes(*cv, 4) != decoded) die(name + ": decoding depends on the thread count");
        if (g.lossless && decoded != g.volume.bytes) die(name + ": lossless round trip is not bit-exact");
        Status v = validate(file.data(), file.size());
        if (!v.ok()) die(name + ": validate() fails: " + v.message());

        Layout l = layout_of(file);
        std::string codecs;
        for (uint32_t ci = 0; ci < l.nchunks; ++ci) {
            uint8_t codec = chunk_info(file, l, ci).codec;
            have_stored |= codec == uint8_t(L::ChunkCodec::kStored);
            have_zstd |= codec == uint8_t(L::ChunkCodec::kZstd);
            codecs += codec == uint8_t(L::ChunkCodec::kZstd) ? 'z' : 's';
        }
        have_multi |= l.nchunks > 1;
        std::printf("  %-48s %6zu bytes  %3" PRIu64 " blocks  chunks %s\n", name.c_str(), file.size(), l.nblocks,
                    codecs.c_str());

        const Dims& d = info.dims;
        digests[name] = std::to_string(d.x) + " " + std::to_string(d.y) + " " + std::to_string(d.z) + " " +
                        voxel_type_name(info.type) + " " + wvol::test::hex64(wvol::test::digest_le(decoded, info.type)) + " " +
                        (g.lossless ? "lossless" : "lossy");
        write_golden(dir / name, file);
        files[name] = file;
    }
    if (total > kMaxTotalBytes) die("goldens total " + std::to_string(total) + " bytes; keep them small");
    if (!have_stored || !have_zstd || !have_multi)
        die("the goldens no longer cover stored chunks, zstd chunks and multi-chunk files");
    merge_list(dir / "digests.txt",
               "# " + version_string() + " golden files (see ../README.md). Columns:\n"
               "# file dim_x dim_y dim_z type xxh64(decoded voxels, little-endian, x fastest) mode\n",
               digests);
    std::printf("  %zu bytes of golden files\n", total);
    return files;
}

// ---------------------------------------------------------------------------------
// Must-fail files
// ---------------------------------------------------------------------------------

// with_last_chunk(), and checks that the result opens (a control for the damaged cases).
Bytes with_chunk_checked(const Bytes& base, const Layout& l, const std::vector<Bytes>& recs, Pack pack) {
    Bytes f = with_last_chunk(base, l, recs, pack);
    auto cv = CompressedVolume::from_bytes(f.data(), f.size());
    if (!cv.ok()) die("the rewritten but undamaged must-fail base does not open: " + cv.status().message());
    return f;
}

struct MustFail {
    std::string name;   // without the version prefix and ".wvol"
    ErrorCode expected;
    std::string hint;   // a word of the reader's message, checked loosely (warning only)
    Bytes bytes;
};

std::vector<MustFail> make_must_fail(const Bytes& base) {
    const Layout l = layout_of(base);
    if (l.nblocks < 3 || l.nchunks != 1 || chunk_info(base, l, 0).codec != uint8_t(L::ChunkCodec::kZstd))
        die("the must-fail base must have several blocks in one zstd chunk");
    const ChunkInfo c0 = chunk_info(base, l, 0);
    const uint64_t last = l.nblocks - 1;
    std::vector<MustFail> out;
    auto add = [&](std::string name, ErrorCode code, std::string hint, Bytes b) {
        out.push_back({std::move(name), code, std::move(hint), std::move(b)});
    };
    auto prefix = [&](size_t n) { return Bytes(base.begin(), base.begin() + long(n)); };
    // A copy with one edit and, where `fix`, the header+index checksum recomputed, so that
    // only the edit itself is wrong.
    auto edited = [&](bool fix, const std::function<void(uint8_t*)>& edit) {
        Bytes b = base;
        edit(b.data());
        if (fix) fix_header_checksum(b, l);
        return b;
    };
    auto header = [&](const std::function<void(uint8_t*)>& edit) { return edited(true, edit); };
    auto chunk_entry = [&](const std::function<void(uint8_t*)>& edit) {
        return edited(true, [&](uint8_t* p) { edit(p + l.chunk_entry(0)); });
    };
    auto index_entry = [&](uint64_t b, const std::function<void(uint8_t*)>& edit) {
        return edited(true, [&, b](uint8_t* p) { edit(p + l.index_entry(b)); });
    };
    using EC = ErrorCode;
    namespace H = L::hdr;

    // In the order of the reader's checks (formats/wvol.md, "Decoder validation").
    add("empty", EC::kTruncated, "truncated", {});
    add("magic-prefix-7-bytes", EC::kTruncated, "truncated", prefix(7));
    add("bad-magic", EC::kBadMagic, "magic", edited(false, [](uint8_t* p) { p[1] = 'w'; }));
    add("truncated-in-header", EC::kTruncated, "header", prefix(100));
    add("major-version-2", EC::kUnsupportedVersion, "version", header([](uint8_t* p) { L::put_u16(p + H::kMajor, 2); }));
    add("header-size-64", EC::kCorrupt, "header size", header([](uint8_t* p) { L::put_u32(p + H::kHeaderSize, 64); }));
    add("dim-x-zero", EC::kCorrupt, "zero", header([](uint8_t* p) { L::put_u32(p + H::kDimX, 0); }));
    add("dims-4294967295-cubed", EC::kTooLarge, "exceed", header([](uint8_t* p) {
        for (size_t off : {H::kDimX, H::kDimY, H::kDimZ}) L::put_u32(p + off, 0xFFFFFFFFu);
    }));
    add("dims-65536x65536x8-over-max-voxels", EC::kTooLarge, "exceed", header([](uint8_t* p) {
        L::put_u32(p + H::kDimX, 65536);
        L::put_u32(p + H::kDimY, 65536);
        L::put_u32(p + H::kDimZ, 8);
    }));
    add("voxel-type-9", EC::kCorrupt, "voxel type", header([](uint8_t* p) { p[H::kVoxelType] = 9; }));
    add("transform-3", EC::kCorrupt, "transform", header([](uint8_t* p) { p[H::kTransform] = 3; }));
    add("block-log2-5", EC::kCorrupt, "block size", header([](uint8_t* p) { p[H::kBlockLog2Off] = 5; }));
    add("reserved-header-byte-set", EC::kCorrupt, "reserved", header([](uint8_t* p) { p[H::kReserved31] = 1; }));
    add("header-flags-set", EC::kCorrupt, "reserved", header([](uint8_t* p) { L::put_u32(p + H::kFlags, 1); }));
    add("reserved-header-tail-set", EC::kCorrupt, "reserved", header([](uint8_t* p) { p[H::kReservedTail + 19] = 0x80; }));
    add("spacing-nan", EC::kCorrupt, "spacing", header([](uint8_t* p) {
        L::put_f64(p + H::kSpacing + 8, std::numeric_limits<double>::quiet_NaN());
    }));
    add("spacing-negative", EC::kCorrupt, "spacing", header([](uint8_t* p) { L::put_f64(p + H::kSpacing + 16, -1.0); }));
    add("step-zero", EC::kCorrupt, "step", header([](uint8_t* p) { L::put_f32(p + H::kStepLevel1, 0.0f); }));
    add("keep-percent-101", EC::kCorrupt, "keep", header([](uint8_t* p) { L::put_f32(p + H::kKeepPercent, 101.0f); }));
    add("kept-details-above-slots", EC::kCorrupt, "details", header([&](uint8_t* p) {
        L::put_u64(p + H::kKeptDetails, l.nblocks * 64 * 63 + 1);
    }));
    add("blocks-per-chunk-0", EC::kCorrupt, "blocks per chunk", header([](uint8_t* p) { L::put_u32(p + H::kBlocksPerChunk, 0); }));
    add("chunk-count-2", EC::kCorrupt, "chunk count", header([](uint8_t* p) { L::put_u32(p + H::kChunkCount, 2); }));
    add("file-bytes-too-large", EC::kTruncated, "truncated", header([](uint8_t* p) {
        L::put_u64(p + H::kFileBytes, L::get_u64(p + H::kFileBytes) + 1000);
    }));
    add("truncated-in-index", EC::kTruncated, "truncated", prefix(l.index_entry(l.nblocks / 2) + 7));
    add("truncated-in-chunk-table", EC::kTruncated, "truncated", prefix(l.chunk_table + 12));
    add("truncated-payload-last-byte", EC::kTruncated, "truncated", prefix(base.size() - 1));
    {
        Bytes b = base;
        const char junk[] = "trailing garbage";
        b.insert(b.end(), junk, junk + 16);
        add("trailing-garbage", EC::kCorrupt, "trailing", std::move(b));
    }
    // Dimensions whose block index would be larger than the whole file (with a matching
    // chunk count, and file_bytes still the file's size).
    add("dims-larger-than-the-index", EC::kTruncated, "index", header([](uint8_t* p) {
        L::put_u32(p + H::kDimX, 16 * 256);
        uint64_t blocks = 256 * uint64_t((L::get_u32(p + H::kDimY) + 15) / 16) * ((L::get_u32(p + H::kDimZ) + 15) / 16);
        L::put_u32(p + H::kChunkCount, uint32_t((blocks + 63) / 64));
        L::put_u32(p + H::kBlocksPerChunk, 64);
    }));
    add("spacing-byte-flipped", EC::kChecksumMismatch, "checksum", edited(false, [](uint8_t* p) { p[H::kSpacing] ^= 1; }));
    add("index-byte-flipped", EC::kChecksumMismatch, "checksum",
        edited(false, [&](uint8_t* p) { p[l.index_entry(1) + 8] ^= 0x10; }));
    add("chunk-table-byte-flipped", EC::kChecksumMismatch, "checksum",
        edited(false, [&](uint8_t* p) { p[l.chunk_entry(0) + 17] ^= 0x01; }));
    add("header-checksum-flipped", EC::kChecksumMismatch, "checksum",
        edited(false, [&](uint8_t* p) { p[l.table_end + 3] ^= 0x01; }));
    add("payload-bytes-implausible", EC::kCorrupt, "payload", header([&](uint8_t* p) {
        L::put_u64(p + H::kPayloadBytes, l.nblocks * 41609 + 1);
    }));
    add("chunk-offset-off-by-one", EC::kCorrupt, "where the table says",
        chunk_entry([](uint8_t* e) { L::put_u64(e, L::get_u64(e) + 1); }));
    add("chunk-runs-past-the-end", EC::kTruncated, "past the end",
        chunk_entry([](uint8_t* e) { L::put_u32(e + 8, L::get_u32(e + 8) + 100); }));
    add("chunk-raw-size-implausible", EC::kCorrupt, "implausible", chunk_entry([&](uint8_t* e) {
        L::put_u32(e + 12, uint32_t(l.nblocks * 41609 + 1));
    }));
    add("chunk-codec-7", EC::kCorrupt, "codec", chunk_entry([](uint8_t* e) { e[24] = 7; }));
    add("chunk-codec-0-sizes-differ", EC::kCorrupt, "sizes differ", chunk_entry([](uint8_t* e) { e[24] = 0; }));
    add("chunk-reserved-set", EC::kCorrupt, "reserved", chunk_entry([](uint8_t* e) { e[31] = 1; }));
    add("payload-bytes-off-by-one", EC::kCorrupt, "payload size", header([](uint8_t* p) {
        L::put_u64(p + H::kPayloadBytes, L::get_u64(p + H::kPayloadBytes) - 1);
    }));
    add("record-offset-gap", EC::kCorrupt, "outside its chunk",
        index_entry(1, [](uint8_t* e) { L::put_u32(e, L::get_u32(e) + 1); }));
    add("record-size-zero", EC::kCorrupt, "outside its chunk", index_entry(last, [](uint8_t* e) { L::put_u32(e + 4, 0); }));
    add("last-record-short-of-chunk-end", EC::kCorrupt, "outside any block record",
        index_entry(last, [](uint8_t* e) { L::put_u32(e + 4, L::get_u32(e + 4) - 1); }));
    add("block-min-above-max", EC::kCorrupt, "min-max", index_entry(0, [](uint8_t* e) {
        float mx = L::get_f32(e + 12);
        L::put_f32(e + 8, mx + 1);
    }));
    add("block-min-not-integer", EC::kCorrupt, "min-max",
        index_entry(0, [](uint8_t* e) { L::put_f32(e + 8, L::get_f32(e + 8) - 0.5f); }));
    add("block-max-above-type-range", EC::kCorrupt, "min-max", index_entry(0, [](uint8_t* e) { L::put_f32(e + 12, 32768.0f); }));
    add("payload-byte-flipped", EC::kChecksumMismatch, "checksum",
        edited(false, [&](uint8_t* p) { p[c0.offset + c0.stored / 2] ^= 0x01; }));
    add("kept-details-off-by-one", EC::kCorrupt, "details", header([](uint8_t* p) {
        L::put_u64(p + H::kKeptDetails, L::get_u64(p + H::kKeptDetails) + 1);
    }));

    // Chunk payloads rewritten, with every size and checksum recomputed so that only the
    // damage itself is wrong. Controls first: the same rewrites without the damage must
    // still open.
    const std::vector<Bytes> recs = last_chunk_records(base, l);
    for (Pack pack : {Pack::kStored, Pack::kZstd}) {
        Bytes control = with_chunk_checked(base, l, recs, pack);
        (void)control;
    }
    add("zstd-frame-without-content-size", EC::kCorrupt, "zstd frame", with_last_chunk(base, l, recs, Pack::kZstdNoSize));
    add("zstd-two-frames", EC::kCorrupt, "zstd frame", with_last_chunk(base, l, recs, Pack::kZstdTwoFrames));
    {
        // A byte of the compressed data changed such that zstd itself refuses the frame.
        Bytes f = with_last_chunk(base, l, recs, Pack::kZstd);
        const ChunkInfo c = chunk_info(f, l, 0);
        Bytes frame(f.begin() + long(c.offset), f.end());
        bool found = false;
        Bytes dst(c.raw);
        // Past the magic number; the frame must still parse and declare the right size.
        for (size_t i = 4; i < frame.size() && !found; ++i) {
            Bytes z = frame;
            z[i] ^= 0xFF;
            if (ZSTD_findFrameCompressedSize(z.data(), z.size()) != z.size()) continue;
            if (ZSTD_getFrameContentSize(z.data(), z.size()) != c.raw) continue;
            if (!ZSTD_isError(ZSTD_decompress(dst.data(), dst.size(), z.data(), z.size()))) continue;
            replace_last_chunk(f, l, z, L::ChunkCodec::kZstd, c.raw);
            found = true;
        }
        if (!found) die("found no zstd corruption that zstd refuses");
        add("zstd-data-corrupt", EC::kCorrupt, "decompress", std::move(f));
    }
    const size_t r = first_detailed_record(recs);
    const RecordMap m = map_general_record(recs[r]);
    auto damaged = [&](Pack pack, const std::function<void(Bytes&)>& edit) {
        std::vector<Bytes> v = recs;
        edit(v[r]);
        return with_last_chunk(base, l, v, pack);
    };
    add("record-kind-5-stored-chunk", EC::kCorrupt, "record kind", damaged(Pack::kStored, [](Bytes& rec) { rec[0] = 5; }));
    add("record-average-out-of-range", EC::kCorrupt, "average", damaged(Pack::kStored, [&](Bytes& rec) {
        Bytes big;
        L::put_varint(big, L::zigzag(int64_t(1) << 33));
        rec.erase(rec.begin() + long(m.average[0]), rec.begin() + long(m.average[1]));
        rec.insert(rec.begin() + long(m.average[0]), big.begin(), big.end());
    }));
    add("record-reserved-bit-zstd-chunk", EC::kCorrupt, "reserved",
        damaged(Pack::kZstd, [&](Bytes& rec) { rec[m.cells[0]] |= 0x80; }));
    add("record-cell-without-details", EC::kCorrupt, "without details", damaged(Pack::kZstd, [&](Bytes& rec) {
        rec[m.cells[0]] = 0;
        rec[m.cells[0] + 1] = 0;
    }));
    add("record-truncated", EC::kCorrupt, "shorter", damaged(Pack::kStored, [](Bytes& rec) { rec.pop_back(); }));
    // The first value stored in one byte.
    size_t one_byte = 0;
    for (size_t i = 0; i < m.values.size() && !one_byte; ++i) {
        size_t end = i + 1 < m.values.size() ? m.values[i + 1] : m.end;
        if (end - m.values[i] == 1) one_byte = m.values[i];
    }
    if (!one_byte) die("the must-fail base has no one-byte value");
    add("record-value-zero", EC::kCorrupt, "zero", damaged(Pack::kStored, [&](Bytes& rec) { rec[one_byte] = 0; }));
    // The same value in two bytes: not the shortest form, which 1.0 requires.
    add("record-varint-not-shortest", EC::kCorrupt, "", damaged(Pack::kStored, [&](Bytes& rec) {
        rec[one_byte] |= 0x80;
        rec.insert(rec.begin() + long(one_byte) + 1, uint8_t(0));
    }));
    add("record-trailing-byte", EC::kCorrupt, "trailing", damaged(Pack::kStored, [](Bytes& rec) { rec.push_back(2); }));
    return out;
}

void check_and_write_must_fail(const fs::path& dir, const Bytes& base) {
    std::map<std::string, std::string> expected;  // file -> error-code name
    for (const MustFail& m : make_must_fail(base)) {
        const std::string name = version_string() + "-" + m.name + ".wvol";
        const std::string want = error_code_name(m.expected);
        auto cv = CompressedVolume::from_bytes(m.bytes.empty() ? nullptr : m.bytes.data(), m.bytes.size());
        if (cv.ok()) die("must-fail file " + name + " opens without error (expected " + want + ")");
        const std::string got = error_code_name(cv.status().code());
        if (got != want)
            die("must-fail file " + name + " fails with " + got + " (\"" + cv.status().message() + "\"), expected " + want);
        Status v = validate(m.bytes.data(), m.bytes.size());
        if (v.code() != m.expected) die("validate() disagrees with from_bytes() on " + name);
        const std::string msg = cv.status().message();
        bool hint_ok = std::search(msg.begin(), msg.end(), m.hint.begin(), m.hint.end(),
                                   [](char a, char b) { return std::tolower(a) == std::tolower(b); }) != msg.end();
        std::printf("  %-52s %-19s %s\n", name.c_str(), got.c_str(), msg.c_str());
        if (!hint_ok)
            std::printf("    warning: the message does not mention \"%s\"; check it fails for the intended reason\n",
                        m.hint.c_str());
        if (!expected.emplace(name, want).second) die("two must-fail cases are named " + name);
        write_golden(dir / name, m.bytes);
    }
    merge_list(dir / "expected.txt",
               "# Files that every reader must refuse, and the error each must give (see ../README.md).\n"
               "# file error-code-name\n",
               expected);
}

}  // namespace

int main(int argc, char** argv) {
    std::string outdir;
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        if (a == "--overwrite") g_overwrite = true;
        else if (a == "-h" || a == "--help") {
            std::printf("usage: wvol_make_testvectors OUTDIR [--overwrite]\n");
            return 0;
        } else if (outdir.empty() && !a.empty() && a[0] != '-') outdir = a;
        else die("unexpected argument '" + a + "' (usage: wvol_make_testvectors OUTDIR [--overwrite])");
    }
    if (outdir.empty()) die("usage: wvol_make_testvectors OUTDIR [--overwrite]");
    const fs::path root(outdir);
    const fs::path vdir = root / version_string(), fdir = root / "must-fail";
    std::error_code ec;
    fs::create_directories(vdir, ec);
    if (ec) die("cannot create " + vdir.string() + ": " + ec.message());
    fs::create_directories(fdir, ec);
    if (ec) die("cannot create " + fdir.string() + ": " + ec.message());

    std::printf("%s:\n", vdir.string().c_str());
    auto files = make_goldens(vdir);
    const std::string base_name = version_string() + kMustFailBase;
    auto base = files.find(base_name);
    if (base == files.end()) die("the must-fail base " + base_name + " is not among the goldens");
    std::printf("%s (derived from %s):\n", fdir.string().c_str(), base_name.c_str());
    check_and_write_must_fail(fdir, base->second);
    commit();
    return 0;
}
