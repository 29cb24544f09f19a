// Tests for formats/io: NRRD and raw reading and writing, atomic output.
#include <doctest/doctest.h>

#include "data_files.h"
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <png.h>
#include <zlib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "wvol/image_io.h"
#include "wvol/signals.h"  // the tools' signal handlers
#include "temp_dir.h"
#include "volume_io_util.h"
#include "wvol/volume_io.h"

namespace fs = std::filesystem;
using wvol::Dims;
using wvol::ErrorCode;
using wvol::VoxelType;
using namespace wvol::io;

namespace {

using wvol::test::TempDir;
using namespace wvol::test::io_util;

const VoxelType kAllTypes[] = {VoxelType::kU8, VoxelType::kI16, VoxelType::kU16, VoxelType::kF32};

}  // namespace

TEST_CASE("round trip .nrrd, .nhdr and .raw for every type") {
    TempDir dir;
    const Dims all_dims[] = {{3, 1, 5}, {1, 1, 1}, {7, 6, 5}, {1, 9, 1}};
    uint32_t seed = 0;
    for (VoxelType type : kAllTypes) {
        for (const Dims& dims : all_dims) {
            Volume v = make_volume(type, dims, ++seed);
            v.spacing[0] = 0.5;
            v.spacing[1] = 3.2;
            v.spacing[2] = 1e-3;
            for (const std::string ext : {".nrrd", ".nhdr", ".raw"}) {
                CAPTURE(int(type));
                CAPTURE(ext);
                CAPTURE(dims.x);
                CAPTURE(dims.z);
                const std::string path = dir.file("vol" + std::to_string(seed) + ext.substr(1) + ext);
                REQUIRE(write_volume(path, v.view()).ok());
                std::optional<RawLayout> layout;
                if (ext == ".raw") layout = RawLayout{dims, type, false};
                auto r = read_volume(path, layout);
                REQUIRE(r.ok());
                CHECK(r->type == type);
                CHECK(r->dims == dims);
                CHECK(r->data == v.data);
                if (ext != ".raw") {
                    CHECK(r->spacing[0] == 0.5);
                    CHECK(r->spacing[1] == 3.2);
                    CHECK(r->spacing[2] == 1e-3);
                } else {
                    CHECK(fs::file_size(path) == v.data.size());
                }
            }
        }
    }
    CHECK_FALSE(dir.has_temp_files());
}

TEST_CASE("written NRRD headers") {
    TempDir dir;
    Volume v = make_volume(VoxelType::kU16, {4, 3, 2});
    v.spacing[0] = 1;
    v.spacing[1] = 0.1;
    v.spacing[2] = 2.5;

    SUBCASE("attached") {
        REQUIRE(write_volume(dir.file("a.nrrd"), v.view()).ok());
        const std::string text = get(dir.file("a.nrrd"));
        CHECK(text.rfind("NRRD0004\n", 0) == 0);
        CHECK(contains(text, "\ntype: unsigned short\n"));
        CHECK(contains(text, "\ndimension: 3\n"));
        CHECK(contains(text, "\nsizes: 4 3 2\n"));
        CHECK(contains(text, "\nspacings: 1 0.1 2.5\n"));
        CHECK(contains(text, "\nendian: little\n"));
        CHECK(contains(text, "\nencoding: raw\n\n"));
        CHECK(text.size() == text.find("\n\n") + 2 + v.data.size());
        CHECK(text.substr(text.size() - v.data.size()) == as_string(v.data));
    }
    SUBCASE("detached names <stem>.raw beside it") {
        REQUIRE(write_volume(dir.file("b.nhdr"), v.view()).ok());
        CHECK(dir.names() == std::vector<std::string>{"b.nhdr", "b.raw"});
        const std::string text = get(dir.file("b.nhdr"));
        CHECK(contains(text, "\ndata file: b.raw\n"));
        CHECK(get(dir.file("b.raw")) == as_string(v.data));
    }
    SUBCASE("bad volumes and extensions") {
        CHECK(write_volume(dir.file("c.wvol"), v.view()).code() == ErrorCode::kInvalidArgument);
        CHECK(write_volume(dir.file("noext"), v.view()).code() == ErrorCode::kInvalidArgument);
        Volume empty = v;
        empty.dims.y = 0;
        CHECK(write_volume(dir.file("c.nrrd"), empty.view()).code() == ErrorCode::kInvalidArgument);
        Volume bad = v;
        bad.spacing[1] = std::numeric_limits<double>::quiet_NaN();
        CHECK(write_volume(dir.file("c.nrrd"), bad.view()).code() == ErrorCode::kInvalidArgument);
        CHECK(dir.names().empty());
    }
    SUBCASE("extensions are case-insensitive") {
        REQUIRE(write_volume(dir.file("D.NRRD"), v.view()).ok());
        auto r = read_volume(dir.file("D.NRRD"), std::nullopt);
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
    }
}

TEST_CASE("NRRD keeps an oblique placement through a write and a read") {
    TempDir dir;
    Volume v;
    v.type = VoxelType::kI16;
    v.dims = {3, 2, 2};
    v.data.assign(12 * 2, 7);
    const double spacing[3] = {0.48828125, 0.48828125, 2.5};
    const double origin[3] = {-125.5, -98.25, 1012.75};
    const double direction[9] = {0.8660254037844387, -0.5, 0, 0.5, 0.8660254037844387, 0, 0, 0, -1};
    std::copy(spacing, spacing + 3, v.spacing);
    std::copy(origin, origin + 3, v.origin);
    std::copy(direction, direction + 9, v.direction);
    for (const char* name : {"p.nrrd", "p.nhdr"}) {
        INFO(name);
        REQUIRE(write_volume(dir.file(name), v.view()).ok());
        auto r = read_volume(dir.file(name), std::nullopt);
        REQUIRE_MESSAGE(r.ok(), r.status().message());
        for (int i = 0; i < 3; ++i) CHECK(r->spacing[i] == doctest::Approx(spacing[i]).epsilon(1e-15));
        for (int i = 0; i < 3; ++i) CHECK(r->origin[i] == origin[i]);
        for (int i = 0; i < 9; ++i) CHECK(r->direction[i] == doctest::Approx(direction[i]).epsilon(1e-15));
        CHECK(r->data == v.data);
    }
    // The default placement still writes "spacings", as before geometry existed.
    Volume plain = v;
    std::fill(plain.origin, plain.origin + 3, 0.0);
    const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    std::copy(identity, identity + 9, plain.direction);
    REQUIRE(write_volume(dir.file("q.nrrd"), plain.view()).ok());
    auto text = read_file(dir.file("q.nrrd"));
    REQUIRE(text.ok());
    const std::string head(text->begin(), text->begin() + 200);
    CHECK(head.find("spacings: 0.48828125 0.48828125 2.5") != std::string::npos);
    CHECK(head.find("space:") == std::string::npos);
    CHECK(head.find("space directions") == std::string::npos);
}

TEST_CASE("NRRD type synonyms") {
    TempDir dir;
    const std::pair<const char*, VoxelType> names[] = {
        {"uchar", VoxelType::kU8},           {"unsigned char", VoxelType::kU8},
        {"uint8", VoxelType::kU8},           {"uint8_t", VoxelType::kU8},
        {"short", VoxelType::kI16},          {"short int", VoxelType::kI16},
        {"signed short", VoxelType::kI16},   {"signed short int", VoxelType::kI16},
        {"int16", VoxelType::kI16},          {"int16_t", VoxelType::kI16},
        {"ushort", VoxelType::kU16},         {"unsigned short", VoxelType::kU16},
        {"unsigned short int", VoxelType::kU16}, {"uint16", VoxelType::kU16},
        {"uint16_t", VoxelType::kU16},       {"float", VoxelType::kF32},
    };
    for (const auto& entry : names) {
        const std::string name = entry.first;
        const VoxelType type = entry.second;
        CAPTURE(name);
        Volume v = make_volume(type, {2, 3, 1});
        put(dir.file("t.nrrd"), header(name, "2 3 1", "raw", "little") + "\n" + as_string(v.data));
        auto r = read_nrrd(dir.file("t.nrrd"));
        REQUIRE(r.ok());
        CHECK(r->type == type);
        CHECK(r->data == v.data);
    }
}

TEST_CASE("gzip NRRD") {
    TempDir dir;
    for (VoxelType type : kAllTypes) {
        CAPTURE(int(type));
        Volume v = make_volume(type, {5, 4, 3});
        const char* tname = type == VoxelType::kU8    ? "uchar"
                            : type == VoxelType::kI16 ? "short"
                            : type == VoxelType::kU16 ? "ushort"
                                                      : "float";
        SUBCASE("attached") {
            put(dir.file("g.nrrd"),
                header(tname, "5 4 3", "gzip", "little") + "\n" + compress(as_string(v.data)));
            auto r = read_nrrd(dir.file("g.nrrd"));
            REQUIRE(r.ok());
            CHECK(r->data == v.data);
        }
        SUBCASE("detached, encoding gz, zlib wrapper") {
            put(dir.file("g.nhdr"), header(tname, "5 4 3", "gz", "little", "data file: g.raw.z\n"));
            put(dir.file("g.raw.z"), compress(as_string(v.data), 15));
            auto r = read_nrrd(dir.file("g.nhdr"));
            REQUIRE(r.ok());
            CHECK(r->data == v.data);
        }
        SUBCASE("big-endian") {
            put(dir.file("g.nhdr"), header(tname, "5 4 3", "gzip", "big", "data file: g.raw.gz\n"));
            put(dir.file("g.raw.gz"), compress(reversed_elements(v.data, width(type))));
            auto r = read_nrrd(dir.file("g.nhdr"));
            REQUIRE(r.ok());
            CHECK(r->data == v.data);
        }
    }
    Volume v = make_volume(VoxelType::kU16, {6, 5, 4});
    const std::string data = as_string(v.data);
    SUBCASE("concatenated gzip members") {
        const std::string half1 = data.substr(0, 77), half2 = data.substr(77);
        put(dir.file("c.nrrd"),
            header("ushort", "6 5 4", "gzip", "little") + "\n" + compress(half1) + compress(half2));
        auto r = read_nrrd(dir.file("c.nrrd"));
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
    }
    SUBCASE("byte skip applies after decompression") {
        put(dir.file("s.nrrd"), header("ushort", "6 5 4", "gzip", "little", "byte skip: 9\n") +
                                    "\n" + compress("123456789" + data));
        auto r = read_nrrd(dir.file("s.nrrd"));
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
    }
    SUBCASE("extra decompressed data is accepted") {
        put(dir.file("e.nrrd"),
            header("ushort", "6 5 4", "gzip", "little") + "\n" + compress(data + "trailing"));
        auto r = read_nrrd(dir.file("e.nrrd"));
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
    }
    SUBCASE("truncated, attached") {
        put(dir.file("t.nrrd"), header("ushort", "6 5 4", "gzip", "little") + "\n" +
                                    compress(data.substr(0, 100)));
        auto r = read_nrrd(dir.file("t.nrrd"));
        CHECK(r.status().code() == ErrorCode::kTruncated);
        CHECK(contains(r.status().message(), "decompresses to 100 bytes, sizes need 240"));
    }
    SUBCASE("truncated, detached names the data file") {
        put(dir.file("t.nhdr"), header("ushort", "6 5 4", "gzip", "little", "data file: t.raw.gz\n"));
        put(dir.file("t.raw.gz"), compress(data.substr(0, 100)));
        auto r = read_nrrd(dir.file("t.nhdr"));
        CHECK(r.status().code() == ErrorCode::kTruncated);
        CHECK(contains(r.status().message(), "t.raw.gz"));
        CHECK(contains(r.status().message(), "sizes need 240"));
    }
    SUBCASE("cut-off gzip stream") {
        const std::string z = compress(data);
        put(dir.file("t.nrrd"),
            header("ushort", "6 5 4", "gzip", "little") + "\n" + z.substr(0, z.size() / 2));
        CHECK(read_nrrd(dir.file("t.nrrd")).status().code() == ErrorCode::kTruncated);
        put(dir.file("t.nrrd"),
            header("ushort", "6 5 4", "gzip", "little") + "\n" + z.substr(0, z.size() - 4));
        CHECK(read_nrrd(dir.file("t.nrrd")).status().code() == ErrorCode::kTruncated);
    }
    SUBCASE("corrupt gzip") {
        put(dir.file("x.nrrd"), header("ushort", "6 5 4", "gzip", "little") + "\n" +
                                    std::string(300, 'x'));
        CHECK(read_nrrd(dir.file("x.nrrd")).status().code() == ErrorCode::kCorrupt);
    }
    SUBCASE("byte skip -1 is raw-only") {
        put(dir.file("m.nrrd"), header("ushort", "6 5 4", "gzip", "little", "byte skip: -1\n") +
                                    "\n" + compress(data));
        CHECK(read_nrrd(dir.file("m.nrrd")).status().code() == ErrorCode::kUnsupported);
    }
}

TEST_CASE("big-endian input gives native values") {
    TempDir dir;
    // 0x0102, 0xABCD, 0xFFFE as big-endian bytes.
    const std::string be16("\x01\x02\xAB\xCD\xFF\xFE", 6);
    SUBCASE("raw u16 and i16") {
        put(dir.file("be.bin"), be16);
        auto u = read_raw(dir.file("be.bin"), RawLayout{{3, 1, 1}, VoxelType::kU16, true});
        REQUIRE(u.ok());
        uint16_t uv[3];
        std::memcpy(uv, u->data.data(), sizeof uv);
        CHECK(uv[0] == 0x0102);
        CHECK(uv[1] == 0xABCD);
        CHECK(uv[2] == 0xFFFE);
        auto s = read_raw(dir.file("be.bin"), RawLayout{{1, 3, 1}, VoxelType::kI16, true});
        REQUIRE(s.ok());
        int16_t sv[3];
        std::memcpy(sv, s->data.data(), sizeof sv);
        CHECK(sv[0] == 258);
        CHECK(sv[2] == -2);
    }
    SUBCASE("raw f32") {
        const std::string bef("\x3F\x80\x00\x00\xC0\x49\x0F\xDB", 8);  // 1.0, -3.14159274
        put(dir.file("f.bin"), bef);
        auto f = read_raw(dir.file("f.bin"), RawLayout{{2, 1, 1}, VoxelType::kF32, true});
        REQUIRE(f.ok());
        float fv[2];
        std::memcpy(fv, f->data.data(), sizeof fv);
        CHECK(fv[0] == 1.0f);
        CHECK(fv[1] == doctest::Approx(-3.14159274));
    }
    SUBCASE("NRRD raw, attached and detached") {
        put(dir.file("be.nrrd"), header("ushort", "1 1 3", "raw", "big") + "\n" + be16);
        auto a = read_nrrd(dir.file("be.nrrd"));
        REQUIRE(a.ok());
        uint16_t av[3];
        std::memcpy(av, a->data.data(), sizeof av);
        CHECK(av[0] == 0x0102);
        CHECK(av[1] == 0xABCD);
        put(dir.file("be.nhdr"), header("int16", "3 1 1", "raw", "big", "data file: be.dat\n"));
        put(dir.file("be.dat"), be16);
        auto d = read_nrrd(dir.file("be.nhdr"));
        REQUIRE(d.ok());
        int16_t dv[3];
        std::memcpy(dv, d->data.data(), sizeof dv);
        CHECK(dv[0] == 258);
        CHECK(dv[2] == -2);
    }
    SUBCASE("one-byte types need no endian field") {
        put(dir.file("u8.nrrd"), "NRRD0001\ntype: uchar\ndimension: 3\nsizes: 2 1 1\nencoding: raw\n\nAB");
        auto r = read_nrrd(dir.file("u8.nrrd"));
        REQUIRE(r.ok());
        CHECK(as_string(r->data) == "AB");
    }
}

TEST_CASE("NRRD header features") {
    TempDir dir;
    Volume v = make_volume(VoxelType::kI16, {3, 2, 2});
    const std::string data = as_string(v.data);
    SUBCASE("comments, key/value pairs, unknown fields, CRLF") {
        put(dir.file("k.nrrd"),
            "NRRD0005\r\n# a comment: with colon\r\ntype: short\r\ndimension: 3\r\n"
            "my key:=some: value\r\nsizes:   3 2 2 \r\ncontent: x:=y\r\nspace: left-posterior-superior\r\n"
            "kinds: domain domain domain\r\nendian: little\r\nencoding: raw\r\n\r\n" +
                data);
        auto r = read_nrrd(dir.file("k.nrrd"));
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
    }
    SUBCASE("spacings with nan") {
        put(dir.file("n.nrrd"),
            header("short", "3 2 2", "raw", "little", "spacings: nan 2.5 NaN\n") + "\n" + data);
        auto r = read_nrrd(dir.file("n.nrrd"));
        REQUIRE(r.ok());
        CHECK(r->spacing[0] == 1);
        CHECK(r->spacing[1] == 2.5);
        CHECK(r->spacing[2] == 1);
    }
    SUBCASE("space directions give the spacings") {
        put(dir.file("d.nrrd"),
            header("short", "3 2 2", "raw", "little",
                   "space: RAS\nspace directions: (0,3,4) (0.5,0,0) (0, 0, -2)\n") +
                "\n" + data);
        auto r = read_nrrd(dir.file("d.nrrd"));
        REQUIRE(r.ok());
        CHECK(r->spacing[0] == doctest::Approx(5));
        CHECK(r->spacing[1] == doctest::Approx(0.5));
        CHECK(r->spacing[2] == doctest::Approx(2));
        // RAS to LPS: x and y rows change sign. Columns are the unit axis directions.
        const double want[9] = {0, -1, 0, -0.6, 0, 0, 0.8, 0, -1};
        for (int i = 0; i < 9; ++i) CHECK(r->direction[i] == doctest::Approx(want[i]));
        CHECK(r->origin[0] == 0);
    }
    SUBCASE("space origin, in the named space, becomes LPS") {
        for (const char* space : {"right-anterior-superior", "RAS", "left-posterior-superior", "LPS", "scanner-xyz"}) {
            INFO(space);
            put(dir.file("g.nrrd"), header("short", "3 2 2", "raw", "little",
                                           std::string("space: ") + space +
                                               "\nspace directions: (2,0,0) (0,2,0) (0,0,3)\nspace origin: (10,-20.5,30)\n") +
                                        "\n" + data);
            auto r = read_nrrd(dir.file("g.nrrd"));
            REQUIRE_MESSAGE(r.ok(), r.status().message());
            const bool ras = std::string(space) == "RAS" || std::string(space) == "right-anterior-superior";
            CHECK(r->origin[0] == (ras ? -10 : 10));
            CHECK(r->origin[1] == (ras ? 20.5 : -20.5));
            CHECK(r->origin[2] == 30);
            CHECK(r->direction[0] == (ras ? -1 : 1));
            CHECK(r->direction[4] == (ras ? -1 : 1));
            CHECK(r->direction[8] == 1);
            CHECK(r->spacing[2] == 3);
        }
    }
    SUBCASE("geometry that must fail") {
        auto fails = [&](const std::string& fields, const char* hint) {
            put(dir.file("b.nrrd"), header("short", "3 2 2", "raw", "little", fields) + "\n" + data);
            auto r = read_nrrd(dir.file("b.nrrd"));
            REQUIRE(!r.ok());
            CHECK(r.status().code() != ErrorCode::kOk);
            CHECK_MESSAGE(r.status().message().find(hint) != std::string::npos, r.status().message());
        };
        fails("space: RAS\nspace directions: (1,0,0) (2,0,0) (0,0,1)\n", "linearly dependent");
        fails("space: RAS\nspace directions: (1,0,0) (0,1,0) (0,0,1)\nspace origin: (1,2)x\n", "space origin");
        fails("space: RAS\nspace directions: (1,0,0) (0,1,0) (0,0,1)\nspace origin: (1,inf,3)\n", "space origin");
        fails("space: RAS\nspace directions: (1,0,0,0) (0,1,0) (0,0,1)\n", "1 to 3 components");
        fails("space: right-anterior-superior-time\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n", "not supported");
    }
    SUBCASE("no spacing information means 1") {
        put(dir.file("o.nrrd"), header("short", "3 2 2", "raw", "little") + "\n" + data);
        auto r = read_nrrd(dir.file("o.nrrd"));
        REQUIRE(r.ok());
        CHECK(r->spacing[0] == 1);
        CHECK(r->spacing[2] == 1);
    }
    SUBCASE("line skip and byte skip in a detached data file") {
        fs::create_directory(dir.path / "sub");
        put(dir.file("sub/l.nhdr"),
            header("short", "3 2 2", "raw", "little", "datafile: l.dat\nline skip: 2\nbyte skip: 3\n"));
        put(dir.file("sub/l.dat"), "first line\nsecond\nxyz" + data + "trailing is fine");
        auto r = read_nrrd(dir.file("sub/l.nhdr"));
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
    }
    SUBCASE("byte skip -1: data at the end of the file") {
        put(dir.file("e.nhdr"), header("short", "3 2 2", "raw", "little", "data file: e.dat\nbyte skip: -1\n"));
        put(dir.file("e.dat"), "some preamble of any length" + data);
        auto r = read_nrrd(dir.file("e.nhdr"));
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
    }
    SUBCASE("header ending at end of file") {
        put(dir.file("f.nhdr"), header("short", "3 2 2", "raw", "little", "data file: f.dat"));
        put(dir.file("f.dat"), data);
        auto r = read_nrrd(dir.file("f.nhdr"));
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
    }
    SUBCASE("absolute data file path") {
        put(dir.file("a.dat"), data);
        put(dir.file("a.nhdr"), header("short", "3 2 2", "raw", "little", "data file: " + dir.file("a.dat") + "\n"));
        auto r = read_nrrd(dir.file("a.nhdr"));
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
    }
}

TEST_CASE("NRRD input that must fail") {
    TempDir dir;
    const std::string data(240, '\x07');
    auto attached = [&](const std::string& text) {
        put(dir.file("bad.nrrd"), text);
        return read_nrrd(dir.file("bad.nrrd")).status();
    };
    SUBCASE("unsupported encodings") {
        for (const char* enc : {"ascii", "text", "hex", "bzip2", "bz2", "zrl"}) {
            CAPTURE(enc);
            auto st = attached(header("ushort", "6 5 4", enc, "little") + "\n" + data);
            CHECK(st.code() == ErrorCode::kUnsupported);
            CHECK(contains(st.message(), enc));
        }
    }
    SUBCASE("unsupported types") {
        for (const char* type : {"double", "int", "signed char", "int8", "uint32", "long long", "block"}) {
            CAPTURE(type);
            auto st = attached(header(type, "6 5 4", "raw", "little") + "\n" + data);
            CHECK(st.code() == ErrorCode::kUnsupported);
            CHECK(contains(st.message(), type));
        }
    }
    SUBCASE("dimension other than 3") {
        auto st = attached("NRRD0004\ntype: ushort\ndimension: 2\nsizes: 12 10\nendian: little\nencoding: raw\n\n" + data);
        CHECK(st.code() == ErrorCode::kUnsupported);
        CHECK(contains(st.message(), "dimension 2"));
        st = attached("NRRD0004\ntype: ushort\ndimension: 4\nsizes: 1 6 5 4\nendian: little\nencoding: raw\n\n" + data);
        CHECK(st.code() == ErrorCode::kUnsupported);
    }
    SUBCASE("truncated raw, attached") {
        auto st = attached(header("ushort", "6 5 4", "raw", "little") + "\n" + data.substr(0, 200));
        CHECK(st.code() == ErrorCode::kTruncated);
        CHECK(contains(st.message(), "200 bytes, sizes need 240"));
        CHECK_FALSE(contains(st.message(), "bad.nrrd"));
    }
    SUBCASE("truncated raw, detached names the data file") {
        put(dir.file("d.nhdr"), header("ushort", "6 5 4", "raw", "little", "data file: d.raw\n"));
        put(dir.file("d.raw"), data.substr(0, 100));
        auto st = read_nrrd(dir.file("d.nhdr")).status();
        CHECK(st.code() == ErrorCode::kTruncated);
        CHECK(st.message() == "data file d.raw has 100 bytes, sizes need 240");
    }
    SUBCASE("header without data") {
        CHECK(attached(header("ushort", "6 5 4", "raw", "little")).code() == ErrorCode::kTruncated);
    }
    SUBCASE("sizes whose product overflows") {
        auto st = attached(header("ushort", "4294967295 4294967295 4294967295", "raw", "little") + "\n");
        CHECK(st.code() == ErrorCode::kTooLarge);
        st = attached(header("ushort", "4294967296 1 1", "raw", "little") + "\n");
        CHECK(st.code() == ErrorCode::kTooLarge);
        st = attached(header("ushort", "99999999999999999999999 1 1", "raw", "little") + "\n");
        CHECK(st.code() == ErrorCode::kTooLarge);
    }
    SUBCASE("more voxels than the limit, refused before the data are looked at") {
        put(dir.file("big.nhdr"), header("float", "100000 100000 100000", "raw", "little", "data file: nowhere.raw\n"));
        auto st = read_nrrd(dir.file("big.nhdr")).status();
        CHECK(st.code() == ErrorCode::kTooLarge);
        CHECK(contains(st.message(), "1000000000000000"));
        CHECK(contains(st.message(), std::to_string(uint64_t(1) << 34)));
        ReadLimits limits;
        limits.max_voxels = 100;
        put(dir.file("small.nrrd"), header("ushort", "6 5 4", "raw", "little") + "\n" + data);
        st = read_nrrd(dir.file("small.nrrd"), limits).status();
        CHECK(st.code() == ErrorCode::kTooLarge);
        CHECK(contains(st.message(), "120 voxels"));
        CHECK(contains(st.message(), "100"));
        limits.max_voxels = 120;
        CHECK(read_nrrd(dir.file("small.nrrd"), limits).ok());
    }
    SUBCASE("missing data file") {
        put(dir.file("m.nhdr"), header("ushort", "6 5 4", "raw", "little", "data file: absent.raw\n"));
        auto st = read_nrrd(dir.file("m.nhdr")).status();
        CHECK(st.code() == ErrorCode::kIo);
        CHECK(contains(st.message(), "absent.raw"));
    }
    SUBCASE("several data files") {
        put(dir.file("l.nhdr"), header("ushort", "6 5 4", "raw", "little", "data file: LIST\na.raw\nb.raw\n"));
        CHECK(read_nrrd(dir.file("l.nhdr")).status().code() == ErrorCode::kUnsupported);
        put(dir.file("p.nhdr"), header("ushort", "6 5 4", "raw", "little", "data file: slice%03d.raw 1 4 1 2\n"));
        CHECK(read_nrrd(dir.file("p.nhdr")).status().code() == ErrorCode::kUnsupported);
    }
    SUBCASE("malformed headers") {
        CHECK(attached("").code() == ErrorCode::kBadMagic);
        CHECK(attached("P5\n3 3\n255\n").code() == ErrorCode::kBadMagic);
        CHECK(attached("NRRD0006\ntype: uchar\n").code() == ErrorCode::kUnsupportedVersion);
        CHECK(attached(header("ushort", "6 5 4", "raw", "") + "\n" + data).code() == ErrorCode::kCorrupt);
        CHECK(attached(header("ushort", "6 5 4", "raw", "middle") + "\n" + data).code() == ErrorCode::kCorrupt);
        CHECK(attached(header("ushort", "6 0 4", "raw", "little") + "\n" + data).code() == ErrorCode::kCorrupt);
        CHECK(attached(header("ushort", "6 -5 4", "raw", "little") + "\n" + data).code() == ErrorCode::kCorrupt);
        CHECK(attached(header("ushort", "6 5", "raw", "little") + "\n" + data).code() == ErrorCode::kCorrupt);
        CHECK(attached(header("ushort", "6 5 4", "raw", "little", "spacings: 1 0 1\n") + "\n" + data).code() ==
              ErrorCode::kCorrupt);
        CHECK(attached(header("ushort", "6 5 4", "raw", "little", "sizes: 6 5 4\n") + "\n" + data).code() ==
              ErrorCode::kCorrupt);
        CHECK(attached(header("ushort", "6 5 4", "raw", "little", "this is no field\n") + "\n" + data).code() ==
              ErrorCode::kCorrupt);
        CHECK(attached(header("ushort", "6 5 4", "raw", "little", "line skip: -1\n") + "\n" + data).code() ==
              ErrorCode::kCorrupt);
        CHECK(attached(header("ushort", "6 5 4", "raw", "little", "byte skip: -2\n") + "\n" + data).code() ==
              ErrorCode::kCorrupt);
        CHECK(attached("NRRD0004\ntype: ushort\nsizes: 6 5 4\nendian: little\nencoding: raw\n\n" + data).code() ==
              ErrorCode::kCorrupt);
    }
    SUBCASE("header size bounds") {
        std::string big = "NRRD0004\n";
        while (big.size() < (size_t(3) << 20)) big += "# padding comment line\n";
        CHECK(attached(big).code() == ErrorCode::kTooLarge);
        CHECK(attached("NRRD0004\ncontent: " + std::string(size_t(1) << 17, 'a') + "\n").code() ==
              ErrorCode::kCorrupt);
    }
    SUBCASE("not a file") {
        CHECK(read_nrrd(dir.file("nothing.nrrd")).status().code() == ErrorCode::kIo);
        CHECK(read_nrrd(dir.path.string()).status().code() == ErrorCode::kIo);
    }
}

TEST_CASE("raw input") {
    TempDir dir;
    Volume v = make_volume(VoxelType::kF32, {3, 1, 5});
    put(dir.file("v.raw"), as_string(v.data));
    SUBCASE("exact size") {
        auto r = read_raw(dir.file("v.raw"), RawLayout{{3, 1, 5}, VoxelType::kF32, false});
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
        CHECK(r->spacing[0] == 1);
    }
    SUBCASE("size mismatch names both sizes") {
        auto st = read_raw(dir.file("v.raw"), RawLayout{{3, 2, 5}, VoxelType::kF32, false}).status();
        CHECK(st.code() == ErrorCode::kCorrupt);
        CHECK(contains(st.message(), "60"));
        CHECK(contains(st.message(), "120"));
        put(dir.file("w.raw"), as_string(v.data) + "x");
        st = read_raw(dir.file("w.raw"), RawLayout{{3, 1, 5}, VoxelType::kF32, false}).status();
        CHECK(st.code() == ErrorCode::kCorrupt);
        CHECK(contains(st.message(), "61"));
    }
    SUBCASE("limits and bad dims") {
        ReadLimits limits;
        limits.max_voxels = 14;
        CHECK(read_raw(dir.file("v.raw"), RawLayout{{3, 1, 5}, VoxelType::kF32, false}, limits).status().code() ==
              ErrorCode::kTooLarge);
        CHECK(read_raw(dir.file("v.raw"), RawLayout{{0, 1, 5}, VoxelType::kF32, false}).status().code() ==
              ErrorCode::kInvalidArgument);
        CHECK(read_raw(dir.file("none.raw"), RawLayout{{3, 1, 5}, VoxelType::kF32, false}).status().code() ==
              ErrorCode::kIo);
    }
    SUBCASE("read_volume needs a layout for raw input") {
        auto st = read_volume(dir.file("v.raw"), std::nullopt).status();
        CHECK(st.code() == ErrorCode::kInvalidArgument);
        CHECK(st.message() == "raw input needs --dims and --type");
        CHECK(read_volume(dir.file("v.raw"), RawLayout{{5, 3, 1}, VoxelType::kF32, false}).ok());
    }
}

TEST_CASE("atomic writes") {
    TempDir dir;
    const std::string path = dir.file("out.bin");
    SUBCASE("new file, refused overwrite, allowed overwrite") {
        REQUIRE(write_file_atomic(path, "first", 5).ok());
        CHECK(get(path) == "first");
        auto st = write_file_atomic(path, "second", 6);
        CHECK(st.code() == ErrorCode::kIo);
        CHECK(st.message() == "already exists (use -f to overwrite)");
        CHECK(get(path) == "first");
        CHECK(dir.names() == std::vector<std::string>{"out.bin"});
        // open() refuses already, before the caller encodes anything or a temporary exists;
        // the rename at commit() would refuse too, but only after all the work.
        AtomicFile early;
        CHECK(early.open(path).code() == ErrorCode::kIo);
        CHECK(dir.names() == std::vector<std::string>{"out.bin"});
        WriteOptions force;
        force.overwrite = true;
        REQUIRE(write_file_atomic(path, "second", 6, force).ok());
        CHECK(get(path) == "second");
        CHECK(dir.names() == std::vector<std::string>{"out.bin"});
    }
    SUBCASE("permissions follow the umask") {
        const mode_t mask = ::umask(027);
        REQUIRE(write_file_atomic(path, "x", 1).ok());
        ::umask(mask);
        struct stat st {};
        REQUIRE(::stat(path.c_str(), &st) == 0);
        CHECK((st.st_mode & 0777) == 0640);
    }
    SUBCASE("temporary name and abandoning") {
        {
            AtomicFile f;
            REQUIRE(f.open(path).ok());
            const std::string prefix = dir.file(".out.bin.tmp." + std::to_string(::getpid()) + ".");
            CHECK(f.temp_path().rfind(prefix, 0) == 0);
            CHECK(fs::exists(f.temp_path()));
            REQUIRE(f.write("abc", 3).ok());
            CHECK_FALSE(fs::exists(path));
        }
        CHECK(dir.names().empty());
        AtomicFile g;
        REQUIRE(g.open(path).ok());
        g.abandon();
        CHECK(dir.names().empty());
        CHECK(g.commit().code() == ErrorCode::kInvalidArgument);
    }
    SUBCASE("streamed commit") {
        AtomicFile f;
        REQUIRE(f.open(path).ok());
        REQUIRE(f.write("ab", 2).ok());
        REQUIRE(f.write("", 0).ok());
        REQUIRE(f.write("cd", 2).ok());
        REQUIRE(f.commit().ok());
        CHECK(get(path) == "abcd");
        CHECK(dir.names() == std::vector<std::string>{"out.bin"});
    }
    SUBCASE("a file created after open is not replaced") {
        AtomicFile f;
        REQUIRE(f.open(path).ok());
        REQUIRE(f.write("mine", 4).ok());
        put(path, "theirs");
        auto st = f.commit();
        CHECK(st.code() == ErrorCode::kIo);
        CHECK(contains(st.message(), "already exists"));
        CHECK(get(path) == "theirs");
        CHECK(dir.names() == std::vector<std::string>{"out.bin"});
    }
    SUBCASE("nonexistent directory") {
        auto st = write_file_atomic(dir.file("no/such/dir/out.bin"), "x", 1);
        CHECK(st.code() == ErrorCode::kIo);
        CHECK(write_volume(dir.file("nodir/v.nrrd"), make_volume(VoxelType::kU8, {1, 1, 1}).view()).code() ==
              ErrorCode::kIo);
        CHECK(dir.names().empty());
    }
    SUBCASE("write_volume refuses existing outputs and leaves nothing behind") {
        Volume v = make_volume(VoxelType::kU16, {2, 2, 2});
        put(dir.file("h.nhdr"), "old header");
        CHECK(write_volume(dir.file("h.nhdr"), v.view()).code() == ErrorCode::kIo);
        CHECK(dir.names() == std::vector<std::string>{"h.nhdr"});
        CHECK(get(dir.file("h.nhdr")) == "old header");
        put(dir.file("r.raw"), "old data");
        CHECK(write_volume(dir.file("r.nhdr"), v.view()).code() == ErrorCode::kIo);
        CHECK(dir.names() == std::vector<std::string>{"h.nhdr", "r.raw"});
        WriteOptions force;
        force.overwrite = true;
        REQUIRE(write_volume(dir.file("r.nhdr"), v.view(), force).ok());
        CHECK(get(dir.file("r.raw")) == as_string(v.data));
        CHECK_FALSE(dir.has_temp_files());
    }
    SUBCASE("file size limit gives kNoSpace and no temporary") {
        // In a child, so that the limit and the ignored SIGXFSZ stay there.
        const pid_t pid = ::fork();
        REQUIRE(pid >= 0);
        if (pid == 0) {
            std::signal(SIGXFSZ, SIG_IGN);
            struct rlimit lim {4096, 4096};
            ::setrlimit(RLIMIT_FSIZE, &lim);
            const std::string big(100000, 'z');
            auto st = write_file_atomic(path, big.data(), big.size());
            bool ok = st.code() == ErrorCode::kNoSpace && contains(st.message(), "file size limit") &&
                      !fs::exists(path) && !dir.has_temp_files();
            ::_exit(ok ? 0 : 1);
        }
        int status = 0;
        REQUIRE(::waitpid(pid, &status, 0) == pid);
        CHECK(WIFEXITED(status));
        CHECK(WEXITSTATUS(status) == 0);
        CHECK(dir.names().empty());
    }
    SUBCASE("a writer killed midway (SIGKILL) leaves the old file; the next open removes its temporary") {
        put(path, "old contents");
        const pid_t pid = ::fork();
        REQUIRE(pid >= 0);
        if (pid == 0) {
            AtomicFile f;
            WriteOptions force;
            force.overwrite = true;
            if (!f.open(path, force).ok() || !f.write("half of the new", 15).ok()) ::_exit(1);
            ::raise(SIGKILL);  // no destructor, no handler: as a crash or `kill -9` would
            ::_exit(2);
        }
        int status = 0;
        REQUIRE(::waitpid(pid, &status, 0) == pid);
        REQUIRE(WIFSIGNALED(status));
        CHECK(WTERMSIG(status) == SIGKILL);
        CHECK(get(path) == "old contents");
        auto names = dir.names();
        std::sort(names.begin(), names.end());
        CAPTURE(names.size());
        REQUIRE(names.size() == 2);
        CHECK(names[0].rfind(".out.bin.tmp." + std::to_string(pid) + ".", 0) == 0);  // the stray
        CHECK(names[1] == "out.bin");
        // A temporary of a live process and one of another output are left alone.
        const std::string live = ".out.bin.tmp." + std::to_string(::getppid()) + ".7";
        put(dir.file(live), "busy");
        put(dir.file(".other.bin.tmp." + std::to_string(pid) + ".0"), "not ours");
        WriteOptions force;
        force.overwrite = true;
        REQUIRE(write_file_atomic(path, "new contents", 12, force).ok());
        CHECK(get(path) == "new contents");
        names = dir.names();
        std::sort(names.begin(), names.end());
        CHECK(names == std::vector<std::string>{".other.bin.tmp." + std::to_string(pid) + ".0", live, "out.bin"});
    }
    SUBCASE("SIGINT while writing removes the temporary (the tools' handler)") {
        put(path, "old contents");
        const pid_t pid = ::fork();
        REQUIRE(pid >= 0);
        if (pid == 0) {
            wvol::io::install_signal_handlers();
            AtomicFile f;
            WriteOptions force;
            force.overwrite = true;
            if (!f.open(path, force).ok() || !f.write("half of the new", 15).ok()) ::_exit(1);
            wvol::io::register_temp_file(f.temp_path());
            ::raise(SIGINT);
            ::_exit(2);
        }
        int status = 0;
        REQUIRE(::waitpid(pid, &status, 0) == pid);
        REQUIRE(WIFSIGNALED(status));
        CHECK(WTERMSIG(status) == SIGINT);  // re-raised: the shell sees an interrupted tool
        CHECK(get(path) == "old contents");
        CHECK(dir.names() == std::vector<std::string>{"out.bin"});
    }
}

namespace {

// Reads a PNG back with libpng in its own channel layout; empty on failure.
std::vector<uint8_t> read_png(const std::string& path, png_uint_32& w, png_uint_32& h, int& channels) {
    png_image image{};
    image.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_file(&image, path.c_str())) return {};
    channels = int(PNG_IMAGE_PIXEL_CHANNELS(image.format));
    w = image.width;
    h = image.height;
    std::vector<uint8_t> pixels(PNG_IMAGE_SIZE(image));
    if (!png_image_finish_read(&image, nullptr, pixels.data(), 0, nullptr)) return {};
    return pixels;
}

}  // namespace

TEST_CASE("PNG output") {
    TempDir dir;
    for (int channels = 1; channels <= 4; ++channels) {
        CAPTURE(channels);
        const uint32_t w = 37, h = 5;  // odd sizes: rows are not padded
        std::vector<uint8_t> pixels(size_t(w) * h * size_t(channels));
        for (size_t i = 0; i < pixels.size(); ++i) pixels[i] = uint8_t(i * 7 + size_t(channels));
        const std::string path = dir.file("img" + std::to_string(channels) + ".png");
        REQUIRE(write_png(path, w, h, channels, pixels.data(), false).ok());
        CHECK(get(path).substr(1, 3) == "PNG");
        png_uint_32 rw = 0, rh = 0;
        int rc = 0;
        auto back = read_png(path, rw, rh, rc);
        CHECK(rw == w);
        CHECK(rh == h);
        CHECK(rc == channels);
        CHECK(back == pixels);
    }
    const uint8_t px[3] = {1, 2, 3};
    const std::string path = dir.file("img3.png");
    const std::string before = get(path);
    auto st = write_png(path, 1, 1, 3, px, false);
    CHECK(st.code() == ErrorCode::kIo);
    CHECK(contains(st.message(), "already exists"));
    CHECK(get(path) == before);
    REQUIRE(write_png(path, 1, 1, 3, px, true).ok());
    png_uint_32 rw = 0, rh = 0;
    int rc = 0;
    CHECK(read_png(path, rw, rh, rc) == std::vector<uint8_t>{1, 2, 3});
    CHECK(write_png(dir.file("bad.png"), 1, 1, 5, px, false).code() == ErrorCode::kInvalidArgument);
    CHECK(write_png(dir.file("bad.png"), 0, 1, 1, px, false).code() == ErrorCode::kInvalidArgument);
    CHECK(write_png(dir.file("bad.png"), 2000000, 1, 1, px, false).code() == ErrorCode::kInvalidArgument);
    CHECK(write_png(dir.file("no/such/dir.png"), 1, 1, 1, px, false).code() == ErrorCode::kIo);
    CHECK_FALSE(fs::exists(dir.file("bad.png")));
    CHECK_FALSE(dir.has_temp_files());
}

TEST_CASE("read_file") {
    TempDir dir;
    put(dir.file("f"), "hello");
    auto r = read_file(dir.file("f"));
    REQUIRE(r.ok());
    CHECK(as_string(*r) == "hello");
    CHECK(read_file(dir.file("f"), 4).status().code() == ErrorCode::kTooLarge);
    CHECK(read_file(dir.file("f"), 5).ok());
    put(dir.file("empty"), "");
    REQUIRE(read_file(dir.file("empty")).ok());
    CHECK(read_file(dir.file("empty"))->empty());
    auto missing = read_file(dir.file("missing"));
    CHECK(missing.status().code() == ErrorCode::kIo);
    CHECK(contains(missing.status().message(), "No such file"));
}

using wvol::test::data_file;

TEST_SUITE("data") {
    TEST_CASE("real data: tooth16") {
        auto path = data_file("tooth16.nhdr");
        if (!path) {
            return;
        }
        auto r = read_volume(*path, std::nullopt);
        REQUIRE(r.ok());
        CHECK(r->dims == Dims{103, 94, 161});
        CHECK(r->type == VoxelType::kU16);
        CHECK(r->spacing[0] == 1);
        // The data file is big-endian: compare with a by-hand decode.
        const std::string raw = get(*data_file("tooth16.raw"));
        REQUIRE(raw.size() == r->data.size());
        for (size_t i : {size_t(0), size_t(12345), size_t(103 * 94 * 80 + 51), raw.size() / 2 - 1}) {
            const uint16_t expect = uint16_t((uint8_t(raw[2 * i]) << 8) | uint8_t(raw[2 * i + 1]));
            uint16_t got;
            std::memcpy(&got, r->data.data() + 2 * i, 2);
            CHECK(got == expect);
        }
    }

    TEST_CASE("real data: headsq and cthead") {
        auto headsq = data_file("headsq.nrrd");
        auto cthead = data_file("cthead.nhdr");
        if (!headsq || !cthead) {
            return;
        }
        auto h = read_volume(*headsq, std::nullopt);
        REQUIRE(h.ok());
        CHECK(h->dims == Dims{64, 64, 93});
        CHECK(h->type == VoxelType::kI16);
        CHECK(h->spacing[0] == 3.2);
        CHECK(h->spacing[2] == 1.5);
        auto c = read_volume(*cthead, std::nullopt);
        REQUIRE(c.ok());
        CHECK(c->dims == Dims{256, 256, 113});
        CHECK(c->type == VoxelType::kU16);
        CHECK(c->spacing[2] == 2);
        uint16_t max = 0;
        for (size_t i = 0; i + 1 < c->data.size(); i += 2) {
            uint16_t x;
            std::memcpy(&x, c->data.data() + i, 2);
            max = std::max(max, x);
        }
        CHECK(max == 3272);
    }
}
