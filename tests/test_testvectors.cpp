// Golden test vectors (formats/testvectors/README.md): every released file must keep
// decoding to the same voxels, and every must-fail file must keep being refused with
// the same error. The vectors are generated once by wvol_make_testvectors and never change.
#include <doctest/doctest.h>
#include <xxhash.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "digest.h"
#include "wvol/wvol.h"

#ifndef WVOL_TESTVECTORS_DIR
#error "define WVOL_TESTVECTORS_DIR as the path of formats/testvectors"
#endif

namespace {

namespace fs = std::filesystem;
using namespace wvol;
using Bytes = std::vector<uint8_t>;

const fs::path kVectors = WVOL_TESTVECTORS_DIR;

Bytes read_file(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    REQUIRE_MESSAGE(in.good(), "cannot read ", path.string());
    return Bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Whitespace-separated rows; blank lines and lines starting with '#' are skipped.
std::vector<std::vector<std::string>> read_table(const fs::path& path) {
    Bytes text = read_file(path);
    std::istringstream in(std::string(text.begin(), text.end()));
    std::vector<std::vector<std::string>> rows;
    std::string line;
    while (std::getline(in, line)) {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (line.empty() || line[0] == '#') continue;
        std::istringstream ls(line);
        std::vector<std::string> row;
        for (std::string w; ls >> w;) row.push_back(w);
        if (!row.empty()) rows.push_back(std::move(row));
    }
    return rows;
}

// Regular files in `dir`, by name.
std::vector<std::string> files_in(const fs::path& dir) {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir))
        if (e.is_regular_file()) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

// The version folders: "v<major>.<minor>" holding a digests.txt.
std::vector<fs::path> version_dirs() {
    std::vector<fs::path> dirs;
    if (!fs::is_directory(kVectors)) return dirs;
    for (const auto& e : fs::directory_iterator(kVectors)) {
        std::string n = e.path().filename().string();
        if (e.is_directory() && n.size() > 1 && n[0] == 'v' && fs::exists(e.path() / "digests.txt"))
            dirs.push_back(e.path());
    }
    std::sort(dirs.begin(), dirs.end());
    return dirs;
}


double value_at(const Bytes& v, VoxelType type, uint64_t i) {
    switch (type) {
        case VoxelType::kU8: return v[i];
        case VoxelType::kI16: { int16_t x; std::memcpy(&x, &v[2 * i], 2); return x; }
        case VoxelType::kU16: { uint16_t x; std::memcpy(&x, &v[2 * i], 2); return x; }
        case VoxelType::kF32: { float x; std::memcpy(&x, &v[4 * i], 4); return x; }
    }
    return 0;
}

// voxel() returns a double: equal to the decoded value, float32 bit for bit (so -0 is
// not +0), except that any NaN matches any NaN (double conversion may quiet a NaN).
bool same_voxel(double got, const Bytes& decoded, VoxelType type, uint64_t i) {
    if (type != VoxelType::kF32) return got == value_at(decoded, type, i);
    uint32_t want_bits;
    std::memcpy(&want_bits, &decoded[4 * i], 4);
    const float want = std::bit_cast<float>(want_bits);
    if (std::isnan(want)) return std::isnan(got);
    return std::bit_cast<uint32_t>(float(got)) == want_bits && double(want) == got;
}

std::set<std::string> all_error_code_names() {
    std::set<std::string> names;
    for (int c = 1; c < 256; ++c)
        if (std::string n = error_code_name(ErrorCode(c)); n != "unknown") names.insert(n);
    return names;
}

// Checks one golden file against its digests.txt row.
void check_golden(const fs::path& dir, const std::vector<std::string>& row, int major, int minor) {
    REQUIRE_MESSAGE(row.size() == 7, "digests.txt row needs 7 columns: file x y z type xxh64 mode");
    const std::string& name = row[0];
    INFO("golden file ", (dir / name).string());
    const fs::path path = dir / name;
    REQUIRE_MESSAGE(fs::exists(path), "listed in digests.txt but missing");
    const Bytes bytes = read_file(path);

    Status valid = validate(bytes.data(), bytes.size());
    CHECK_MESSAGE(valid.ok(), "validate(): ", error_code_name(valid.code()), ": ", valid.message());

    auto opened = CompressedVolume::open(path.string());
    REQUIRE_MESSAGE(opened.ok(), "open(): ", error_code_name(opened.status().code()), ": ",
                    opened.status().message());
    const CompressedVolume& cv = *opened;
    const VolumeInfo& info = cv.info();
    CHECK(info.version_major == major);
    CHECK(info.version_minor == minor);
    CHECK(std::to_string(info.dims.x) == row[1]);
    CHECK(std::to_string(info.dims.y) == row[2]);
    CHECK(std::to_string(info.dims.z) == row[3]);
    CHECK(std::string(voxel_type_name(info.type)) == row[4]);
    REQUIRE_MESSAGE((row[6] == "lossless" || row[6] == "lossy"), "mode must be lossless or lossy");
    CHECK(info.lossless == (row[6] == "lossless"));
    CHECK(info.file_bytes == bytes.size());

    Bytes decoded(size_t(info.original_bytes));
    REQUIRE(decoded.size() == size_t(info.dims.count()) * voxel_size(info.type));
    Status s = cv.decode(decoded.data(), decoded.size());
    REQUIRE_MESSAGE(s.ok(), "decode(): ", s.message());
    CHECK(wvol::test::hex64(wvol::test::digest_le(decoded, info.type)) == row[5]);

    Bytes one_thread(decoded.size());
    REQUIRE(cv.decode(one_thread.data(), one_thread.size(), 1).ok());
    CHECK_MESSAGE(one_thread == decoded, "decode() depends on the thread count");

    auto from_memory = CompressedVolume::from_bytes(bytes.data(), bytes.size());
    REQUIRE(from_memory.ok());
    Bytes again(decoded.size());
    REQUIRE(from_memory->decode(again.data(), again.size()).ok());
    CHECK_MESSAGE(again == decoded, "from_bytes() and open() decode differently");

    // voxel() agrees with decode() everywhere (the goldens are small).
    const Dims d = info.dims;
    uint64_t mismatches = 0;
    std::string first;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x) {
                const uint64_t i = (uint64_t(z) * d.y + y) * d.x + x;
                const double got = cv.voxel(x, y, z);
                if (same_voxel(got, decoded, info.type, i)) continue;
                if (!mismatches++) {
                    std::ostringstream m;
                    m.precision(17);
                    m << "voxel(" << x << ", " << y << ", " << z << ") = " << got << ", decode() gives "
                      << value_at(decoded, info.type, i);
                    first = m.str();
                }
            }
    CHECK_MESSAGE(mismatches == 0, mismatches, " voxel() mismatch(es), the first: ", first);

    // Block headers hold the exact min and max of the block's decoded voxels (NaN left
    // out; a block of NaN only has NaN for both).
    const Dims g = info.block_grid;
    CHECK(g.x == (d.x + 15) / 16);
    CHECK(g.y == (d.y + 15) / 16);
    CHECK(g.z == (d.z + 15) / 16);
    uint64_t bad_blocks = 0;
    for (uint32_t bz = 0; bz < g.z; ++bz)
        for (uint32_t by = 0; by < g.y; ++by)
            for (uint32_t bx = 0; bx < g.x; ++bx) {
                float mn = std::numeric_limits<float>::infinity(), mx = -mn;
                bool any = false;
                for (uint32_t z = 16 * bz; z < std::min(d.z, 16 * bz + 16); ++z)
                    for (uint32_t y = 16 * by; y < std::min(d.y, 16 * by + 16); ++y)
                        for (uint32_t x = 16 * bx; x < std::min(d.x, 16 * bx + 16); ++x) {
                            float v = float(value_at(decoded, info.type, (uint64_t(z) * d.y + y) * d.x + x));
                            if (std::isnan(v)) continue;
                            any = true;
                            mn = std::min(mn, v);
                            mx = std::max(mx, v);
                        }
                const float hmn = cv.block_min(bx, by, bz), hmx = cv.block_max(bx, by, bz);
                bool ok = any ? (hmn == mn && hmx == mx) : (std::isnan(hmn) && std::isnan(hmx));
                if (!ok && !bad_blocks++)
                    MESSAGE("block (", bx, ", ", by, ", ", bz, ") header min/max ", hmn, "/", hmx,
                            ", decoded voxels span ", mn, "/", mx);
            }
    CHECK_MESSAGE(bad_blocks == 0, bad_blocks, " block(s) with a wrong min-max header");
}

// Checks one golden file against its levels.txt row: its whole volume at levels of detail
// 1 and 2 (formats/wvol.md, "Levels of detail"), and voxel() at those levels against it.
void check_levels(const fs::path& dir, const std::vector<std::string>& row) {
    REQUIRE_MESSAGE(row.size() == 10,
                    "levels.txt row needs 10 columns: file type, then x y z xxh64 for each level");
    INFO("golden file ", (dir / row[0]).string());
    auto opened = CompressedVolume::open((dir / row[0]).string());
    REQUIRE_MESSAGE(opened.ok(), "open(): ", opened.status().message());
    const CompressedVolume& cv = *opened;
    const VoxelType type = cv.info().type;
    CHECK(std::string(voxel_type_name(type)) == row[1]);
    for (int level : {1, 2}) {
        INFO("level ", level);
        const size_t col = 2 + 4 * size_t(level - 1);
        const Dims d = cv.dims_at_level(level);
        CHECK(std::to_string(d.x) + " " + std::to_string(d.y) + " " + std::to_string(d.z) ==
              row[col] + " " + row[col + 1] + " " + row[col + 2]);
        Bytes values(size_t(d.count()) * voxel_size(type)), one_thread(values.size());
        REQUIRE(cv.decode(values.data(), values.size(), 0, level).ok());
        CHECK(wvol::test::hex64(wvol::test::digest_le(values, type)) == row[col + 3]);
        REQUIRE(cv.decode(one_thread.data(), one_thread.size(), 1, level).ok());
        CHECK_MESSAGE(one_thread == values, "decode() at a level depends on the thread count");
        uint64_t mismatches = 0;
        for (uint32_t z = 0; z < d.z; ++z)
            for (uint32_t y = 0; y < d.y; ++y)
                for (uint32_t x = 0; x < d.x; ++x)
                    mismatches += !same_voxel(cv.voxel(x, y, z, level), values, type,
                                              (uint64_t(z) * d.y + y) * d.x + x);
        CHECK_MESSAGE(mismatches == 0, mismatches, " voxel() mismatch(es) with decode() at the level");
    }
}

// The table of formats/wvol.md's "Decoder validation": check number ("13", "36a") ->
// category. Rows are "| # | check | category |"; a check's text may hold escaped pipes.
std::map<std::string, std::string> spec_checks() {
    const Bytes text = read_file(kVectors / ".." / "wvol.md");
    std::istringstream in(std::string(text.begin(), text.end()));
    std::map<std::string, std::string> checks;
    for (std::string line; std::getline(in, line);) {
        if (line.rfind("| ", 0) != 0 || line.size() < 8 || line.compare(line.size() - 2, 2, " |") != 0)
            continue;
        const size_t number_end = line.find(" | ", 2);
        const size_t category = line.rfind(" | ", line.size() - 3);
        if (number_end == std::string::npos || category == number_end) continue;
        const std::string number = line.substr(2, number_end - 2);
        if (number.empty() || !std::isdigit(static_cast<unsigned char>(number[0]))) continue;
        checks[number] = line.substr(category + 3, line.size() - 2 - (category + 3));
    }
    return checks;
}

}  // namespace

TEST_CASE("testvectors: golden files decode to their recorded digests") {
    const std::vector<fs::path> dirs = version_dirs();
    REQUIRE_MESSAGE(!dirs.empty(), "no v*/digests.txt under ", kVectors.string());
    REQUIRE_MESSAGE(fs::exists(kVectors / "v1.0" / "digests.txt"), "the v1.0 vectors are missing");
    size_t checked = 0;
    for (const fs::path& dir : dirs) {
        const std::string vname = dir.filename().string();
        INFO("version folder ", vname);
        int major = -1, minor = -1;
        char tail = 0;
        REQUIRE_MESSAGE(std::sscanf(vname.c_str(), "v%d.%d%c", &major, &minor, &tail) == 2,
                        "version folders are named v<major>.<minor>");
        const auto rows = read_table(dir / "digests.txt");
        CHECK_MESSAGE(!rows.empty(), "digests.txt lists no file");
        std::set<std::string> listed;
        for (const auto& row : rows) {
            CHECK_MESSAGE(listed.insert(row[0]).second, row[0], " is listed twice");
            CHECK_MESSAGE(row[0].rfind(vname + "-", 0) == 0, row[0], " is not named after its version");
            check_golden(dir, row, major, minor);
            ++checked;
        }
        for (const std::string& f : files_in(dir))
            if (f != "digests.txt" && f != "levels.txt")
                CHECK_MESSAGE(listed.count(f) == 1, f, " is not listed in digests.txt");
    }
    CHECK(checked > 0);
}

TEST_CASE("testvectors: golden files decode to their level digests") {
    size_t checked = 0;
    for (const fs::path& dir : version_dirs()) {
        INFO("version folder ", dir.filename().string());
        REQUIRE_MESSAGE(fs::exists(dir / "levels.txt"), "missing ", (dir / "levels.txt").string());
        std::set<std::string> goldens, listed;
        for (const auto& row : read_table(dir / "digests.txt")) goldens.insert(row[0]);
        for (const auto& row : read_table(dir / "levels.txt")) {
            CHECK_MESSAGE(listed.insert(row[0]).second, row[0], " is listed twice");
            CHECK_MESSAGE(goldens.count(row[0]) == 1, row[0], " is in levels.txt but not in digests.txt");
            check_levels(dir, row);
            ++checked;
        }
        for (const std::string& g : goldens)
            CHECK_MESSAGE(listed.count(g) == 1, g, " is not listed in levels.txt");
    }
    CHECK(checked > 0);
}

TEST_CASE("testvectors: must-fail files are refused with the listed error") {
    const fs::path dir = kVectors / "must-fail";
    REQUIRE_MESSAGE(fs::exists(dir / "expected.txt"), "missing ", (dir / "expected.txt").string());
    const auto rows = read_table(dir / "expected.txt");
    REQUIRE_MESSAGE(!rows.empty(), "expected.txt lists no file");
    const std::set<std::string> codes = all_error_code_names();
    std::set<std::string> listed;
    const std::map<std::string, std::string> checks = spec_checks();
    REQUIRE_MESSAGE(checks.count("36a") == 1, "formats/wvol.md's table of checks was not found");
    for (const auto& row : rows) {
        REQUIRE_MESSAGE((row.size() == 2 || row.size() == 3),
                        "expected.txt rows are: file error-code-name [check]");
        const std::string& name = row[0];
        const std::string& want = row[1];
        INFO("must-fail file ", (dir / name).string(), ", expected ", want);
        CHECK_MESSAGE(listed.insert(name).second, "listed twice");
        CHECK_MESSAGE(codes.count(want) == 1, "not an error code name");
        if (row.size() == 3) {
            // The check it names exists and reports the category expected of the file.
            auto check = checks.find(row[2]);
            REQUIRE_MESSAGE(check != checks.end(), "formats/wvol.md has no check ", row[2]);
            CHECK_MESSAGE(check->second == want, "check ", row[2], " reports ", check->second);
        }
        REQUIRE_MESSAGE(fs::exists(dir / name), "listed in expected.txt but missing");

        auto opened = CompressedVolume::open((dir / name).string());
        CHECK_MESSAGE(!opened.ok(), "open() accepts it");
        if (!opened.ok())
            CHECK_MESSAGE(std::string(error_code_name(opened.status().code())) == want,
                          "open(): ", error_code_name(opened.status().code()), ": ", opened.status().message());

        const Bytes bytes = read_file(dir / name);
        auto mem = CompressedVolume::from_bytes(bytes.data(), bytes.size());
        CHECK_MESSAGE(!mem.ok(), "from_bytes() accepts it");
        if (!mem.ok()) CHECK(std::string(error_code_name(mem.status().code())) == want);
        Status v = validate(bytes.data(), bytes.size());
        CHECK(std::string(error_code_name(v.code())) == want);
    }
    for (const std::string& f : files_in(dir))
        if (f != "expected.txt") CHECK_MESSAGE(listed.count(f) == 1, f, " in must-fail/ is not listed in expected.txt");
}

// The minor-1 goldens carry the placement formats/testvectors/README.md gives for them.
TEST_CASE("testvectors: minor-1 golden files carry their geometry") {
    const double spacing[3] = {0.48828125, 0.48828125, 2.5};
    const double origin[3] = {-125.5, -98.25, 1012.75};
    const double direction[9] = {0.8660254037844387, -0.5, 0, 0.5, 0.8660254037844387, 0, 0, 0, -1};
    for (const char* name : {"v1.1/v1.1-i16-lossy-keep7-placed-20x18x9.wvol", "v2.1/v2.1-u8-lossless-placed-20x16x3.wvol"}) {
        INFO(name);
        auto cv = CompressedVolume::open((kVectors / name).string());
        REQUIRE_MESSAGE(cv.ok(), cv.status().message());
        const VolumeInfo& i = cv->info();
        CHECK(i.version_minor == 1);
        CHECK(std::equal(i.spacing, i.spacing + 3, spacing));
        CHECK(std::equal(i.origin, i.origin + 3, origin));
        CHECK(std::equal(i.direction, i.direction + 9, direction));
    }
    auto plain = CompressedVolume::open((kVectors / "v1.0/v1.0-u16-lossy-keep3-16x16x16.wvol").string());
    REQUIRE(plain.ok());
    CHECK(is_default_placement(plain->info().origin, plain->info().direction));
}

// A later minor may lengthen the header and use reserved fields: this reader must then
// skip them and still decode the same voxels (formats/wvol.md, "Versioning").
TEST_CASE("testvectors: a file of a later minor version opens, its additions ignored") {
    const Bytes base = read_file(kVectors / "v1.1/v1.1-i16-lossy-keep7-placed-20x18x9.wvol");
    auto u32 = [&](const Bytes& f, size_t at) { uint32_t v; std::memcpy(&v, f.data() + at, 4); return v; };
    auto put32 = [](Bytes& f, size_t at, uint32_t v) { std::memcpy(f.data() + at, &v, 4); };
    auto put64 = [](Bytes& f, size_t at, uint64_t v) { std::memcpy(f.data() + at, &v, 8); };
    auto putf64 = [](Bytes& f, size_t at, double v) { std::memcpy(f.data() + at, &v, 8); };
    REQUIRE(std::endian::native == std::endian::little);
    const uint32_t old_header = u32(base, 12), nchunks = u32(base, 84);
    REQUIRE(old_header == 224);
    const uint64_t nblocks = 2 * 2 * 1;
    const uint64_t old_table_end = old_header + 16 * nblocks + 32 * uint64_t(nchunks);
    // Minor 3: the minor-2 scene section (scene_size 40: one interval, 3 bytes of text,
    // padding 5 bytes, here nonzero), then 16 more header bytes (nonzero); flags, reserved
    // bytes and the scene's reserved words set.
    const uint32_t scene_size = 40, added = 8 + scene_size + 16;
    Bytes f(base.begin(), base.begin() + old_header);
    f.insert(f.end(), added, 0xA5);
    f.insert(f.end(), base.begin() + old_header, base.end());
    f[10] = 3;
    put32(f, 12, old_header + added);
    put32(f, 104, 0x80000001u);
    f[108] = 7;
    put32(f, 224, scene_size);
    put32(f, 228, 0x11);         // reserved at minor 2
    put32(f, 232, 1);            // interval_count
    put32(f, 236, 0x22);         // reserved at minor 2
    putf64(f, 240, -800);
    putf64(f, 248, std::numeric_limits<double>::infinity());
    put32(f, 256, 3);            // text_bytes
    std::memcpy(f.data() + 260, "abc", 3);
    put64(f, 96, f.size());
    for (uint32_t c = 0; c < nchunks; ++c) {
        const size_t e = old_header + added + 16 * nblocks + 32 * c;
        uint64_t off;
        std::memcpy(&off, f.data() + e, 8);
        put64(f, e, off + added);
        f[e + 25] = 3;  // chunk-table reserved byte
    }
    const uint64_t table_end = old_table_end + added;
    put64(f, table_end, XXH64(f.data(), table_end, 0));

    auto later = CompressedVolume::from_bytes(f.data(), f.size());
    REQUIRE_MESSAGE(later.ok(), later.status().message());
    auto now = CompressedVolume::from_bytes(base.data(), base.size());
    REQUIRE(now.ok());
    CHECK(later->info().version_minor == 3);
    CHECK(std::equal(later->info().origin, later->info().origin + 3, now->info().origin));
    CHECK(std::equal(later->info().direction, later->info().direction + 9, now->info().direction));
    REQUIRE(later->info().scene_visible.size() == 1);
    CHECK(later->info().scene_visible[0].lo == -800);
    CHECK(later->info().scene_visible[0].hi == std::numeric_limits<double>::infinity());
    CHECK(later->info().scene_description == "abc");
    Bytes a(size_t(now->info().original_bytes)), b(a.size());
    REQUIRE(now->decode(a.data(), a.size()).ok());
    REQUIRE(later->decode(b.data(), b.size()).ok());
    CHECK(a == b);

    // Labelled minor 2, the same bytes are corrupt: there the header ends at the scene.
    Bytes m2 = f;
    m2[10] = 2;
    put64(m2, table_end, XXH64(m2.data(), table_end, 0));
    auto refused = CompressedVolume::from_bytes(m2.data(), m2.size());
    CHECK(!refused.ok());
}

// The minor-2 golden carries the scene formats/testvectors/README.md gives for it.
TEST_CASE("testvectors: the minor-2 golden file carries its scene") {
    auto cv = CompressedVolume::open((kVectors / "v2.2/v2.2-f32-lossy-keep10-scene-96x16x8.wvol").string());
    REQUIRE_MESSAGE(cv.ok(), cv.status().message());
    const VolumeInfo& i = cv->info();
    CHECK(i.version_minor == 2);
    REQUIRE(i.scene_visible.size() == 2);
    CHECK(i.scene_visible[0].lo == -std::numeric_limits<double>::infinity());
    CHECK(i.scene_visible[0].hi == -50);
    CHECK(i.scene_visible[1].lo == 640);
    CHECK(i.scene_visible[1].hi == std::numeric_limits<double>::infinity());
    CHECK(i.scene_description.find("\"transfer_functions\"") != std::string::npos);
}
