// wvol_make_testvectors OUTDIR [--overwrite]
//
// Writes the golden .wvol test vectors (formats/testvectors/README.md):
//   OUTDIR/v<major>.<minor>/*.wvol   small valid files, in the folder of the version the
//                                    encoder wrote into each (header bytes 8-11)
//   OUTDIR/v<major>.<minor>/digests.txt
//   OUTDIR/must-fail/*.wvol          files that must be refused, one reason each
//   OUTDIR/must-fail/expected.txt
//
// Everything is deterministic: the volumes come from integer arithmetic and a fixed
// integer hash (no <random>, no libm), and the encoder runs with one thread. Golden files
// are never changed once written: a file that exists with other contents is an error
// unless --overwrite is given (only for a version that has not been released).
//
// Each golden names the major version the encoder must write for it (1 when no block is
// exact, 2 otherwise); another one is an error. Released goldens that the encoder no
// longer reproduces are kept as they are ("frozen", see goldens()).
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
#include "record_model.h"
#include "block_gather.h"
#include "dispatch.h"
#include "digest.h"
// test_util.h checks with doctest; this generator is no doctest binary.
#define DOCTEST_CONFIG_DISABLE
#include "test_util.h"
#include "wvol/block_grid.h"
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

// Sets voxel (x, y, z) of vol.
template <class T>
void put(Volume& vol, uint32_t x, uint32_t y, uint32_t z, T v) {
    vol.set((uint64_t(z) * vol.dims.y + y) * vol.dims.x + x, v);
}

// Calls fn(x, y, z) for every voxel of the 16^3 block (bx, by, bz) inside the volume.
template <class Fn>
void for_block(const Dims& d, uint32_t bx, uint32_t by, uint32_t bz, Fn&& fn) {
    const GridCoord o{kBlockEdge * bx, kBlockEdge * by, kBlockEdge * bz};
    for (uint32_t z = o.z; z < std::min(d.z, o.z + kBlockEdge); ++z)
        for (uint32_t y = o.y; y < std::min(d.y, o.y + kBlockEdge); ++y)
            for (uint32_t x = o.x; x < std::min(d.x, o.x + kBlockEdge); ++x) fn(x, y, z);
}

// A finite float32 from a hash: any sign, exponent and mantissa except Inf/NaN, so the
// magnitudes reach 3.4e38 (|v| > 1e37 makes a lossy block exact).
float finite_float_noise(uint64_t seed, uint32_t x, uint32_t y, uint32_t z) {
    uint32_t bits = uint32_t(hash4(seed, x, y, z));
    if ((bits & 0x7F800000u) == 0x7F800000u) bits &= ~0x00800000u;
    return float_from_bits(bits);
}

// Lossy f32, 80x16x4: five blocks along x.
//   0, 2: patterned, finite: ordinary lossy records.
//   1:    2.5 everywhere, plus a quiet NaN, a NaN with a payload, +Inf, -Inf, 3e38 and
//         -3e38 at single voxels: an exact block whose lifting record is small (0x81).
//   3:    -Inf only: a lifting constant record (0x80).
//   4:    patterned with every 7th voxel one of kSpecialFloats (signaling and negative
//         NaN, subnormals, -0, FLT_MAX...): its lifting record outgrows the voxels, so it
//         is stored (kind 2).
Volume float_exact_mix(Dims d) {
    Volume vol = patterned(VoxelType::kF32, d, 11, 80);
    for_block(d, 1, 0, 0, [&](uint32_t x, uint32_t y, uint32_t z) { put(vol, x, y, z, 2.5f); });
    const uint32_t specials[] = {0x7FC00000u, 0x7FC12345u, 0x7F800000u, 0xFF800000u, 0x7F61B1E6u /* 3e38 */,
                                 0xFF61B1E6u /* -3e38 */};
    for (uint32_t i = 0; i < std::size(specials); ++i)
        put(vol, 16 + 2 * i + 1, 3 * i + 1, i % d.z, float_from_bits(specials[i]));
    for_block(d, 3, 0, 0, [&](uint32_t x, uint32_t y, uint32_t z) { put(vol, x, y, z, float_from_bits(0xFF800000u)); });
    uint32_t n = 0;
    for_block(d, 4, 0, 0, [&](uint32_t x, uint32_t y, uint32_t z) {
        if (n++ % 7 == 0) put(vol, x, y, z, float_from_bits(kSpecialFloats[(n / 7) % std::size(kSpecialFloats)]));
    });
    return vol;
}

// Lossy f32 in chunks of 4 blocks, 40x32x3: blocks (bx, by) = (0,0) patterned, (1,0)
// constant 7.25, (2,0) +Inf only, (0,1) finite float noise with one NaN, (1,1) -0.75 with
// one NaN, (2,1) patterned. Chunk 0 holds kinds 1, 0, 0x80 and 2; chunk 1 kinds 0x81 and 1.
Volume float_exact_chunks(Dims d) {
    Volume vol = patterned(VoxelType::kF32, d, 12, 40);
    for_block(d, 1, 0, 0, [&](uint32_t x, uint32_t y, uint32_t z) { put(vol, x, y, z, 7.25f); });
    for_block(d, 2, 0, 0, [&](uint32_t x, uint32_t y, uint32_t z) { put(vol, x, y, z, float_from_bits(0x7F800000u)); });
    for_block(d, 0, 1, 0, [&](uint32_t x, uint32_t y, uint32_t z) { put(vol, x, y, z, finite_float_noise(12, x, y, z)); });
    put(vol, 5, 20, 1, float_from_bits(0x7FC00000u));
    for_block(d, 1, 1, 0, [&](uint32_t x, uint32_t y, uint32_t z) { put(vol, x, y, z, -0.75f); });
    put(vol, 21, 30, 2, float_from_bits(0xFFC00001u));
    return vol;
}

// White noise over the whole range of an integer type in the block (0, 0, 0); the rest a
// gentle ramp, whose records stay small (general records, kind 1).
// (With with_noise false: the ramp alone.)
Volume noise_block(VoxelType type, Dims d, uint64_t seed, bool with_noise = true) {
    Volume vol = wvol::test::blank(type, d);
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x) {
                const uint64_t h = hash4(seed, x, y, z);
                const bool noise = with_noise && x < 16 && y < 16 && z < 16;
                const int ramp = 100 + int(y / 2 + z);
                switch (type) {
                    case VoxelType::kU8: put(vol, x, y, z, noise ? uint8_t(h) : uint8_t(ramp)); break;
                    case VoxelType::kI16: put(vol, x, y, z, noise ? int16_t(uint16_t(h)) : int16_t(-40 * ramp)); break;
                    case VoxelType::kU16: put(vol, x, y, z, noise ? uint16_t(h) : uint16_t(40 * ramp)); break;
                    case VoxelType::kF32: die("noise_block: integer types only");
                }
            }
    return vol;
}

// Lossy f32 for a scene (minor 2): a ramp along x (10 per voxel, plus 0..6), so that the
// scene [640, +inf) hides the blocks whose neighbourhood stays below 640; a NaN in block 0
// makes it exact (a lifting record), so the file is major 2 and the exact block next to
// hidden ones stays exact.
Volume scene_ramp(Dims d) {
    Volume vol = wvol::test::blank(VoxelType::kF32, d);
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x) put(vol, x, y, z, float(x * 10 + hash4(18, x, y, z) % 7));
    put(vol, 3, 2, 1, float_from_bits(0x7FC00000u));
    return vol;
}

// The same ramp in i16 without the NaN: the 3.2 golden's blocks are all coded, so that its
// one chunk is modelled.
Volume scene_ramp_i16(Dims d) {
    Volume vol = wvol::test::blank(VoxelType::kI16, d);
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x) put(vol, x, y, z, int16_t(x * 10 + hash4(18, x, y, z) % 7));
    return vol;
}

// A u8 ramp, x + 3y + 5z, whose last blocks along z are one voxel thick: their lossy
// records outgrow their voxels, so they are stored, and the footprints of their level-1
// and level-2 values reach past the volume (formats/wvol.md, "Levels of detail").
Volume ramp_edge(Dims d) {
    Volume vol = wvol::test::blank(VoxelType::kU8, d);
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x) put(vol, x, y, z, uint8_t(x + 3 * y + 5 * z));
    return vol;
}

// i16, 40x24x20: air at -3024 beside patterned tissue with a sharp edge inside the blocks
// of x 16..31, where the lossy Haar rings below -3024 and the output range clamps it; at
// keep 7 under a bound of 16 some cells keep all their details.
Volume padded_edge(Dims d) {
    Volume vol = wvol::test::blank(VoxelType::kI16, d);
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x) {
                // Integer arithmetic only, so that every machine makes the same volume.
                const int32_t tissue = 1000 + int32_t((x * x + 3 * y * y) % 97) * 4 + int32_t(z) * 6 +
                                       int32_t((x * 7 + y * 13 + z * 29) % 5);
                put(vol, x, y, z, int16_t(x < 21 ? -3024 : tissue));
            }
    return vol;
}

// Lossy f32, 37x19x13: every block is partial, and all but block (0,0) are exact, so that
// their level-1 and level-2 values are means over footprints that cross the volume's faces:
//   (0,0): patterned: a lossy record.
//   (1,0): patterned, with one voxel of 2e37 (above 1e37: exact).
//   (2,0): 0.5 everywhere, 5 voxels wide: the NaN rules of the means, one footprint each:
//          a signaling NaN on the x and z faces; +Inf then -Inf; +Inf, -Inf, then a NaN;
//          two NaNs; +Inf alone; -Inf alone; 1e30, 1 and -1e30, whose sum rounds.
//   (0,1): -Inf only, 3 voxels high: a lifting constant record.
//   (1,1): finite float noise with one NaN: stored.
//   (2,1): patterned, 5x3x13, with a NaN on the y face and distinct values in the corner
//          footprint (the replicated voxel counts once per padding voxel it stands for).
Volume float_edge_specials(Dims d) {
    Volume vol = patterned(VoxelType::kF32, d, 19, 60);
    put(vol, 20, 5, 7, 2e37f);
    for_block(d, 2, 0, 0, [&](uint32_t x, uint32_t y, uint32_t z) { put(vol, x, y, z, 0.5f); });
    const float inf = std::numeric_limits<float>::infinity();
    put(vol, 36, 0, 12, float_from_bits(0x7FA00001u));
    put(vol, 32, 2, 0, inf);
    put(vol, 33, 2, 0, -inf);
    put(vol, 34, 2, 0, inf);
    put(vol, 35, 2, 0, -inf);
    put(vol, 34, 3, 0, float_from_bits(0x7FC12345u));
    put(vol, 32, 6, 0, float_from_bits(0xFFBFFFFFu));
    put(vol, 33, 6, 0, float_from_bits(0x7FC00000u));
    put(vol, 32, 8, 0, inf);
    put(vol, 32, 12, 0, -inf);
    for (uint32_t z = 0; z < 2; ++z)
        for (uint32_t y = 10; y < 12; ++y)
            for (uint32_t x = 32; x < 34; ++x) put(vol, x, y, z, 0.0f);
    put(vol, 32, 10, 0, 1e30f);
    put(vol, 33, 10, 0, 1.0f);
    put(vol, 32, 11, 0, -1e30f);
    for_block(d, 0, 1, 0, [&](uint32_t x, uint32_t y, uint32_t z) { put(vol, x, y, z, -inf); });
    for_block(d, 1, 1, 0, [&](uint32_t x, uint32_t y, uint32_t z) {
        put(vol, x, y, z, finite_float_noise(19, x, y, z));
    });
    put(vol, 20, 17, 4, float_from_bits(0x7FC00000u));
    put(vol, 35, 18, 5, float_from_bits(0x7FC00ABCu));
    put(vol, 36, 16, 12, 3.0f);
    put(vol, 36, 17, 12, 7.0f);
    put(vol, 36, 18, 12, 1000.0f);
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

// Released must-fail cases that a later reader accepts, so they no longer test anything:
// commit() deletes their files and merge_list() drops their lines. The only way a
// released vector goes away; each needs its reason.
struct Retired {
    const char* file;
    const char* why;
};
const Retired kRetired[] = {
    {"v1.0-major-version-2.wvol", "major 2 is a supported version since format 2.0 (now v1.0-major-version-3.wvol)"},
    {"v1.0-major-version-3.wvol", "major 3 is a supported version since format 3.0 (now v1.0-major-version-4.wvol)"},
};
bool is_retired(const std::string& file) {
    for (const Retired& r : kRetired)
        if (file == r.file) return true;
    return false;
}
std::vector<fs::path> g_remove;  // retired files to delete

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
    int removed = 0;
    for (const fs::path& path : g_remove) {
        std::error_code ec;
        if (fs::remove(path, ec)) {
            std::printf("removed %s (retired)\n", path.string().c_str());
            ++removed;
        } else if (ec) {
            die("cannot remove " + path.string() + ": " + ec.message());
        }
    }
    std::printf("%d file(s) written, %d unchanged, %d removed\n", written, unchanged, removed);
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
            if (is_retired(line.substr(0, sp))) continue;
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
    uint64_t index = 0;                // first block-index entry: header_size
    uint64_t chunk_table = 0;          // first chunk-table entry
    uint64_t table_end = 0;            // where the header+index checksum is stored
    uint64_t chunk_entry(uint32_t ci) const { return chunk_table + uint64_t(ci) * L::kChunkEntryBytes; }
    uint64_t index_entry(uint64_t b) const { return index + b * L::kIndexEntryBytes; }
};

Layout layout_of(const Bytes& f) {
    Layout l;
    const uint8_t* h = f.data();
    l.nblocks =
        BlockGrid(Dims{L::get_u32(h + L::hdr::kDimX), L::get_u32(h + L::hdr::kDimY), L::get_u32(h + L::hdr::kDimZ)})
            .count();
    l.nchunks = L::get_u32(h + L::hdr::kChunkCount);
    l.index = L::get_u32(h + L::hdr::kHeaderSize);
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
    } else if (c.codec == uint8_t(L::ChunkCodec::kModel)) {
        const uint32_t bpc = L::get_u32(f.data() + L::hdr::kBlocksPerChunk);
        std::vector<uint32_t> sizes, stored_sizes;
        const Dims d{L::get_u32(f.data() + L::hdr::kDimX), L::get_u32(f.data() + L::hdr::kDimY),
                     L::get_u32(f.data() + L::hdr::kDimZ)};
        const uint64_t vsize = voxel_size(VoxelType(f[L::hdr::kVoxelType]));
        for (uint64_t b = uint64_t(ci) * bpc; b < std::min<uint64_t>(l.nblocks, uint64_t(ci + 1) * bpc); ++b) {
            sizes.push_back(L::get_u32(f.data() + l.index_entry(b) + 4));
            stored_sizes.push_back(uint32_t(L::stored_record_bytes(BlockGrid(d).extent(b), vsize)));
        }
        const Status s = L::model_decode_chunk(f.data() + c.offset, c.stored, sizes, stored_sizes, raw);
        if (!s.ok() || raw.size() != c.raw) die("cannot decode modelled chunk " + std::to_string(ci));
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

// A level-9 frame with one frame parameter changed from zstd's default.
Bytes zstd_frame_with(const Bytes& raw, ZSTD_cParameter param, int value) {
    ZSTD_CCtx* cctx = ZSTD_createCCtx();
    if (!cctx) die("cannot create a zstd context");
    ZSTD_CCtx_setParameter(cctx, ZSTD_c_compressionLevel, 9);
    ZSTD_CCtx_setParameter(cctx, param, value);
    Bytes z(ZSTD_compressBound(raw.size()));
    size_t n = ZSTD_compress2(cctx, z.data(), z.size(), raw.data(), raw.size());
    ZSTD_freeCCtx(cctx);
    if (ZSTD_isError(n)) die("zstd compression failed");
    z.resize(n);
    return z;
}

// Frame without the Frame_Content_Size field.
Bytes zstd_frame_without_size(const Bytes& raw) {
    return zstd_frame_with(raw, ZSTD_c_contentSizeFlag, 0);
}

// Frame with a Content_Checksum (Content_Checksum_flag set).
Bytes zstd_frame_with_checksum(const Bytes& raw) {
    return zstd_frame_with(raw, ZSTD_c_checksumFlag, 1);
}

// A single-segment `frame` rewritten to declare the window of Window_Descriptor byte
// `window` (RFC 8878, 3.1.1.1.2), with a 4-byte Frame_Content_Size; its blocks unchanged.
Bytes zstd_frame_with_window(const Bytes& frame, uint8_t window) {
    const uint8_t fhd = frame[4];
    if (!(fhd & 0x20) || (fhd & 0x03))
        die("zstd_frame_with_window: not a single-segment frame without dictionary");
    const size_t fcs_bytes[] = {1, 2, 4, 8};
    const unsigned long long content = ZSTD_getFrameContentSize(frame.data(), frame.size());
    Bytes z(frame.begin(), frame.begin() + 4);
    z.push_back(uint8_t(2 << 6 | (fhd & 0x04)));  // FCS_Field_Size 4 bytes, checksum flag kept
    z.push_back(window);
    uint8_t fcs[4];
    L::put_u32(fcs, uint32_t(content));
    z.insert(z.end(), fcs, fcs + 4);
    z.insert(z.end(), frame.begin() + long(5 + fcs_bytes[fhd >> 6]), frame.end());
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

enum class Pack {
    kStored,
    kZstd,
    kZstdNoSize,
    kZstdTwoFrames,
    kZstdWindow2p27,       // declaring a Window_Size of 2^27
    kZstdWindowAbove2p27,  // ... of 2^27 + 2^24
    kZstdChecksum,         // with a Content_Checksum
    kZstdWrongChecksum,    // ... that does not match
};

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
        case Pack::kZstdWindow2p27:
        case Pack::kZstdWindowAbove2p27: {
            // Window_Descriptor: exponent 17 (2^27), mantissa 0 or 1 (+ 2^27 / 8).
            const uint8_t window = pack == Pack::kZstdWindow2p27 ? 0x88 : 0x89;
            const Bytes z = zstd_frame_with_window(zstd_frame(raw), window);
            replace_last_chunk(f, l, z, L::ChunkCodec::kZstd, n);
            break;
        }
        case Pack::kZstdChecksum:
            replace_last_chunk(f, l, zstd_frame_with_checksum(raw), L::ChunkCodec::kZstd, n);
            break;
        case Pack::kZstdWrongChecksum: {
            Bytes z = zstd_frame_with_checksum(raw);
            z.back() ^= 0x01;  // in the frame's checksum; the chunk checksum is recomputed below
            replace_last_chunk(f, l, z, L::ChunkCodec::kZstd, n);
            break;
        }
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
    if ((r.u8() & ~L::kLiftingRecordFlag) != uint8_t(L::RecordKind::kGeneral)) die("map_general_record: not a general record");
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        m.average.push_back(at());
        r.svarint();
    }
    m.cell_mask = at();
    uint64_t mask = r.u64();
    size_t n_values = 0;
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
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
    int major = 1;    // the major version the encoder must write for it
    // Released under this version ("v1.0") and no longer reproduced by the encoder: the
    // released file stays as it is and is checked against the new encoding instead.
    const char* frozen = nullptr;
    // Non-default placement (origin, direction) makes the encoder write minor 1.
    bool placed = false;
    // A scene (EncodeOptions::scene) makes it write minor 2.
    Scene scene = {};
    double max_error = 0;  // EncodeOptions::max_error (major 3)
    double spacing[3] = {1, 1, 1}, origin[3] = {0, 0, 0}, direction[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    VolumeView view() const {
        VolumeView v = volume.view();
        for (int i = 0; i < 3; ++i) v.spacing[i] = spacing[i];
        for (int i = 0; i < 3; ++i) v.origin[i] = origin[i];
        for (int i = 0; i < 9; ++i) v.direction[i] = direction[i];
        return v;
    }
};

// The placement of the minor-1 goldens: an oblique CT-like frame (a rotation of 30 degrees
// about z, then the z axis flipped), origin and spacing as a scanner would give them.
constexpr double kPlacedSpacing[3] = {0.48828125, 0.48828125, 2.5};
constexpr double kPlacedOrigin[3] = {-125.5, -98.25, 1012.75};
constexpr double kPlacedDirection[9] = {0.8660254037844387, -0.5, 0, 0.5, 0.8660254037844387, 0, 0, 0, -1};

// The scene of the minor-2 golden: two intervals, one unbounded below, and a text whose
// length (136 bytes) leaves 4 bytes of padding.
const Scene kGoldenScene = {
    {{-std::numeric_limits<double>::infinity(), -50}, {640, std::numeric_limits<double>::infinity()}},
    "{\"transfer_functions\":[{\"name\":\"low\",\"opacity\":[[-60,0.5],[-50,0]]},"
    "{\"name\":\"high\",\"opacity\":[[640,0],[700,0.8]]}],\"note\":\"golden v2.2\"}"};

std::string version_string(unsigned major, unsigned minor) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "v%u.%u", major, minor);
    return buf;
}

// The version a file says it is (header bytes 8-11), as "v<major>.<minor>".
std::string version_of(const Bytes& f) {
    return version_string(L::get_u16(f.data() + L::hdr::kMajor), L::get_u16(f.data() + L::hdr::kMinor));
}

std::string golden_name(const Golden& g, const std::string& version) {
    const Dims& d = g.volume.dims;
    std::string name = version + "-" + voxel_type_name(g.volume.type) + "-" +
                       (g.lossless ? std::string("lossless") : "lossy-keep" + std::to_string(g.keep));
    if (!g.tag.empty()) name += "-" + g.tag;
    return name + "-" + std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z) + ".wvol";
}

std::vector<Golden> goldens() {
    std::vector<Golden> g;
    auto add = [&](int major, std::string tag, Volume v, bool lossless, int keep, uint32_t bpc = 64,
                   const char* frozen = nullptr) {
        g.push_back({std::move(tag), std::move(v), lossless, keep, bpc, major, frozen});
    };
    auto place = [&] {
        Golden& last = g.back();
        last.placed = true;
        std::copy(kPlacedSpacing, kPlacedSpacing + 3, last.spacing);
        std::copy(kPlacedOrigin, kPlacedOrigin + 3, last.origin);
        std::copy(kPlacedDirection, kPlacedDirection + 9, last.direction);
    };
    // Released as 1.0. The encoder of 2.0 still writes these four byte for byte.
    add(1, "", patterned(VoxelType::kU16, {16, 16, 16}, 4, 200), false, 3);
    add(1, "", patterned(VoxelType::kF32, {20, 9, 7}, 5, 100), false, 10);
    add(1, "constant", constant(VoxelType::kI16, {40, 3, 5}, int16_t(-1234)), true, 0);
    // 6 blocks in chunks of 4: two chunks, the last one partial.
    add(1, "bpc4", patterned(VoxelType::kU8, {48, 32, 16}, 9, 400), false, 5, 4);
    // Released as 1.0 and frozen: for these inputs the 2.0 encoder makes some blocks exact
    // (stored where the voxels are smaller than the lifting or lossy record, e.g. noisy
    // lossless blocks and thin edge blocks), so it writes 2.0 files. The 1.0 files stay.
    add(2, "", patterned(VoxelType::kI16, {33, 17, 20}, 1, 300), false, 7, 64, "v1.0");
    add(2, "", patterned(VoxelType::kU8, {15, 16, 17}, 2, 600), true, 0, 64, "v1.0");
    add(2, "", patterned(VoxelType::kI16, {20, 20, 3}, 3, 2000), true, 0, 64, "v1.0");
    add(2, "", constant(VoxelType::kU16, {1, 1, 1}, uint16_t(65535)), true, 0, 64, "v1.0");
    add(2, "", patterned(VoxelType::kU16, {19, 6, 4}, 10, 3000), true, 0, 64, "v1.0");
    add(2, "nan-inf", float_specials({9, 9, 9}), true, 0, 64, "v1.0");
    add(2, "nan-block", float_nan_block({18, 5, 5}), true, 0, 64, "v1.0");
    add(2, "", patterned(VoxelType::kI16, {17, 17, 1}, 8, 500), false, 100, 64, "v1.0");
    // 2.0: exact blocks.
    add(2, "nan-inf", float_exact_mix({80, 16, 4}), false, 10);
    add(2, "noise", noise_block(VoxelType::kU8, {20, 16, 3}, 13), true, 0);
    add(2, "noise", noise_block(VoxelType::kI16, {20, 16, 2}, 14), false, 100);
    // Thin edge blocks (1 voxel wide, a few voxels long): their lossy records, with 64
    // averages, outgrow their voxels.
    add(2, "edge", patterned(VoxelType::kU16, {33, 17, 4}, 15, 300), false, 7);
    // Frozen since 3.0: its constant block (record 0) is now coded exactly (0x80).
    add(2, "bpc4", float_exact_chunks({40, 32, 3}), false, 20, 4, "v2.0");
    // Minor 1: geometry in the header, without exact blocks (1.1) and with them (2.1).
    add(1, "placed", patterned(VoxelType::kI16, {20, 18, 9}, 16, 300), false, 7);
    place();
    add(2, "placed", noise_block(VoxelType::kU8, {20, 16, 3}, 17), true, 0);
    place();
    // Minor 2: a scene. Blocks 1 and 2 are hidden, block 0 is exact, 3 to 5 are seen.
    add(2, "scene", scene_ramp({96, 16, 8}), false, 10);
    g.back().scene = kGoldenScene;
    // Text revision 2, levels of detail: exact blocks of lossy files at the volume's edge,
    // whose level-1 and level-2 footprints reach past it.
    add(2, "ramp-edge", ramp_edge({37, 19, 17}), false, 10);
    add(2, "edge-nan-inf", float_edge_specials({37, 19, 13}), false, 10);
    // 3.0: modelled chunks (chunk codec 2), of each voxel type, both transforms, exact
    // blocks (lifting and stored records) among lossy ones, several chunks; 3.1 and 3.2
    // with a placement and a scene.
    add(3, "", patterned(VoxelType::kI16, {33, 17, 20}, 1, 300), false, 7);
    add(3, "bpc4", patterned(VoxelType::kU8, {48, 32, 16}, 9, 400), false, 5, 4);
    add(3, "", patterned(VoxelType::kU16, {19, 6, 4}, 10, 3000), true, 0);
    add(3, "nan-inf", float_exact_mix({80, 16, 4}), false, 10);
    add(3, "", patterned(VoxelType::kF32, {20, 9, 7}, 5, 100), true, 0);
    add(3, "placed", patterned(VoxelType::kI16, {20, 18, 9}, 16, 300), false, 7);
    place();
    add(3, "scene", scene_ramp_i16({96, 16, 8}), false, 10);
    g.back().scene = kGoldenScene;
    // 3.2 text revision 2: a recorded error bound and the output range.
    add(3, "bound16", padded_edge({40, 24, 20}), false, 7);
    g.back().max_error = 16;
    return g;
}

constexpr size_t kMaxGoldenBytes = 40 * 1024;
constexpr size_t kMaxTotalBytes = 300 * 1024;

// Every option is set here, so a change of the library's defaults cannot change a golden.
EncodeOptions encode_options(const Golden& g, int threads) {
    EncodeOptions o;
    o.keep_percent = g.lossless ? 7.0 : double(g.keep);
    o.lossless = g.lossless;
    o.threads = threads;
    o.zstd_level = 9;
    // Major 3 is what the modelled entropy stage adds; every earlier golden is zstd's.
    o.entropy = g.major == 3 ? EntropyStage::kModel : EntropyStage::kZstd;
    o.blocks_per_chunk = g.blocks_per_chunk;
    o.max_voxels = uint64_t(1) << 34;
    o.step_ratio = 1.0;
    o.scene = g.scene;
    o.max_error = g.max_error;
    return o;
}

Bytes decode_bytes(const CompressedVolume& cv, int threads) {
    Bytes out(size_t(cv.info().original_bytes));
    Status s = cv.decode(out.data(), out.size(), threads);
    if (!s.ok()) die("decode failed: " + s.message());
    return out;
}

// ---- records, as the checks below see them ----

// Every block's record, in block order, over all chunks.
std::vector<Bytes> all_records(const Bytes& f) {
    const Layout l = layout_of(f);
    const uint32_t bpc = L::get_u32(f.data() + L::hdr::kBlocksPerChunk);
    std::vector<Bytes> recs;
    for (uint32_t ci = 0; ci < l.nchunks; ++ci) {
        const Bytes raw = chunk_raw(f, l, ci);
        for (uint64_t b = uint64_t(ci) * bpc; b < std::min<uint64_t>(l.nblocks, uint64_t(ci + 1) * bpc); ++b) {
            const uint8_t* e = f.data() + l.index_entry(b);
            const uint32_t off = L::get_u32(e), size = L::get_u32(e + 4);
            if (size == 0 || uint64_t(off) + size > raw.size()) die("all_records: bad index entry");
            recs.emplace_back(raw.begin() + off, raw.begin() + off + size);
        }
    }
    return recs;
}

bool file_lossless(const Bytes& f) { return f[L::hdr::kTransform] == uint8_t(L::Transform::kHaarLifting); }

constexpr uint8_t kStoredKind = uint8_t(L::RecordKind::kStored);
constexpr uint8_t kLifting = L::kLiftingRecordFlag;

// Exact: stored, or a lifting record in a lossy file (formats/wvol.md, "Exact blocks").
bool exact_record(const Bytes& rec, bool lossless) {
    return rec[0] == kStoredKind || (!lossless && (rec[0] & kLifting));
}

// Values a record codes (what kept_details counts): those of general records only.
uint64_t coded_values(const Bytes& rec) {
    return (rec[0] & ~kLifting) == uint8_t(L::RecordKind::kGeneral) ? map_general_record(rec).values.size() : 0;
}

// The voxels of block b (in-volume part, x fastest), native byte order.
Bytes block_voxels(const Bytes& vol, const Dims& d, VoxelType type, uint64_t b) {
    const size_t w = voxel_size(type);
    const BlockGrid grid(d);
    const GridCoord o = grid.origin(b);
    const Dims e = grid.extent(b);
    Bytes out;
    for (uint32_t z = o.z; z < o.z + e.z; ++z)
        for (uint32_t y = o.y; y < o.y + e.y; ++y) {
            const uint8_t* row = vol.data() + ((uint64_t(z) * d.y + y) * d.x + o.x) * w;
            out.insert(out.end(), row, row + e.x * w);
        }
    return out;
}

// What the record kinds of a file are, for the coverage checks.
struct KindCount {
    std::map<uint8_t, uint64_t> kinds;  // kind byte -> records
    uint64_t exact = 0, stored = 0, values = 0;
    uint64_t small_stored = 0;          // stored records of blocks with fewer than 64 voxels
    // Axes (bit 0 x, 1 y, 2 z) along which an exact block ends inside a cell, so that
    // footprints of its level-2 values reach past the volume.
    unsigned exact_partial_axes = 0;
    std::string summary;                // the kinds in block order (hex), chunks split by '|'
};

KindCount count_kinds(const Bytes& f, const Dims& d) {
    KindCount k;
    const bool lossless = file_lossless(f);
    const std::vector<Bytes> recs = all_records(f);
    const uint32_t bpc = L::get_u32(f.data() + L::hdr::kBlocksPerChunk);
    for (uint64_t b = 0; b < recs.size(); ++b) {
        const Bytes& r = recs[b];
        char buf[8];
        std::snprintf(buf, sizeof buf, "%s%X", b == 0 ? "" : b % bpc == 0 ? " | " : " ", unsigned(r[0]));
        k.summary += buf;
        ++k.kinds[r[0]];
        k.exact += exact_record(r, lossless);
        if (exact_record(r, lossless)) {
            const Dims e = BlockGrid(d).extent(b);
            k.exact_partial_axes |=
                unsigned(e.x % 4 != 0) | unsigned(e.y % 4 != 0) << 1 | unsigned(e.z % 4 != 0) << 2;
        }
        k.values += coded_values(r);
        if (r[0] == kStoredKind) {
            ++k.stored;
            if (BlockGrid(d).extent(b).count() < 64) ++k.small_stored;
        }
    }
    return k;
}

// A new encoding of a frozen golden must differ from the released file only where the
// new one has exact blocks: same header fields (but the version, kept_details and the
// sizes), the same record and min-max for every other block. Returns the exact blocks.
std::string compare_to_released(const std::string& name, const Bytes& now, const Bytes& released) {
    namespace H = L::hdr;
    const int released_major = L::get_u16(released.data() + H::kMajor);
    if (released_major != 1 && released_major != 2) die(name + ": the released file is not major 1 or 2");
    auto same = [&](size_t from, size_t to) {
        return std::equal(now.begin() + long(from), now.begin() + long(to), released.begin() + long(from));
    };
    if (!same(H::kMinor, H::kKeptDetails) || !same(H::kBlocksPerChunk, H::kPayloadBytes) ||
        !same(H::kFlags, L::kHeaderBytes))
        die(name + ": the new encoding differs from the released file in the header, not only in exact blocks");
    const Layout l = layout_of(now), lr = layout_of(released);
    if (l.nblocks != lr.nblocks || l.nchunks != lr.nchunks) die(name + ": block or chunk count changed");
    const bool lossless = file_lossless(now);
    const std::vector<Bytes> a = all_records(now), r = all_records(released);
    std::string exact;
    for (uint64_t b = 0; b < l.nblocks; ++b) {
        if (exact_record(a[b], lossless)) {
            char buf[48];
            std::snprintf(buf, sizeof buf, "%s%" PRIu64 ":%X(%zu<-%zu B)", exact.empty() ? "" : " ", b, unsigned(a[b][0]),
                          a[b].size(), r[b].size());
            exact += buf;
            continue;
        }
        if (a[b] != r[b] || !std::equal(now.begin() + long(l.index_entry(b) + 8), now.begin() + long(l.index_entry(b) + 16),
                                        released.begin() + long(lr.index_entry(b) + 8)))
            die(name + ": block " + std::to_string(b) + " is not exact and yet differs from the released file");
    }
    if (exact.empty()) die(name + ": differs from the released file, but has no exact block");
    return exact;
}

// Checks one encoding: header, decoding (any thread count), validate(), round trip,
// exact blocks decoding bit for bit, the counts of exact and stored blocks and of
// kept details, and the version (2 exactly when some block is exact).
KindCount check_encoding(const std::string& name, const Golden& g, const Bytes& file, const EncodeStats& stats) {
    auto cv = CompressedVolume::from_bytes(file.data(), file.size());
    if (!cv.ok()) die(name + ": does not open: " + cv.status().message());
    const VolumeInfo& info = cv->info();
    if (!(info.dims == g.volume.dims) || info.type != g.volume.type || info.lossless != g.lossless ||
        info.version_major != L::get_u16(file.data() + L::hdr::kMajor) ||
        info.version_minor != L::get_u16(file.data() + L::hdr::kMinor))
        die(name + ": header does not describe the input");
    const VolumeView placed = g.view();
    const int minor = L::get_u16(file.data() + L::hdr::kMinor);
    if (minor != (!g.scene.visible.empty() ? 2 : g.placed ? 1 : 0) ||
        !std::equal(info.spacing, info.spacing + 3, placed.spacing) ||
        !std::equal(info.origin, info.origin + 3, placed.origin) ||
        !std::equal(info.direction, info.direction + 9, placed.direction))
        die(name + ": minor version or geometry does not describe the input");
    if (info.scene_visible.size() != g.scene.visible.size() || info.scene_description != g.scene.description)
        die(name + ": the scene does not come back");
    for (size_t i = 0; i < g.scene.visible.size(); ++i)
        if (info.scene_visible[i].lo != g.scene.visible[i].lo || info.scene_visible[i].hi != g.scene.visible[i].hi)
            die(name + ": scene interval " + std::to_string(i) + " does not come back");
    Bytes decoded = decode_bytes(*cv, 1);
    if (decode_bytes(*cv, 4) != decoded) die(name + ": decoding depends on the thread count");
    if (g.lossless && decoded != g.volume.bytes) die(name + ": lossless round trip is not bit-exact");
    Status v = validate(file.data(), file.size());
    if (!v.ok()) die(name + ": validate() fails: " + v.message());

    const KindCount k = count_kinds(file, info.dims);
    const std::vector<Bytes> recs = all_records(file);
    for (uint64_t b = 0; b < recs.size(); ++b) {
        if (!exact_record(recs[b], g.lossless)) continue;
        if (block_voxels(decoded, info.dims, info.type, b) != block_voxels(g.volume.bytes, info.dims, info.type, b))
            die(name + ": exact block " + std::to_string(b) + " does not decode to its voxels bit for bit");
        if (recs[b][0] == kStoredKind && recs[b].size() != L::stored_record_bytes(BlockGrid(info.dims).extent(b), voxel_size(info.type)))
            die(name + ": stored record of block " + std::to_string(b) + " has the wrong size");
    }
    const int major = L::get_u16(file.data() + L::hdr::kMajor);
    const Layout lay = layout_of(file);
    bool modelled = false;
    for (uint32_t ci = 0; ci < lay.nchunks; ++ci) modelled |= chunk_info(file, lay, ci).codec == uint8_t(L::ChunkCodec::kModel);
    // Major 3 exactly when a chunk is modelled or the header records a bound or an output range.
    const bool major3_header = L::get_u32(file.data() + L::hdr::kFlags) != 0 || L::get_f64(file.data() + L::hdr::kMaxError) != 0;
    if ((major == 3) != (modelled || major3_header))
        die(name + ": major " + std::to_string(major) + (modelled ? " with" : " without") + " modelled chunks");
    if (major3_header && g.major != 3) die(name + ": a bound or an output range below major 3");
    if (major < 3 && (major == 2) != (k.exact > 0)) die(name + ": major " + std::to_string(major) + " with " + std::to_string(k.exact) + " exact block(s)");
    if (stats.exact_blocks != k.exact || stats.stored_blocks != k.stored)
        die(name + ": EncodeStats says " + std::to_string(stats.exact_blocks) + " exact / " +
            std::to_string(stats.stored_blocks) + " stored blocks, the records " + std::to_string(k.exact) + " / " +
            std::to_string(k.stored));
    // (VolumeInfo::exact_blocks is documented for lossy files only.)
    if (!g.lossless && info.exact_blocks != k.exact)
        die(name + ": VolumeInfo::exact_blocks is " + std::to_string(info.exact_blocks));
    if (info.kept_details != k.values || stats.kept_details != k.values)
        die(name + ": kept_details is not the number of coded values (" + std::to_string(k.values) + ")");
    return k;
}

// A scene golden against the same input encoded without the scene: hidden blocks (as the
// encoder counts them) lose their details and nothing else; every other record and min-max
// is the same. The scene's text leaves padding, for the must-fail case that damages it.
void check_scene(const std::string& name, const Golden& g, const Bytes& file, const EncodeStats& stats) {
    EncodeOptions o = encode_options(g, 1);
    o.scene = {};
    auto plain = encode(g.view(), o);
    if (!plain.ok()) die(name + ": encode without the scene failed");
    const std::vector<Bytes> a = all_records(file), r = all_records(plain->bytes);
    const Layout l = layout_of(file), lr = layout_of(plain->bytes);
    uint64_t dropped_blocks = 0, dropped = 0;
    for (uint64_t b = 0; b < a.size(); ++b) {
        const bool same_range = std::equal(file.begin() + long(l.index_entry(b) + 8), file.begin() + long(l.index_entry(b) + 16),
                                           plain->bytes.begin() + long(lr.index_entry(b) + 8));
        if (a[b] == r[b] && same_range) continue;
        if (coded_values(a[b]) != 0 || (a[b][0] & kLifting) || a[b][0] == kStoredKind)
            die(name + ": block " + std::to_string(b) + " differs from the encode without the scene, yet keeps details");
        ++dropped_blocks;
        dropped += coded_values(r[b]);
    }
    if (dropped_blocks == 0 || dropped_blocks != stats.hidden_blocks || dropped != stats.dropped_details)
        die(name + ": " + std::to_string(dropped_blocks) + " blocks dropped " + std::to_string(dropped) +
            " details; EncodeStats says " + std::to_string(stats.hidden_blocks) + " hidden blocks, " +
            std::to_string(stats.dropped_details) + " dropped details");
    if (file.size() > plain->bytes.size() + L::kHeaderBytesMinor2 + 8 + L::scene_section_bytes(g.scene.visible.size(), g.scene.description.size()))
        die(name + ": larger than the encode without the scene plus its header");
    if (L::scene_content_bytes(g.scene.visible.size(), g.scene.description.size()) % 8 == 0)
        die(name + ": the scene leaves no padding");
}

// ---------------------------------------------------------------------------------
// Levels of detail as formats/wvol.md ("Levels of detail") defines them, computed from
// the records and the level-0 voxels apart from the reader's level code: a level digest
// is recorded only when the reader reproduces this model bit for bit.
// ---------------------------------------------------------------------------------

// The average and level-2 details of one cell of a kind-0/1 record (kind bit 7 ignored).
struct CellLevel2 {
    int64_t average = 0;
    int64_t d2[8] = {};  // d2[1..7], 0 when not stored
};

std::vector<CellLevel2> level2_coefficients(const Bytes& rec) {
    std::vector<CellLevel2> cells(wvol::kCellsPerBlock);
    L::ByteReader r{rec.data(), rec.data() + rec.size()};
    if ((r.u8() & ~kLifting) == uint8_t(L::RecordKind::kConstant)) {
        const int64_t a = r.svarint();
        for (CellLevel2& c : cells) c.average = a;
        return cells;
    }
    int64_t sum = 0;
    for (CellLevel2& c : cells) c.average = sum += r.svarint();
    const uint64_t cell_mask = r.u64();
    std::vector<uint64_t> masks;  // the coefficient mask M of each listed cell
    for (int c = 0; c < int(wvol::kCellsPerBlock); ++c) {
        if (!(cell_mask >> c & 1)) continue;
        uint64_t m = uint64_t(r.u8()) << 1;
        const uint8_t presence = r.u8();
        for (int g = 0; g < 8; ++g)
            if (presence >> g & 1) m |= uint64_t(r.u8()) << (8 + 7 * g);
        masks.push_back(m);
    }
    auto m = masks.begin();
    for (int c = 0; c < int(wvol::kCellsPerBlock); ++c) {
        if (!(cell_mask >> c & 1)) continue;
        for (int i = 1; i < L::kCoefsPerCell; ++i)
            if (*m >> i & 1) {
                const int64_t q = r.svarint();
                if (i < 8) cells[size_t(c)].d2[i] = q;
            }
        ++m;
    }
    if (r.bad || r.p != r.end) die("level model: cannot parse a record");
    return cells;
}

template <class T>
T lossless_voxel(int64_t v) {
    if constexpr (std::is_same_v<T, float>) {
        return std::bit_cast<float>(L::ordered_to_float_bits(v));
    } else {
        return T(std::clamp<int64_t>(v, std::numeric_limits<T>::min(), std::numeric_limits<T>::max()));
    }
}

// Level 2 of a cell, or level 1 of its group g, from a coded record's coefficients.
// The output range of a major-3 header (formats/wvol.md, "Error bound and output range"):
// [-inf, inf] without its flag.
// Integer types as formats/wvol.md gives them (NaN becomes lo), which is also f32's for
// the values the goldens hold (no NaN reaches a coded block's output).
struct OutputRange {
    float lo = -std::numeric_limits<float>::infinity(), hi = std::numeric_limits<float>::infinity();
    float operator()(float v) const {
        if (!(lo > -std::numeric_limits<float>::infinity())) return v;
        v = v > lo ? v : lo;
        return v < hi ? v : hi;
    }
};

OutputRange output_range(const Bytes& f) {
    OutputRange r;
    if (L::get_u16(f.data() + L::hdr::kMajor) >= 3 && (L::get_u32(f.data() + L::hdr::kFlags) & L::kFlagClamp)) {
        r.lo = L::get_f32(f.data() + L::hdr::kClampMin);
        r.hi = L::get_f32(f.data() + L::hdr::kClampMax);
    }
    return r;
}

template <class T>
T coded_level(const CellLevel2& cell, bool lossless, float step_average, float step_level2, int level,
              int g, const OutputRange& clamp) {
    if (lossless) {
        int64_t v[8] = {cell.average};
        std::copy(cell.d2 + 1, cell.d2 + 8, v + 1);
        L::lift_inverse8(v);
        return lossless_voxel<T>(level == 2 ? cell.average : v[g]);
    }
    float v[8] = {L::dequantize(cell.average, step_average)};
    for (int k = 1; k < 8; ++k) v[k] = L::dequantize(cell.d2[k], step_level2);
    L::wht8(v);
    return L::to_voxel<T>(clamp(level == 2 ? L::dequantize(cell.average, step_average) : v[g]));
}

// A stored block of a lossless file: the low passes of the forward lifting of the cell at
// (cx, cy, cz), whose voxels `at` reads with edge replication.
template <class T, class At>
T lifted_level(const At& at, uint32_t cx, uint32_t cy, uint32_t cz, int level, int g) {
    int64_t s[8];
    for (int h = 0; h < 8; ++h) {
        int64_t t[8];
        for (int p = 0; p < 8; ++p) {
            const T v = at(cx + 2 * (h & 1) + (p & 1), cy + 2 * (h >> 1 & 1) + (p >> 1 & 1),
                           cz + 2 * (h >> 2) + (p >> 2));
            if constexpr (std::is_same_v<T, float>) {
                t[p] = L::float_bits_to_ordered(std::bit_cast<uint32_t>(v));
            } else {
                t[p] = v;
            }
        }
        L::lift_forward8(t);
        s[h] = t[0];
    }
    if (level == 1) return lossless_voxel<T>(s[g]);
    L::lift_forward8(s);
    return lossless_voxel<T>(s[0]);
}

// An exact block of a lossy file: the mean of the footprint of (x, y, z), n voxels a side,
// read with edge replication, its NaN spelled out as the text gives it.
template <class T, class At>
T clamped_mean(const At& at, uint32_t x, uint32_t y, uint32_t z, uint32_t n) {
    double sum = 0;
    int infinity = 0;  // the sign of the infinities read so far
    for (uint32_t k = 0; k < n; ++k)
        for (uint32_t j = 0; j < n; ++j)
            for (uint32_t i = 0; i < n; ++i) {
                const T v = at(n * x + i, n * y + j, n * z + k);
                if constexpr (std::is_same_v<T, float>) {
                    if (std::isnan(v)) return std::bit_cast<float>(std::bit_cast<uint32_t>(v) | 0x00400000u);
                    if (std::isinf(v)) {
                        if (infinity == (v > 0 ? -1 : 1)) return std::bit_cast<float>(0xFFC00000u);
                        infinity = v > 0 ? 1 : -1;
                    }
                }
                sum += double(v);
            }
    return L::to_voxel<T>(float(sum / double(n * n * n)));
}

// The whole volume at `level` (1 or 2), native order, x fastest, from the model.
template <class T>
Bytes model_level(const Bytes& file, const Bytes& voxels, const Dims& d, int level) {
    const bool lossless = file_lossless(file);
    const float step_average = L::get_f32(file.data() + L::hdr::kStepAverage);
    const float step_level2 = L::get_f32(file.data() + L::hdr::kStepLevel2);
    const std::vector<Bytes> recs = all_records(file);
    std::vector<std::vector<CellLevel2>> coefs(recs.size());
    const OutputRange clamp = output_range(file);
    const BlockGrid grid(d);
    const uint32_t n = 1u << level;
    const Dims ld{(d.x + n - 1) / n, (d.y + n - 1) / n, (d.z + n - 1) / n};
    auto at = [&](uint32_t x, uint32_t y, uint32_t z) {
        const uint64_t i =
            (uint64_t(std::min(z, d.z - 1)) * d.y + std::min(y, d.y - 1)) * d.x + std::min(x, d.x - 1);
        T v;
        std::memcpy(&v, voxels.data() + i * sizeof(T), sizeof(T));
        return v;
    };
    Bytes out;
    for (uint32_t z = 0; z < ld.z; ++z)
        for (uint32_t y = 0; y < ld.y; ++y)
            for (uint32_t x = 0; x < ld.x; ++x) {
                const uint32_t vx = x * n, vy = y * n, vz = z * n;  // the footprint's first voxel
                const uint64_t b = grid.id(vx / kBlockEdge, vy / kBlockEdge, vz / kBlockEdge);
                const int c = int(cell_index(vx / kCellEdge, vy / kCellEdge, vz / kCellEdge));
                const int g = level == 1 ? int(x & 1) | int(y & 1) << 1 | int(z & 1) << 2 : 0;
                const Bytes& rec = recs[b];
                T v;
                if (!lossless && exact_record(rec, false)) {
                    v = clamped_mean<T>(at, x, y, z, n);
                } else if (rec[0] == kStoredKind) {
                    v = lifted_level<T>(at, vx & ~3u, vy & ~3u, vz & ~3u, level, g);
                } else {
                    if (coefs[b].empty()) coefs[b] = level2_coefficients(rec);
                    v = coded_level<T>(coefs[b][size_t(c)], lossless, step_average, step_level2, level, g, clamp);
                }
                const uint8_t* p = reinterpret_cast<const uint8_t*>(&v);
                out.insert(out.end(), p, p + sizeof(T));
            }
    return out;
}

// The levels.txt row of a golden, "<type> <x> <y> <z> <xxh64>" for level 1 then level 2,
// once decode() at either thread count reproduces the model at both levels.
std::string level_row(const std::string& name, const Bytes& file) {
    auto cv = CompressedVolume::from_bytes(file.data(), file.size());
    if (!cv.ok()) die(name + ": does not open: " + cv.status().message());
    const VolumeInfo& info = cv->info();
    const Bytes voxels = decode_bytes(*cv, 1);
    std::string row = voxel_type_name(info.type);
    for (int level : {1, 2}) {
        const Dims ld = cv->dims_at_level(level);
        Bytes got(size_t(ld.count()) * voxel_size(info.type)), again(got.size());
        if (!cv->decode(got.data(), got.size(), 1, level).ok() ||
            !cv->decode(again.data(), again.size(), 4, level).ok())
            die(name + ": decode at level " + std::to_string(level) + " failed");
        if (again != got) die(name + ": level " + std::to_string(level) + " depends on the thread count");
        const Bytes want = L::by_type(
            info.type, [&](auto tag) { return model_level<decltype(tag)>(file, voxels, info.dims, level); });
        const auto diff = std::mismatch(got.begin(), got.end(), want.begin());
        if (diff.first != got.end()) {
            const size_t w = voxel_size(info.type), i = size_t(diff.first - got.begin()) / w;
            auto hex = [&](const Bytes& v) {  // the value's bits, as little-endian bytes read back
                uint64_t bits = 0;
                for (size_t k = 0; k < w; ++k) bits |= uint64_t(v[i * w + k]) << (8 * k);
                return wvol::test::hex64(bits).substr(16 - 2 * w);
            };
            char what[160];
            std::snprintf(
                what, sizeof what, ": level %d at (%zu, %zu, %zu) is 0x%s, formats/wvol.md gives 0x%s", level,
                i % ld.x, i / ld.x % ld.y, i / (size_t(ld.x) * ld.y), hex(got).c_str(), hex(want).c_str());
            die(name + what);
        }
        char cols[64];
        std::snprintf(cols, sizeof cols, " %u %u %u %s", ld.x, ld.y, ld.z,
                      wvol::test::hex64(wvol::test::digest_le(got, info.type)).c_str());
        row += cols;
    }
    return row;
}

// A digests.txt row after the file name: "dim_x dim_y dim_z type xxh64 mode".
std::string digest_row(const Dims& d, VoxelType type, const Bytes& decoded, bool lossless) {
    return std::to_string(d.x) + " " + std::to_string(d.y) + " " + std::to_string(d.z) + " " +
           voxel_type_name(type) + " " + wvol::test::hex64(wvol::test::digest_le(decoded, type)) + " " +
           (lossless ? "lossless" : "lossy");
}

// Queues `rows` (file -> row) into the digests.txt of `version`'s folder, creating it.
void merge_digests(const fs::path& root, const std::string& version, const std::map<std::string, std::string>& rows) {
    std::error_code ec;
    fs::create_directories(root / version, ec);
    if (ec) die("cannot create " + (root / version).string() + ": " + ec.message());
    merge_list(root / version / "digests.txt",
               "# " + version + " golden files (see ../README.md). Columns:\n"
               "# file dim_x dim_y dim_z type xxh64(decoded voxels, little-endian, x fastest) mode\n",
               rows);
}

// Encodes and checks every golden and queues the files of those not frozen, each in the
// folder of its version; returns every golden file by name (the released bytes for the
// frozen ones).
std::map<std::string, Bytes> make_goldens(const fs::path& root) {
    std::map<std::string, Bytes> files;
    std::map<std::string, std::map<std::string, std::string>> digests;  // version -> file -> row
    size_t total = 0;
    bool have_stored = false, have_zstd = false, have_multi = false;
    // Modelled chunks (3.x): of lossy and lossless files, with exact blocks, several in a file.
    bool model_lossy = false, model_lossless = false, model_exact = false, model_multi = false;
    // Exact-block coverage of the major-2 goldens.
    bool stored_lossy = false, stored_lossless = false, lifting_const = false, lifting_general = false,
         lifting_beside_lossy = false, small_stored_lossy = false, general_beside_stored_lossless = false,
         chunks_mixing_kinds = false;
    unsigned lossy_exact_partial_axes = 0;
    auto note_exact_coverage = [&](const Golden& g, const KindCount& k, const Layout& l) {
        if (g.major == 2) {
            auto has = [&](uint8_t kind) { return k.kinds.count(kind) > 0; };
            const bool lossy_records = has(0) || has(1);
            stored_lossy |= !g.lossless && has(kStoredKind);
            stored_lossless |= g.lossless && has(kStoredKind);
            lifting_const |= has(kLifting | 0);
            lifting_general |= has(kLifting | 1);
            lifting_beside_lossy |= !g.lossless && (has(kLifting | 0) || has(kLifting | 1)) && lossy_records;
            small_stored_lossy |= !g.lossless && g.volume.type != VoxelType::kF32 && k.small_stored > 0;
            general_beside_stored_lossless |= g.lossless && has(kStoredKind) && has(1);
            chunks_mixing_kinds |= l.nchunks > 1 && k.kinds.size() >= 4;
            if (!g.lossless) lossy_exact_partial_axes |= k.exact_partial_axes;
        }
    };
    for (const Golden& g : goldens()) {
        auto enc = encode(g.view(), encode_options(g, 1));
        if (!enc.ok()) die(golden_name(g, "v?") + ": encode failed: " + enc.status().message());
        const Bytes& file = enc->bytes;
        const std::string version = version_of(file);
        const std::string name = golden_name(g, version);
        // The golden must not depend on the thread count of the encoder that made it.
        auto enc3 = encode(g.view(), encode_options(g, 3));
        if (!enc3.ok() || enc3->bytes != file) die(name + ": encoder output depends on the thread count");
        if (L::get_u16(file.data() + L::hdr::kMajor) != g.major)
            die(name + ": the encoder wrote major " + std::to_string(L::get_u16(file.data() + L::hdr::kMajor)) +
                ", this golden expects " + std::to_string(g.major) + " (" + std::to_string(enc->stats.exact_blocks) +
                " exact, " + std::to_string(enc->stats.stored_blocks) + " stored blocks)");
        const KindCount k = check_encoding(name, g, file, enc->stats);
        if (!g.scene.visible.empty()) check_scene(name, g, file, enc->stats);

        if (g.frozen) {
            const std::string released_name = golden_name(g, g.frozen);
            const fs::path path = root / g.frozen / released_name;
            if (!fs::exists(path)) die("the frozen golden " + path.string() + " is missing");
            const Bytes released = read_file(path);
            if (released == file)
                die(released_name + " is reproduced again: drop its frozen mark and expect major 1");
            const std::string exact = compare_to_released(released_name, file, released);
            std::printf("  %-48s frozen; now %s, exact blocks %s\n", released_name.c_str(), version.c_str(), exact.c_str());
            // A frozen 2.x golden still covers what its released file holds.
            if (L::get_u16(released.data() + L::hdr::kMajor) == 2)
                note_exact_coverage(g, count_kinds(released, g.volume.dims), layout_of(released));
            files[released_name] = released;
            continue;
        }
        if (file.size() > kMaxGoldenBytes) die(name + " is " + std::to_string(file.size()) + " bytes; keep goldens small");
        total += file.size();

        Layout l = layout_of(file);
        std::string codecs;
        for (uint32_t ci = 0; ci < l.nchunks; ++ci) {
            uint8_t codec = chunk_info(file, l, ci).codec;
            have_stored |= codec == uint8_t(L::ChunkCodec::kStored);
            have_zstd |= codec == uint8_t(L::ChunkCodec::kZstd);
            const bool modelled = codec == uint8_t(L::ChunkCodec::kModel);
            model_lossy |= modelled && !g.lossless;
            model_lossless |= modelled && g.lossless;
            model_exact |= modelled && k.exact > 0;
            model_multi |= modelled && l.nchunks > 1;
            codecs += codec == uint8_t(L::ChunkCodec::kZstd) ? 'z' : modelled ? 'm' : 's';
        }
        have_multi |= l.nchunks > 1;
        std::printf("  %-48s %6zu bytes  %3" PRIu64 " blocks  chunks %-3s  records %s\n", name.c_str(), file.size(),
                    l.nblocks, codecs.c_str(), k.summary.c_str());
        note_exact_coverage(g, k, l);

        const Dims& d = g.volume.dims;
        auto cv = CompressedVolume::from_bytes(file.data(), file.size());
        const Bytes decoded = decode_bytes(*cv, 1);
        digests[version][name] = digest_row(d, g.volume.type, decoded, g.lossless);
        write_golden(root / version / name, file);
        files[name] = file;
    }
    if (total > kMaxTotalBytes) die("goldens total " + std::to_string(total) + " bytes; keep them small");
    if (!have_stored || !have_zstd || !have_multi)
        die("the goldens no longer cover stored chunks, zstd chunks and multi-chunk files");
    if (!stored_lossy || !stored_lossless || !lifting_const || !lifting_general || !lifting_beside_lossy ||
        !small_stored_lossy || !general_beside_stored_lossless || !chunks_mixing_kinds)
        die("the 2.0 goldens no longer cover stored records in lossy and lossless files, lifting records (0x80, "
            "0x81) next to lossy ones, a stored thin edge block, stored and general records in one lossless file, "
            "and several chunks mixing four kinds");
    if (!model_lossy || !model_lossless || !model_exact || !model_multi)
        die("the 3.x goldens no longer cover modelled chunks of lossy and lossless files, with exact blocks, "
            "and several in one file");
    if (lossy_exact_partial_axes != 7)
        die("the goldens no longer cover lossy files' exact blocks ending inside a cell along x, y and z");
    for (const auto& [version, rows] : digests) merge_digests(root, version, rows);
    std::printf("  %zu bytes of golden files written\n", total);
    return files;
}

// Queues levels.txt in each version folder: the level-1 and level-2 digests of every
// golden file there, the frozen ones included.
void write_level_digests(const fs::path& root, const std::map<std::string, Bytes>& files) {
    std::map<std::string, std::map<std::string, std::string>> rows;  // version -> file -> row
    for (const auto& [name, file] : files) rows[version_of(file)][name] = level_row(name, file);
    for (const auto& [version, list] : rows)
        merge_list(root / version / "levels.txt",
                   "# " + version +
                       " golden files at levels of detail 1 and 2 (see ../README.md). Columns:\n"
                       "# file type, then for level 1 and for level 2: dim_x dim_y dim_z xxh64(values, "
                       "little-endian, x fastest)\n",
                   list);
    std::printf("  level digests of %zu golden files checked against formats/wvol.md\n", files.size());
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
    std::string name;   // without ".wvol"; the version of the file it is derived from first
    ErrorCode expected;
    std::string hint;   // words of the reader's message (case-insensitive), so it fails for that reason
    Bytes bytes;
    // The check of formats/wvol.md ("Decoder validation") that refuses it, for the cases
    // added since text revision 2 (expected.txt's third column; older lines have none).
    std::string check = {};
};

// ---- rewriting one record ----

// base with its header's major version set to `major` (checksum recomputed).
Bytes relabelled(const Bytes& base, uint16_t major) {
    Bytes f = base;
    L::put_u16(f.data() + L::hdr::kMajor, major);
    fix_header_checksum(f, layout_of(f));
    return f;
}

// A record to put in place of block b's, with the min-max of the voxels it decodes to and
// the number of values it codes.
struct Replacement {
    Bytes record;
    float min = 0, max = 0;
    uint64_t values = 0;
    Bytes voxels;  // what block b decodes to (native order, x fastest)
};

template <class T>
T load(const uint8_t* p) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return v;
}

// Block b of `donor` as a stored record (kind 2).
Replacement stored_replacement(const Volume& donor, uint64_t b) {
    Replacement r;
    r.voxels = block_voxels(donor.bytes, donor.dims, donor.type, b);
    r.record.push_back(kStoredKind);
    const size_t w = voxel_size(donor.type);
    float mn = std::numeric_limits<float>::infinity(), mx = -mn;
    for (size_t i = 0; i < r.voxels.size(); i += w) {
        uint8_t le[4];
        float f = 0;
        switch (donor.type) {
            case VoxelType::kU8: le[0] = r.voxels[i]; f = r.voxels[i]; break;
            case VoxelType::kI16: { int16_t v = load<int16_t>(&r.voxels[i]); L::put_u16(le, uint16_t(v)); f = v; break; }
            case VoxelType::kU16: { uint16_t v = load<uint16_t>(&r.voxels[i]); L::put_u16(le, v); f = v; break; }
            case VoxelType::kF32: { f = load<float>(&r.voxels[i]); L::put_f32(le, f); break; }
        }
        r.record.insert(r.record.end(), le, le + w);
        mn = std::min(mn, f);
        mx = std::max(mx, f);
    }
    r.min = mn;
    r.max = mx;
    return r;
}

// Block b of `donor` as the lossless encoder codes it: a lifting general record (kind 1
// of a transform-2 file), which a lossy major-2 file holds as kind 0x81.
Replacement lifting_replacement(const Volume& donor, uint64_t b) {
    Golden g{"", donor, true, 0, 64, 1, nullptr};
    auto enc = encode(donor.view(), encode_options(g, 1));
    if (!enc.ok()) die("lifting_replacement: encode failed: " + enc.status().message());
    const Bytes& f = enc->bytes;
    Replacement r;
    r.record = all_records(f)[b];
    if (r.record[0] != uint8_t(L::RecordKind::kGeneral)) die("lifting_replacement: the donor block is not a general record");
    const uint8_t* e = f.data() + layout_of(f).index_entry(b);
    r.min = L::get_f32(e + 8);
    r.max = L::get_f32(e + 12);
    r.values = coded_values(r.record);
    r.voxels = block_voxels(donor.bytes, donor.dims, donor.type, b);
    return r;
}

// base with block b's record replaced (b in the last chunk), its min-max and kept_details
// set to match, and every size and checksum recomputed.
Bytes with_record(const Bytes& base, uint64_t b, const Replacement& rep) {
    const Layout l = layout_of(base);
    const uint64_t first = uint64_t(l.nchunks - 1) * L::get_u32(base.data() + L::hdr::kBlocksPerChunk);
    if (b < first || b >= l.nblocks) die("with_record: block " + std::to_string(b) + " is not in the last chunk");
    std::vector<Bytes> recs = last_chunk_records(base, l);
    Bytes f = base;
    uint8_t* h = f.data();
    L::put_u64(h + L::hdr::kKeptDetails, L::get_u64(h + L::hdr::kKeptDetails) - coded_values(recs[b - first]) + rep.values);
    L::put_f32(h + l.index_entry(b) + 8, rep.min);
    L::put_f32(h + l.index_entry(b) + 12, rep.max);
    recs[b - first] = rep.record;
    return with_last_chunk(f, l, recs, Pack::kZstd);
}

// Checks that f opens under major 2 and block b decodes to `voxels` (a control: the
// must-fail case made from f differs from a valid file only where intended).
void check_control(const std::string& what, const Bytes& f, uint64_t b, const Bytes& voxels) {
    auto cv = CompressedVolume::from_bytes(f.data(), f.size());
    if (!cv.ok()) die("control for " + what + " does not open: " + cv.status().message());
    const VolumeInfo& info = cv->info();
    if (block_voxels(decode_bytes(*cv, 1), info.dims, info.type, b) != voxels)
        die("control for " + what + ": block " + std::to_string(b) + " does not decode to the voxels put there");
}

std::vector<MustFail> make_must_fail(const Bytes& base) {
    const Layout l = layout_of(base);
    const std::string version = version_of(base);
    if (l.nblocks < 3 || l.nchunks != 1 || chunk_info(base, l, 0).codec != uint8_t(L::ChunkCodec::kZstd))
        die("the must-fail base must have several blocks in one zstd chunk");
    const ChunkInfo c0 = chunk_info(base, l, 0);
    const uint64_t last = l.nblocks - 1;
    std::vector<MustFail> out;
    auto add = [&](std::string name, ErrorCode code, std::string hint, Bytes b, std::string check = {}) {
        out.push_back({version + "-" + name, code, std::move(hint), std::move(b), std::move(check)});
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
    // Majors 2 and 3 are supported since 2.0 and 3.0 (their must-fail files were retired): 4 is not.
    add("major-version-4", EC::kUnsupportedVersion, "version", header([](uint8_t* p) { L::put_u16(p + H::kMajor, 4); }), "4");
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
    // Window_Size 2^27 opens (the limit, and a control); the next one above it does not.
    with_chunk_checked(base, l, recs, Pack::kZstdWindow2p27);
    add("zstd-window-above-2-27", EC::kCorrupt, "window",
        with_last_chunk(base, l, recs, Pack::kZstdWindowAbove2p27), "36a");
    // A content checksum is optional and verified when present (control: a right one opens).
    with_chunk_checked(base, l, recs, Pack::kZstdChecksum);
    add("zstd-content-checksum-wrong", EC::kCorrupt, "decompress",
        with_last_chunk(base, l, recs, Pack::kZstdWrongChecksum), "37");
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
    add("record-truncated", EC::kCorrupt, "truncated", damaged(Pack::kStored, [](Bytes& rec) { rec.pop_back(); }));
    // The first value stored in one byte.
    size_t one_byte = 0;
    for (size_t i = 0; i < m.values.size() && !one_byte; ++i) {
        size_t end = i + 1 < m.values.size() ? m.values[i + 1] : m.end;
        if (end - m.values[i] == 1) one_byte = m.values[i];
    }
    if (!one_byte) die("the must-fail base has no one-byte value");
    add("record-value-zero", EC::kCorrupt, "zero", damaged(Pack::kStored, [&](Bytes& rec) { rec[one_byte] = 0; }));
    // The same value in two bytes: not the shortest form, which 1.0 requires.
    add("record-varint-not-shortest", EC::kCorrupt, "non-canonical", damaged(Pack::kStored, [&](Bytes& rec) {
        rec[one_byte] |= 0x80;
        rec.insert(rec.begin() + long(one_byte) + 1, uint8_t(0));
    }));
    add("record-trailing-byte", EC::kCorrupt, "trailing", damaged(Pack::kStored, [](Bytes& rec) { rec.push_back(2); }));

    // Records of major 2 in a major-1 file: well formed (the same file labelled 2.0 opens
    // and decodes the block to the voxels put there), so the version is all that is wrong.
    {
        auto opened = CompressedVolume::from_bytes(base.data(), base.size());
        if (!opened.ok()) die("the must-fail base does not open");
        const CompressedVolume& cv = *opened;
        const uint64_t b = uint64_t(l.nchunks - 1) * L::get_u32(base.data() + H::kBlocksPerChunk) + r;
        const Volume donor = noise_block(cv.info().type, cv.info().dims, 16, false);
        const Replacement st = stored_replacement(donor, b);
        Bytes f = with_record(base, b, st);
        check_control("record-kind-2", relabelled(f, 2), b, st.voxels);
        add("record-kind-2", EC::kCorrupt, "record kind 2", std::move(f));
        Replacement li = lifting_replacement(donor, b);
        li.record[0] |= kLifting;
        f = with_record(base, b, li);
        check_control("record-kind-0x81", relabelled(f, 2), b, li.voxels);
        add("record-kind-0x81", EC::kCorrupt, "record kind 129", std::move(f));
    }
    return out;
}

// The order of the chunk checks (formats/wvol.md, "Decoder validation"): every chunk's
// checksum (check 35) before any chunk's frame (36-44). From the two-chunk 1.0 golden,
// chunk 0's Frame_Content_Size is made wrong (its checksum recomputed) and a byte of chunk
// 1 is flipped: the checksum mismatch of chunk 1 is what a reader reports.
const char* const kTwoChunkBase = "v1.0-u8-lossy-keep5-bpc4-48x32x16.wvol";

std::vector<MustFail> make_must_fail_chunk_order(const std::map<std::string, Bytes>& files) {
    auto it = files.find(kTwoChunkBase);
    if (it == files.end()) die(std::string("the must-fail base ") + kTwoChunkBase + " is not among the goldens");
    Bytes f = it->second;
    const Layout l = layout_of(f);
    const ChunkInfo c0 = chunk_info(f, l, 0), c1 = chunk_info(f, l, 1);
    const uint8_t fhd = f[c0.offset + 4];
    if (l.nchunks != 2 || c0.codec != uint8_t(L::ChunkCodec::kZstd) || (fhd & 0xE0) != 0x60)
        die("the chunk-order base must have two zstd chunks, the first with a 2-byte content size");
    f[c0.offset + 5] ^= 0x01;  // Frame_Content_Size - 256, low byte
    L::put_u64(f.data() + l.chunk_entry(0) + 16, XXH64(f.data() + c0.offset, c0.stored, 0));
    fix_header_checksum(f, l);
    auto control = CompressedVolume::from_bytes(f.data(), f.size());
    if (control.ok() || control.status().message().find("chunk 0 is not one zstd frame") == std::string::npos)
        die("the chunk-order control (chunk 0's frame damaged alone) does not fail check 36");
    f[c1.offset + c1.stored / 2] ^= 0x01;
    return {{version_of(f) + "-chunk-1-checksum-before-chunk-0-frame", ErrorCode::kChecksumMismatch, "chunk 1",
             std::move(f), "35"}};
}

// Must-fail files of the minor-1 geometry, derived from the 1.1 golden.
const char* const kPlacedBase = "v1.1-i16-lossy-keep7-placed-20x18x9.wvol";

std::vector<MustFail> make_must_fail_minor1(const std::map<std::string, Bytes>& files) {
    auto it = files.find(kPlacedBase);
    if (it == files.end()) die(std::string("the must-fail base ") + kPlacedBase + " is not among the goldens");
    const Bytes& base = it->second;
    const Layout l = layout_of(base);
    std::vector<MustFail> out;
    using EC = ErrorCode;
    namespace H = L::hdr;
    auto add = [&](std::string name, ErrorCode code, std::string hint,
                   const std::function<void(uint8_t*)>& edit, std::string check = {}) {
        Bytes b = base;
        edit(b.data());
        fix_header_checksum(b, l);
        out.push_back({version_of(base) + "-" + name, code, std::move(hint), std::move(b), std::move(check)});
    };
    add("header-size-128", EC::kCorrupt, "header size", [](uint8_t* p) { L::put_u32(p + H::kHeaderSize, 128); });
    add("header-size-232", EC::kCorrupt, "header size", [](uint8_t* p) { L::put_u32(p + H::kHeaderSize, 232); });
    add("header-flags-set", EC::kCorrupt, "reserved", [](uint8_t* p) { L::put_u32(p + H::kFlags, 1); });
    add("origin-inf", EC::kCorrupt, "origin", [](uint8_t* p) { L::put_f64(p + H::kOrigin + 8, INFINITY); });
    add("direction-nan", EC::kCorrupt, "direction", [](uint8_t* p) { L::put_f64(p + H::kDirection + 32, NAN); });
    add("direction-singular", EC::kCorrupt, "direction", [](uint8_t* p) {
        for (int c = 0; c < 3; ++c) L::put_f64(p + H::kDirection + 8 * (6 + c), 0);  // third row zero
    });
    // Finite entries whose determinant is not finite: 1e103 * I gives 1e309 = +Inf; rows
    // (1, 0, 0), (0, 1e200, 1e200), (0, 1e200, 1e200) give Inf - Inf = NaN.
    auto direction = [](std::vector<double> rows) {
        return [rows](uint8_t* p) {
            for (size_t i = 0; i < rows.size(); ++i) L::put_f64(p + H::kDirection + 8 * i, rows[i]);
        };
    };
    add("direction-determinant-inf", EC::kCorrupt, "direction",
        direction({1e103, 0, 0, 0, 1e103, 0, 0, 0, 1e103}), "13");
    add("direction-determinant-nan", EC::kCorrupt, "direction",
        direction({1, 0, 0, 0, 1e200, 1e200, 0, 1e200, 1e200}), "13");
    return out;
}

// Must-fail files of the modelled entropy stage (chunk codec 2, check 37a and the codec's
// place in check 27), derived from a 3.0 golden of one modelled chunk.
const char* const kModelBase = "v3.0-i16-lossy-keep7-33x17x20.wvol";

std::vector<MustFail> make_must_fail_model(const std::map<std::string, Bytes>& files) {
    auto it = files.find(kModelBase);
    if (it == files.end()) die(std::string("the must-fail base ") + kModelBase + " is not among the goldens");
    const Bytes& base = it->second;
    const Layout l = layout_of(base);
    const ChunkInfo c = chunk_info(base, l, 0);
    if (l.nchunks != 1 || l.nblocks < 3 || c.codec != uint8_t(L::ChunkCodec::kModel))
        die("the modelled must-fail base must have several blocks in one modelled chunk");
    const Bytes stream(base.begin() + long(c.offset), base.begin() + long(c.offset + c.stored));
    std::vector<MustFail> out;
    using EC = ErrorCode;
    auto add = [&](std::string name, std::string hint, Bytes b, std::string check) {
        out.push_back({version_of(base) + "-" + name, EC::kCorrupt, std::move(hint), std::move(b), std::move(check)});
    };
    auto with_stream = [&](const Bytes& st) {
        Bytes f = base;
        replace_last_chunk(f, l, st, L::ChunkCodec::kModel, c.raw);
        return f;
    };
    Bytes st = stream;
    st.push_back(0);
    add("model-stream-ends-in-zero", "zero byte", with_stream(st), "37a");
    st.back() = 0x5A;
    add("model-stream-trailing-byte", "modelled chunk", with_stream(st), "37a");
    st = stream;
    st[st.size() / 2] ^= 0x10;
    add("model-stream-byte-flipped", "modelled chunk", with_stream(st), "37a");
    {
        // Block 0's record one byte longer and block 1's one shorter: the index stays
        // consistent (checks 32-33), the stream rebuilds block 0's record at its own size.
        Bytes f = base;
        uint8_t* e0 = f.data() + l.index_entry(0);
        uint8_t* e1 = f.data() + l.index_entry(1);
        L::put_u32(e0 + 4, L::get_u32(e0 + 4) + 1);
        L::put_u32(e1, L::get_u32(e1) + 1);
        L::put_u32(e1 + 4, L::get_u32(e1 + 4) - 1);
        fix_header_checksum(f, l);
        add("model-record-size-off-by-one", "block index says", f, "37a");
    }
    {
        Bytes f = base;
        L::put_u16(f.data() + L::hdr::kMajor, 2);
        // Without the major-3 header fields, which major 2 reserves (check 12).
        std::fill(f.begin() + long(L::hdr::kFlags), f.begin() + long(L::kHeaderBytes), uint8_t(0));
        fix_header_checksum(f, l);
        add("model-chunk-in-major-2", "codec", f, "27");
    }
    {
        Bytes f = base;
        f[l.chunk_entry(0) + 24] = 3;
        fix_header_checksum(f, l);
        add("model-chunk-codec-3", "codec", f, "27");
    }
    return out;
}

// Must-fail files of the error bound and output range (check 12a, and check 12 for the
// flags major 3 reserves), derived from the 3.0 golden that records both.
const char* const kBoundBase = "v3.0-i16-lossy-keep7-bound16-40x24x20.wvol";

std::vector<MustFail> make_must_fail_bound(const std::map<std::string, Bytes>& files) {
    auto it = files.find(kBoundBase);
    if (it == files.end()) die(std::string("the must-fail base ") + kBoundBase + " is not among the goldens");
    const Bytes& base = it->second;
    const Layout l = layout_of(base);
    namespace H = L::hdr;
    if (L::get_f64(base.data() + H::kMaxError) != 16 || L::get_u32(base.data() + H::kFlags) != L::kFlagClamp)
        die(std::string(kBoundBase) + " must record a bound of 16 and an output range");
    std::vector<MustFail> out;
    auto add = [&](std::string name, std::string hint, std::string check, auto&& change) {
        Bytes f = base;
        change(f.data());
        fix_header_checksum(f, l);
        out.push_back({version_of(base) + "-" + name, ErrorCode::kCorrupt, std::move(hint), std::move(f), std::move(check)});
    };
    add("max-error-nan", "error bound", "12a", [](uint8_t* p) { L::put_f64(p + H::kMaxError, NAN); });
    add("max-error-negative", "error bound", "12a", [](uint8_t* p) { L::put_f64(p + H::kMaxError, -1.0); });
    add("max-error-inf", "error bound", "12a", [](uint8_t* p) { L::put_f64(p + H::kMaxError, INFINITY); });
    add("output-range-reversed", "output range", "12a", [](uint8_t* p) {
        const float lo = L::get_f32(p + H::kClampMin), hi = L::get_f32(p + H::kClampMax);
        L::put_f32(p + H::kClampMin, hi);
        L::put_f32(p + H::kClampMax, lo);
    });
    add("output-range-nan", "output range", "12a", [](uint8_t* p) { L::put_f32(p + H::kClampMax, NAN); });
    add("output-range-without-flag", "output range", "12a", [](uint8_t* p) { L::put_u32(p + H::kFlags, 0); });
    add("flags-bit-1-set", "reserved", "12", [](uint8_t* p) { L::put_u32(p + H::kFlags, 3); });
    add("reserved-byte-124-set", "reserved", "12", [](uint8_t* p) { p[124] = 1; });
    return out;
}

// Must-fail files of the minor-2 scene section, derived from the 2.2 golden. Its scene
// holds 2 intervals, so text_bytes lies at 232 + 40 and the text's padding at the end.
const char* const kSceneBase = "v2.2-f32-lossy-keep10-scene-96x16x8.wvol";

std::vector<MustFail> make_must_fail_minor2(const std::map<std::string, Bytes>& files) {
    auto it = files.find(kSceneBase);
    if (it == files.end()) die(std::string("the must-fail base ") + kSceneBase + " is not among the goldens");
    const Bytes& base = it->second;
    const Layout l = layout_of(base);
    namespace H = L::hdr;
    const uint32_t scene_size = L::get_u32(base.data() + H::kSceneSize);
    const uint32_t n = L::get_u32(base.data() + H::kScene);
    const size_t text_at = H::kScene + 8 + 16 * size_t(n);  // text_bytes
    const uint32_t text_bytes = L::get_u32(base.data() + text_at);
    if (n != 2 || L::scene_content_bytes(n, text_bytes) >= scene_size) die("the scene must-fail base has changed");
    std::vector<MustFail> out;
    using EC = ErrorCode;
    auto add = [&](std::string name, ErrorCode code, std::string hint, const std::function<void(uint8_t*)>& edit) {
        Bytes b = base;
        edit(b.data());
        fix_header_checksum(b, l);
        out.push_back({version_of(base) + "-" + name, code, std::move(hint), std::move(b)});
    };
    add("scene-size-not-multiple-of-8", EC::kCorrupt, "scene size",
        [&](uint8_t* p) { L::put_u32(p + H::kSceneSize, scene_size - 4); });
    add("scene-size-beyond-header", EC::kCorrupt, "does not match header size",
        [&](uint8_t* p) { L::put_u32(p + H::kSceneSize, scene_size + 8); });
    add("scene-size-above-65536", EC::kCorrupt, "scene size", [&](uint8_t* p) { L::put_u32(p + H::kSceneSize, 65544); });
    // header_size and scene_size agree, but the header would end past the file.
    add("scene-beyond-file", EC::kTruncated, "truncated inside the header", [&](uint8_t* p) {
        L::put_u32(p + H::kSceneSize, 65536);
        L::put_u32(p + H::kHeaderSize, L::kHeaderBytesMinor2 + 65536);
    });
    add("header-size-224", EC::kCorrupt, "header size", [&](uint8_t* p) { L::put_u32(p + H::kHeaderSize, 224); });
    add("scene-reserved-set", EC::kCorrupt, "reserved scene", [&](uint8_t* p) { p[H::kSceneReserved] = 1; });
    add("scene-interval-reserved-set", EC::kCorrupt, "reserved scene", [&](uint8_t* p) { p[H::kScene + 4] = 1; });
    add("scene-interval-count-0", EC::kCorrupt, "interval count", [&](uint8_t* p) { L::put_u32(p + H::kScene, 0); });
    add("scene-interval-count-1025", EC::kCorrupt, "interval count", [&](uint8_t* p) { L::put_u32(p + H::kScene, 1025); });
    // More intervals than scene_size holds (each takes 16 bytes).
    add("scene-interval-count-beyond-scene-size", EC::kCorrupt, "does not fit",
        [&](uint8_t* p) { L::put_u32(p + H::kScene, scene_size / 16); });
    add("scene-interval-nan", EC::kCorrupt, "NaN or lo > hi", [&](uint8_t* p) { L::put_f64(p + H::kScene + 24, NAN); });  // lo of the second
    // The second interval [640, +inf) becomes [640, 0].
    add("scene-interval-lo-above-hi", EC::kCorrupt, "NaN or lo > hi", [&](uint8_t* p) { L::put_f64(p + H::kScene + 32, 0); });
    add("scene-text-overruns", EC::kCorrupt, "overruns",
        [&](uint8_t* p) { L::put_u32(p + text_at, scene_size - uint32_t(L::scene_content_bytes(n, 0)) + 1); });
    add("scene-text-nul", EC::kCorrupt, "NUL", [&](uint8_t* p) { p[text_at + 4 + 3] = 0; });
    add("scene-padding-set", EC::kCorrupt, "padding", [&](uint8_t* p) { p[H::kScene + scene_size - 1] = 0x20; });
    return out;
}

// ---------------------------------------------------------------------------------
// A file of a later minor
// ---------------------------------------------------------------------------------
// The minor of the later-minor golden: high enough that the format will not reach it soon.
// A reader that comes to know it must move the golden (its fields would then be checked).
constexpr uint16_t kLaterMinor = 9;

// The scene golden as a writer of a later minor might write it: every field reserved at
// minor 2 set, 8 unknown bytes in the scene section after its own, and 16 unknown header
// bytes after the scene. formats/wvol.md, Versioning: a reader of an older minor ignores
// all of them, so it decodes the same voxels, levels and scene as the 2.2 golden.
Bytes later_minor(const Bytes& base) {
    namespace H = L::hdr;
    const uint32_t header_size = L::get_u32(base.data() + H::kHeaderSize);
    const uint32_t scene_size = L::get_u32(base.data() + H::kSceneSize);
    const uint32_t n = L::get_u32(base.data() + H::kScene);
    const uint32_t text_bytes = L::get_u32(base.data() + H::kScene + 8 + 16 * n);
    const size_t scene_end = L::scene_content_bytes(n, text_bytes);
    if (header_size != L::kHeaderBytesMinor2 + scene_size || scene_end >= scene_size)
        die("the later-minor base has changed: it needs a minor-2 header with scene padding");
    constexpr uint32_t kSceneTail = 8, kHeaderTail = 16, kGrow = kSceneTail + kHeaderTail;
    Bytes f(base.begin(), base.begin() + header_size);
    f.insert(f.end(), kSceneTail, 0xA5);
    f.insert(f.end(), kHeaderTail, 0x5A);
    f.insert(f.end(), base.begin() + header_size, base.end());
    uint8_t* h = f.data();
    L::put_u16(h + H::kMinor, kLaterMinor);
    L::put_u32(h + H::kHeaderSize, header_size + kGrow);
    L::put_u32(h + H::kSceneSize, scene_size + kSceneTail);
    L::put_u64(h + H::kFileBytes, f.size());
    h[H::kReserved31] = 0x11;
    L::put_u32(h + H::kFlags, 0xDEADBEEFu);
    std::memset(h + H::kReservedTail, 0x33, H::kOrigin - H::kReservedTail);
    L::put_u32(h + H::kSceneReserved, 7);
    L::put_u32(h + H::kScene + 4, 9);
    std::memset(h + H::kScene + scene_end, 0x44, scene_size - scene_end);  // the minor-2 padding
    const Layout l = layout_of(f);
    for (uint32_t ci = 0; ci < l.nchunks; ++ci) {
        uint8_t* e = f.data() + l.chunk_entry(ci);
        L::put_u64(e, L::get_u64(e) + kGrow);
        std::memset(e + 25, 0x66, L::kChunkEntryBytes - 25);
    }
    fix_header_checksum(f, l);
    return f;
}

// Adds the later-minor golden to `files` and to its folder's digests.txt, after checking
// that it decodes exactly as its base and carries the same scene.
void add_later_minor(const fs::path& root, std::map<std::string, Bytes>& files) {
    auto it = files.find(kSceneBase);
    if (it == files.end()) die(std::string("the later-minor base ") + kSceneBase + " is not among the goldens");
    const Bytes& base = it->second;
    const Bytes f = later_minor(base);
    const std::string version = version_of(f);
    const std::string name = version + "-f32-lossy-keep10-scene-later-minor-96x16x8.wvol";
    auto a = CompressedVolume::from_bytes(base.data(), base.size());
    auto b = CompressedVolume::from_bytes(f.data(), f.size());
    if (!b.ok()) die(name + ": the reader refuses it: " + b.status().message());
    if (!validate(f.data(), f.size()).ok()) die(name + ": validate() refuses it");
    const VolumeInfo& ia = a->info();
    const VolumeInfo& ib = b->info();
    if (ib.version_minor != kLaterMinor || ib.scene_visible.size() != ia.scene_visible.size() ||
        ib.scene_description != ia.scene_description)
        die(name + ": its scene does not read as its base's");
    const Bytes decoded = decode_bytes(*b, 1);
    if (decoded != decode_bytes(*a, 1)) die(name + ": it decodes differently from its base");
    merge_digests(root, version, {{name, digest_row(ib.dims, ib.type, decoded, false)}});
    std::printf("  %-48s %6zu bytes  minor %u, every reserved field set, unknown header and scene bytes\n",
                name.c_str(), f.size(), unsigned(kLaterMinor));
    write_golden(root / version / name, f);
    files[name] = f;
}

// ---------------------------------------------------------------------------------
// Steps that overflow
// ---------------------------------------------------------------------------------
// Sets each block's min-max header to the min and max of what the reference decodes inside
// the volume (formats/wvol.md, check 46), for a file whose decoded values a test changed.
void fix_block_headers(Bytes& f) {
    auto cv = CompressedVolume::from_bytes(f.data(), f.size());
    if (!cv.ok()) die("fix_block_headers: " + cv.status().message());
    const VolumeInfo& info = cv->info();
    const Dims d = info.dims;
    const BlockGrid grid(d);
    const Layout l = layout_of(f);
    for (uint64_t b = 0; b < grid.count(); ++b) {
        const GridCoord o = grid.origin(b);
        const Dims e = grid.extent(b);
        double lo = NAN, hi = NAN;
        for (uint32_t z = o.z; z < o.z + e.z; ++z)
            for (uint32_t y = o.y; y < o.y + e.y; ++y)
                for (uint32_t x = o.x; x < o.x + e.x; ++x) {
                    const double v = cv->voxel(x, y, z);
                    if (std::isnan(v)) continue;
                    lo = std::isnan(lo) ? v : std::min(lo, v);
                    hi = std::isnan(hi) ? v : std::max(hi, v);
                }
        L::put_f32(f.data() + l.index_entry(b) + 8, float(lo));
        L::put_f32(f.data() + l.index_entry(b) + 12, float(hi));
    }
    fix_header_checksum(f, l);
}

// The 1.0 i16 keep-7 golden with its detail steps raised so that transform 1's binary32
// arithmetic leaves the type's range: step_level2 x 1000 (level-1 values and voxels far
// outside int16: to_voxel clamps them), step_level1 = 3e38 (q = +-1 gives +-3e38, |q| >= 2
// gives +-inf, and a butterfly of +inf and -inf gives NaN, which to_voxel makes -32768).
// Conforming encoders never write such steps; the rules still decide every voxel
// (formats/wvol.md, "to_voxel"), and this file pins them.
void add_step_overflow(const fs::path& root, std::map<std::string, Bytes>& files) {
    const std::string base_name = "v1.0-i16-lossy-keep7-33x17x20.wvol";
    auto it = files.find(base_name);
    if (it == files.end()) die("the step-overflow base " + base_name + " is not among the goldens");
    Bytes f = it->second;
    namespace H = L::hdr;
    L::put_f32(f.data() + H::kStepLevel2, L::get_f32(f.data() + H::kStepLevel2) * 1000.0f);
    L::put_f32(f.data() + H::kStepLevel1, 3e38f);
    fix_header_checksum(f, layout_of(f));
    fix_block_headers(f);
    const std::string name = "v1.0-i16-lossy-keep7-steps-overflow-33x17x20.wvol";
    if (Status s = validate(f.data(), f.size()); !s.ok()) die(name + ": validate() refuses it: " + s.message());
    auto cv = CompressedVolume::from_bytes(f.data(), f.size());
    const Bytes decoded = decode_bytes(*cv, 1);
    // What the file is for: voxels at both ends of the range, from NaN among them.
    size_t at_lo = 0, at_hi = 0;
    for (size_t i = 0; i + 1 < decoded.size(); i += 2) {
        const int16_t v = int16_t(L::get_u16(&decoded[i]));
        at_lo += v == -32768;
        at_hi += v == 32767;
    }
    if (at_lo == 0 || at_hi == 0) die(name + ": no voxel reaches the ends of the int16 range");
    merge_digests(root, "v1.0", {{name, digest_row(cv->info().dims, VoxelType::kI16, decoded, false)}});
    std::printf("  %-48s %6zu bytes  %zu voxels at -32768, %zu at 32767\n", name.c_str(), f.size(), at_lo, at_hi);
    write_golden(root / "v1.0" / name, f);
    files[name] = f;
}

// The 1.0 must-fail files are derived from this golden (after the version prefix).
const char* const kMustFailBase = "-i16-lossy-keep100-17x17x1.wvol";

// Must-fail files of exact blocks, derived from the 2.0 goldens (by name, after the
// version prefix).
const char* const kStoredLossyBase = "-i16-lossy-keep100-noise-20x16x2.wvol";      // block 0 stored
const char* const kStoredLosslessBase = "-u8-lossless-noise-20x16x3.wvol";          // stored and general

std::vector<MustFail> make_must_fail_v2(const std::map<std::string, Bytes>& files) {
    std::vector<MustFail> out;
    using EC = ErrorCode;
    auto base_of = [&](const char* tail) {
        auto it = files.find("v2.0" + std::string(tail));
        if (it == files.end()) die(std::string("the must-fail base v2.0") + tail + " is not among the goldens");
        return it->second;
    };
    auto add = [&](const Bytes& base, std::string name, ErrorCode code, std::string hint, Bytes b) {
        out.push_back({version_of(base) + "-" + name, code, std::move(hint), std::move(b)});
    };
    // The index (in the last chunk's records) of the first record of `kind`.
    auto find_kind = [](const std::vector<Bytes>& recs, uint8_t kind) {
        for (size_t i = 0; i < recs.size(); ++i)
            if (recs[i][0] == kind) return i;
        die("a must-fail base has no record of kind " + std::to_string(kind) + " in its last chunk");
    };

    {
        const Bytes base = base_of(kStoredLossyBase);
        const Layout l = layout_of(base);
        const std::vector<Bytes> recs = last_chunk_records(base, l);
        with_chunk_checked(base, l, recs, Pack::kZstd);  // control
        const size_t r = find_kind(recs, kStoredKind);
        auto damaged = [&](const std::function<void(Bytes&)>& edit) {
            std::vector<Bytes> v = recs;
            edit(v[r]);
            return with_last_chunk(base, l, v, Pack::kZstd);
        };
        add(base, "stored-record-one-byte-short", EC::kCorrupt, "stored record", damaged([](Bytes& rec) { rec.pop_back(); }));
        add(base, "stored-record-one-byte-long", EC::kCorrupt, "stored record",
            damaged([](Bytes& rec) { rec.push_back(rec.back()); }));
        add(base, "record-kind-0x82", EC::kCorrupt, "record kind 130", damaged([](Bytes& rec) { rec[0] |= kLifting; }));
        // kept_details counts coded values only: a writer that also counted the details a
        // reader derives from the stored voxels is wrong.
        {
            Bytes f = base;
            const Bytes& rec = recs[r];
            const uint64_t b = uint64_t(l.nchunks - 1) * L::get_u32(base.data() + L::hdr::kBlocksPerChunk) + r;
            auto opened = CompressedVolume::from_bytes(base.data(), base.size());
            if (!opened.ok()) die("the stored-lossy must-fail base does not open");
            const CompressedVolume& cv = *opened;
            const Dims e = BlockGrid(cv.info().dims).extent(b);
            if (cv.info().type != VoxelType::kI16) die("the stored-lossy must-fail base must be i16");
            std::vector<int16_t> vox(e.count());
            for (size_t i = 0; i < vox.size(); ++i) vox[i] = int16_t(L::get_u16(&rec[1 + 2 * i]));
            std::vector<int64_t> q(kBlockVoxels);
            int64_t avg[kCellsPerBlock];
            L::lift_block(vox.data(), e, GridCoord{}, avg, q.data());
            uint64_t derived = 0;
            for (uint32_t c = 0; c < kCellsPerBlock; ++c)
                for (int i = 1; i < L::kCoefsPerCell; ++i) derived += q[size_t(c * L::kCoefsPerCell + i)] != 0;
            if (derived == 0) die("the stored block derives no details");
            L::put_u64(f.data() + L::hdr::kKeptDetails, L::get_u64(f.data() + L::hdr::kKeptDetails) + derived);
            fix_header_checksum(f, l);
            add(base, "kept-details-counts-stored-block", EC::kCorrupt, "details", std::move(f));
        }
    }
    {
        const Bytes base = base_of(kStoredLosslessBase);
        const Layout l = layout_of(base);
        const std::vector<Bytes> recs = last_chunk_records(base, l);
        with_chunk_checked(base, l, recs, Pack::kZstd);  // control
        const size_t g = find_kind(recs, uint8_t(L::RecordKind::kGeneral));
        std::vector<Bytes> v = recs;
        v[g][0] |= kLifting;
        add(base, "record-kind-0x81-lossless", EC::kCorrupt, "record kind 129", with_last_chunk(base, l, v, Pack::kZstd));
        find_kind(recs, kStoredKind);
        add(base, "major-1-with-stored-record", EC::kCorrupt, "record kind 2", relabelled(base, 1));
    }
    return out;
}

void check_and_write_must_fail(const fs::path& dir, const std::vector<MustFail>& cases) {
    std::map<std::string, std::string> expected;  // file -> error-code name
    for (const MustFail& m : cases) {
        const std::string name = m.name + ".wvol";
        if (is_retired(name)) die(name + " is retired and cannot be made again");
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
            die("must-fail file " + name + ": the message does not mention \"" + m.hint +
                "\"; check it fails for the intended reason");
        if (!expected.emplace(name, m.check.empty() ? want : want + " " + m.check).second)
            die("two must-fail cases are named " + name);
        write_golden(dir / name, m.bytes);
    }
    merge_list(
        dir / "expected.txt",
        "# Files that every reader must refuse, and the error each must give (see ../README.md).\n"
        "# file error-code-name [check], the check of formats/wvol.md (\"Decoder validation\") given for\n"
        "# the cases added since its text revision 2\n",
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
    const fs::path fdir = root / "must-fail";
    std::error_code ec;
    fs::create_directories(fdir, ec);
    if (ec) die("cannot create " + fdir.string() + ": " + ec.message());

    std::printf("%s:\n", root.string().c_str());
    auto files = make_goldens(root);
    add_later_minor(root, files);
    add_step_overflow(root, files);
    write_level_digests(root, files);
    // The 1.0 cases come from the released 1.0 file (frozen: read back, not re-encoded).
    const std::string base_name = std::string("v1.0") + kMustFailBase;
    auto base = files.find(base_name);
    if (base == files.end()) die("the must-fail base " + base_name + " is not among the goldens");
    std::printf("%s (derived from %s, and from v2.0%s and v2.0%s):\n", fdir.string().c_str(), base_name.c_str(),
                kStoredLossyBase, kStoredLosslessBase);
    std::vector<MustFail> cases = make_must_fail(base->second);
    for (MustFail& m : make_must_fail_v2(files)) cases.push_back(std::move(m));
    for (MustFail& m : make_must_fail_minor1(files)) cases.push_back(std::move(m));
    for (MustFail& m : make_must_fail_minor2(files)) cases.push_back(std::move(m));
    for (MustFail& m : make_must_fail_chunk_order(files)) cases.push_back(std::move(m));
    for (MustFail& m : make_must_fail_model(files)) cases.push_back(std::move(m));
    for (MustFail& m : make_must_fail_bound(files)) cases.push_back(std::move(m));
    check_and_write_must_fail(fdir, cases);
    for (const Retired& r : kRetired)
        if (fs::exists(fdir / r.file)) {
            std::printf("retiring %s: %s\n", r.file, r.why);
            g_remove.push_back(fdir / r.file);
        }
    commit();
    return 0;
}
