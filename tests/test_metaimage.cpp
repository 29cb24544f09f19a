// Tests for the MetaImage reader and writer (formats/io/src/metaimage.cpp).
#include <doctest/doctest.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "temp_dir.h"
#include "wvol/volume_io.h"

namespace fs = std::filesystem;
using wvol::Dims;
using wvol::ErrorCode;
using wvol::Status;
using wvol::VoxelType;
using namespace wvol::io;
using wvol::test::TempDir;

namespace {

std::string get(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// Deterministic noise; the bytes are compared, never interpreted.
Volume noise_volume(VoxelType type, Dims dims, uint32_t seed) {
    Volume v;
    v.type = type;
    v.dims = dims;
    v.data.resize(size_t(dims.count()) * wvol::voxel_size(type));
    uint32_t s = seed * 2654435761u + 12345u;
    for (auto& b : v.data) {
        s = s * 1103515245u + 12345u;
        b = uint8_t(s >> 24);
    }
    return v;
}

std::string bytes_of(const Volume& v) { return std::string(v.data.begin(), v.data.end()); }

// Each element's bytes reversed: the other byte order.
std::string reversed_elements(const std::string& data, size_t w) {
    std::string out = data;
    for (size_t i = 0; i + w <= out.size(); i += w) std::reverse(out.begin() + long(i), out.begin() + long(i + w));
    return out;
}

std::string zlib(const std::string& data) {
    uLongf size = compressBound(uLong(data.size()));
    std::string out(size, '\0');
    REQUIRE(compress2(reinterpret_cast<Bytef*>(out.data()), &size,
                      reinterpret_cast<const Bytef*>(data.data()), uLong(data.size()), 6) == Z_OK);
    out.resize(size);
    return out;
}

// Little-endian host data in the file's declared order.
std::string little(const std::string& native) {
    return std::endian::native == std::endian::little ? native : reversed_elements(native, 2);
}

// A minimal ITK-style header for 2x3x4 MET_SHORT, with `extra` lines before the
// ElementDataFile line.
std::string short_header(const std::string& extra, const std::string& data_file = "LOCAL") {
    return "ObjectType = Image\nNDims = 3\nDimSize = 2 3 4\nElementType = MET_SHORT\n" + extra +
           "ElementDataFile = " + data_file + "\n";
}

const VoxelType kAllTypes[] = {VoxelType::kU8, VoxelType::kI16, VoxelType::kU16, VoxelType::kF32};

// An oblique rotation (30 degrees about z, then axes permuted and one flipped), as
// ITK would place a tilted scan.
void set_oblique(Volume& v) {
    const double c = std::sqrt(3.0) / 2, s = 0.5;
    const double d[9] = {c, 0, -s,   //
                         s, 0, c,    //
                         0, -1, 0};  // row-major; columns are the index axes
    std::copy(d, d + 9, v.direction);
    v.origin[0] = -120.25;
    v.origin[1] = 33.5;
    v.origin[2] = 1e-7;
    v.spacing[0] = 0.5;
    v.spacing[1] = 3.2;
    v.spacing[2] = 1.0 / 3;
}

}  // namespace

TEST_CASE("MetaImage round trip .mha and .mhd for every type, geometry included") {
    TempDir dir;
    const Dims all_dims[] = {{3, 1, 5}, {1, 1, 1}, {7, 6, 5}};
    uint32_t seed = 0;
    for (VoxelType type : kAllTypes) {
        for (const Dims& dims : all_dims) {
            Volume v = noise_volume(type, dims, ++seed);
            set_oblique(v);
            for (const std::string ext : {".mha", ".mhd", ".MHA"}) {
                CAPTURE(int(type));
                CAPTURE(ext);
                const std::string path = dir.file("v" + std::to_string(seed) + ext);
                REQUIRE(write_volume(path, v.view()).ok());
                auto r = read_volume(path, std::nullopt);
                REQUIRE(r.ok());
                CHECK(r->type == type);
                CHECK(r->dims == dims);
                CHECK(r->data == v.data);
                for (int i = 0; i < 3; ++i) CHECK(r->spacing[i] == v.spacing[i]);
                for (int i = 0; i < 3; ++i) CHECK(r->origin[i] == v.origin[i]);
                for (int i = 0; i < 9; ++i) CHECK(r->direction[i] == v.direction[i]);
            }
        }
    }
    // .mhd wrote a .raw beside each header and nothing else.
    CHECK(fs::exists(dir.file("v1.raw")));
    CHECK(fs::file_size(dir.file("v1.raw")) == 15);
    CHECK_FALSE(dir.has_temp_files());
}

TEST_CASE("MetaImage written header") {
    TempDir dir;
    Volume v = noise_volume(VoxelType::kI16, {4, 3, 2}, 7);
    v.spacing[0] = 0.1;
    v.spacing[1] = 3.2;
    v.spacing[2] = 1.5;
    v.origin[0] = -5;
    v.origin[1] = 0.25;
    v.origin[2] = 100;
    REQUIRE(write_volume(dir.file("a.mha"), v.view()).ok());
    const std::string text = get(dir.file("a.mha"));
    const std::string expected =
        "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = " +
        std::string(std::endian::native == std::endian::big ? "True" : "False") +
        "\nCompressedData = False\nTransformMatrix = 1 0 0 0 1 0 0 0 1\n"
        "Offset = -5 0.25 100\nCenterOfRotation = 0 0 0\nAnatomicalOrientation = RAI\n"
        "ElementSpacing = 0.1 3.2 1.5\nDimSize = 4 3 2\nElementType = MET_SHORT\n"
        "ElementDataFile = LOCAL\n";
    CHECK(text == expected + bytes_of(v));

    SUBCASE("TransformMatrix lists axis 0's direction first, as ITK does") {
        // Axis 0 runs toward -y (anterior), axis 1 toward +z, axis 2 toward -x (right).
        const double d[9] = {0, 0, -1,  //
                             -1, 0, 0,  //
                             0, 1, 0};
        std::copy(d, d + 9, v.direction);
        REQUIRE(write_volume(dir.file("b.mhd"), v.view()).ok());
        const std::string h = get(dir.file("b.mhd"));
        CHECK(contains(h, "\nTransformMatrix = 0 -1 0 0 0 1 -1 0 0\n"));
        CHECK(contains(h, "\nAnatomicalOrientation = PIL\n"));
        CHECK(contains(h, "\nElementDataFile = b.raw\n"));
        CHECK(get(dir.file("b.raw")) == bytes_of(v));
    }
    SUBCASE("each element type's name") {
        const std::pair<VoxelType, const char*> names[] = {{VoxelType::kU8, "MET_UCHAR"},
                                                           {VoxelType::kI16, "MET_SHORT"},
                                                           {VoxelType::kU16, "MET_USHORT"},
                                                           {VoxelType::kF32, "MET_FLOAT"}};
        for (auto [type, name] : names) {
            Volume t = noise_volume(type, {2, 2, 2}, 3);
            const std::string path = dir.file(std::string(name) + ".mha");
            REQUIRE(write_volume(path, t.view()).ok());
            CHECK(contains(get(path), std::string("\nElementType = ") + name + "\n"));
        }
    }
}

TEST_CASE("MetaImage writer refuses existing outputs and leaves nothing half-written") {
    TempDir dir;
    Volume v = noise_volume(VoxelType::kU16, {3, 3, 3}, 2);
    const std::string mha = dir.write("old.mha", "old");
    CHECK(write_volume(mha, v.view()).code() == ErrorCode::kIo);
    CHECK(get(mha) == "old");
    REQUIRE(write_volume(mha, v.view(), WriteOptions{true}).ok());
    CHECK(read_metaimage(mha)->data == v.data);

    SUBCASE("an existing data file stops the .mhd before its header is written") {
        dir.write("d.raw", "old data");
        const Status st = write_volume(dir.file("d.mhd"), v.view());
        CHECK(st.code() == ErrorCode::kIo);
        CHECK(contains(st.message(), "data file d.raw"));
        CHECK_FALSE(fs::exists(dir.file("d.mhd")));
        CHECK(get(dir.file("d.raw")) == "old data");
    }
    SUBCASE("an existing header stops the .mhd before its data file is written") {
        dir.write("h.mhd", "old header");
        CHECK(write_volume(dir.file("h.mhd"), v.view()).code() == ErrorCode::kIo);
        CHECK(get(dir.file("h.mhd")) == "old header");
        CHECK_FALSE(fs::exists(dir.file("h.raw")));
    }
    SUBCASE("overwrite replaces both") {
        dir.write("o.mhd", "old header");
        dir.write("o.raw", "old data");
        REQUIRE(write_volume(dir.file("o.mhd"), v.view(), WriteOptions{true}).ok());
        CHECK(read_volume(dir.file("o.mhd"), std::nullopt)->data == v.data);
    }
    SUBCASE("an unwritable directory") {
        const Status st = write_volume(dir.file("missing/x.mhd"), v.view());
        CHECK(st.code() == ErrorCode::kIo);
        CHECK(contains(st.message(), "data file x.raw"));
    }
    CHECK_FALSE(dir.has_temp_files());
}

TEST_CASE("MetaImage headers as ITK and others write them") {
    TempDir dir;
    Volume v = noise_volume(VoxelType::kI16, {2, 3, 4}, 5);
    const std::string data = little(bytes_of(v));

    SUBCASE("ITK's TransformMatrix and Offset") {
        // ITK writes the direction of index axis 0, then 1, then 2.
        const std::string path = dir.write(
            "itk.mha",
            short_header("BinaryData = True\nBinaryDataByteOrderMSB = False\nCompressedData = False\n"
                         "TransformMatrix = 0 1 0 0 0 -1 1 0 0\nOffset = -10.5 20 30.25\n"
                         "CenterOfRotation = 0 0 0\nAnatomicalOrientation = PSR\n"
                         "ElementSpacing = 0.5 0.75 2\n") +
                data);
        auto r = read_metaimage(path);
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
        const double direction[9] = {0, 0, 1,  //
                                     1, 0, 0,  //
                                     0, -1, 0};
        for (int i = 0; i < 9; ++i) CHECK(r->direction[i] == direction[i]);
        CHECK(r->origin[0] == -10.5);
        CHECK(r->origin[1] == 20);
        CHECK(r->origin[2] == 30.25);
        CHECK(r->spacing[0] == 0.5);
        CHECK(r->spacing[1] == 0.75);
        CHECK(r->spacing[2] == 2);
    }
    SUBCASE("synonyms, loose spacing around '=', CRLF, unknown keys") {
        const std::string path = dir.write(
            "syn.mha",
            "ObjectType=Image\r\n  NDims   =   3\r\nComment = made by hand\r\n\r\nDimSize= 2 3 4\r\n"
            "ElementType =MET_SHORT\r\nElementByteOrderMSB = True\r\nPosition = 1 2 3\r\n"
            "Orientation = 1 0 0 0 1 0 0 0 1\r\nElementSize = 4 5 6\r\nModality = MET_MOD_CT\r\n"
            "ElementDataFile = LOCAL\r\n" +
                reversed_elements(bytes_of(v), 2));
        auto r = read_metaimage(path);
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
        CHECK(r->origin[2] == 3);
        CHECK(r->spacing[1] == 5);  // ElementSize stands in for the missing ElementSpacing
    }
    SUBCASE("ElementSpacing wins over ElementSize") {
        const std::string path = dir.write(
            "both.mha", short_header("ElementSize = 4 5 6\nElementSpacing = 1 2 3\n") + data);
        auto r = read_metaimage(path);
        REQUIRE(r.ok());
        CHECK(r->spacing[0] == 1);
        CHECK(r->spacing[2] == 3);
    }
    SUBCASE("a negative spacing reverses its axis' direction") {
        const std::string path = dir.write(
            "neg.mha", short_header("ElementSpacing = 1 -2 3\nRotation = 1 0 0 0 1 0 0 0 1\n") + data);
        auto r = read_metaimage(path);
        REQUIRE(r.ok());
        CHECK(r->spacing[1] == 2);
        CHECK(r->direction[3 * 1 + 1] == -1);
        CHECK(r->direction[0] == 1);
    }
    SUBCASE("zlib data inline, with and without CompressedDataSize") {
        const std::string z = zlib(data);
        for (const std::string& size_line : {"CompressedDataSize = " + std::to_string(z.size()) + "\n",
                                            std::string()}) {
            CAPTURE(size_line);
            const std::string path =
                dir.write("z.mha", short_header("CompressedData = True\n" + size_line) + z);
            auto r = read_metaimage(path);
            REQUIRE(r.ok());
            CHECK(r->data == v.data);
        }
        // CompressedDataSize bounds the stream: what follows it is not read.
        const std::string path = dir.write(
            "zt.mha",
            short_header("CompressedData = True\nCompressedDataSize = " + std::to_string(z.size()) + "\n") +
                z + "trailing bytes");
        CHECK(read_metaimage(path).ok());
    }
    SUBCASE(".mhd with a .zraw data file, big-endian") {
        dir.write("c.zraw", zlib(reversed_elements(data, 2)));
        const std::string path = dir.write(
            "c.mhd", short_header("BinaryDataByteOrderMSB = True\nCompressedData = True\n", "c.zraw"));
        auto r = read_metaimage(path);
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
    }
    SUBCASE("HeaderSize skips the start of the data file; -1 takes the last bytes") {
        dir.write("skip.raw", "0123456789" + data);
        auto r = read_metaimage(dir.write("skip.mhd", short_header("HeaderSize = 10\n", "skip.raw")));
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
        r = read_metaimage(dir.write("last.mhd", short_header("HeaderSize = -1\n", "skip.raw")));
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
        // For LOCAL data MetaIO counts it from the start of the .mha itself.
        const std::string head = short_header("HeaderSize = 200\n");
        r = read_metaimage(dir.write("local.mha", head + std::string(200 - head.size(), 'x') + data));
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
    }
    SUBCASE("extra bytes after the data of a .raw are ignored, as MetaIO does") {
        dir.write("long.raw", data + "extra");
        auto r = read_metaimage(dir.write("long.mhd", short_header("", "long.raw")));
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
    }
    SUBCASE("the data file is found beside the header, not in the working directory") {
        fs::create_directories(dir.path / "sub");
        dir.write("sub/d.raw", data);
        auto r = read_volume(dir.write("sub/d.mhd", short_header("", "d.raw")), std::nullopt);
        REQUIRE(r.ok());
        CHECK(r->data == v.data);
    }
    SUBCASE("every element type") {
        const std::pair<VoxelType, const char*> names[] = {{VoxelType::kU8, "MET_UCHAR"},
                                                           {VoxelType::kU16, "MET_USHORT"},
                                                           {VoxelType::kF32, "MET_FLOAT"}};
        for (auto [type, name] : names) {
            Volume t = noise_volume(type, {2, 3, 4}, 9);
            std::string native = bytes_of(t);
            if (std::endian::native == std::endian::little) native = reversed_elements(native, wvol::voxel_size(type));
            const std::string path = dir.write(
                std::string(name) + ".mha",
                "NDims = 3\nDimSize = 2 3 4\nElementType = " + std::string(name) +
                    "\nBinaryDataByteOrderMSB = True\nElementDataFile = LOCAL\n" + native);
            auto r = read_metaimage(path);
            REQUIRE(r.ok());
            CHECK(r->type == type);
            CHECK(r->data == t.data);
        }
    }
}

TEST_CASE("MetaImage must-fail inputs") {
    TempDir dir;
    Volume v = noise_volume(VoxelType::kI16, {2, 3, 4}, 5);
    const std::string data = little(bytes_of(v));
    const std::string z = zlib(data);
    struct Case {
        const char* name;
        std::string content;
        ErrorCode code;
        const char* message;  // a part of the expected message
    };
    const std::vector<Case> cases = {
        {"empty file", "", ErrorCode::kTruncated, "file is empty"},
        {"binary junk", std::string("\x89PNG\r\n\x1a\n\0\0\0", 11), ErrorCode::kBadMagic,
         "not a MetaImage file"},
        {"a line without '='", "NDims = 3\nDimSize 2 3 4\nElementDataFile = LOCAL\n", ErrorCode::kCorrupt,
         "line 2 is not \"Key = Value\""},
        {"no ElementDataFile", "NDims = 3\nDimSize = 2 3 4\nElementType = MET_SHORT\n", ErrorCode::kCorrupt,
         "no ElementDataFile"},
        {"truncated data", short_header("") + data.substr(0, 10), ErrorCode::kTruncated,
         "data after the header has 10 bytes, DimSize and ElementType need 48"},
        {"no data", short_header(""), ErrorCode::kTruncated, "has 0 bytes"},
        {"missing NDims", "DimSize = 2 3 4\nElementType = MET_SHORT\nElementDataFile = LOCAL\n" + data,
         ErrorCode::kCorrupt, "missing MetaImage field NDims"},
        {"missing DimSize", "NDims = 3\nElementType = MET_SHORT\nElementDataFile = LOCAL\n" + data,
         ErrorCode::kCorrupt, "missing MetaImage field DimSize"},
        {"missing ElementType", "NDims = 3\nDimSize = 2 3 4\nElementDataFile = LOCAL\n" + data,
         ErrorCode::kCorrupt, "missing MetaImage field ElementType"},
        {"NDims 2", "NDims = 2\nDimSize = 2 3\nElementType = MET_SHORT\nElementDataFile = LOCAL\n" + data,
         ErrorCode::kUnsupported, "NDims 2 is not supported (only 3)"},
        {"NDims text", "NDims = three\nElementDataFile = LOCAL\n", ErrorCode::kCorrupt, "bad NDims \"three\""},
        {"DimSize with 2 values",
         "NDims = 3\nDimSize = 2 3\nElementType = MET_SHORT\nElementDataFile = LOCAL\n" + data,
         ErrorCode::kCorrupt, "DimSize has 2 values"},
        {"DimSize 0", "NDims = 3\nDimSize = 2 0 4\nElementType = MET_SHORT\nElementDataFile = LOCAL\n",
         ErrorCode::kCorrupt, "DimSize 0 on axis 1"},
        {"negative DimSize", "NDims = 3\nDimSize = 2 -3 4\nElementType = MET_SHORT\nElementDataFile = LOCAL\n",
         ErrorCode::kCorrupt, "bad DimSize value \"-3\""},
        {"absurd dims",
         "NDims = 3\nDimSize = 100000 100000 100000\nElementType = MET_SHORT\nElementDataFile = LOCAL\n",
         ErrorCode::kTooLarge, "more than the limit"},
        {"dims above 2^32",
         "NDims = 3\nDimSize = 4294967296 1 1\nElementType = MET_SHORT\nElementDataFile = LOCAL\n",
         ErrorCode::kTooLarge, "exceeds 4294967295"},
        {"dims above 2^64",
         "NDims = 3\nDimSize = 99999999999999999999999 1 1\nElementType = MET_SHORT\nElementDataFile = LOCAL\n",
         ErrorCode::kTooLarge, "is too large"},
        {"MET_INT", "NDims = 3\nDimSize = 2 3 4\nElementType = MET_INT\nElementDataFile = LOCAL\n" + data,
         ErrorCode::kUnsupported,
         "ElementType MET_INT is not supported (use MET_UCHAR, MET_SHORT, MET_USHORT or MET_FLOAT)"},
        {"MET_DOUBLE", "NDims = 3\nDimSize = 2 3 4\nElementType = MET_DOUBLE\nElementDataFile = LOCAL\n",
         ErrorCode::kUnsupported, "ElementType MET_DOUBLE is not supported"},
        {"unknown ElementType", "NDims = 3\nDimSize = 2 3 4\nElementType = short\nElementDataFile = LOCAL\n",
         ErrorCode::kCorrupt, "unknown ElementType \"short\""},
        {"three channels", short_header("ElementNumberOfChannels = 3\n") + data, ErrorCode::kUnsupported,
         "ElementNumberOfChannels 3 is not supported (only 1)"},
        {"zero channels", short_header("ElementNumberOfChannels = 0\n") + data, ErrorCode::kCorrupt,
         "bad ElementNumberOfChannels"},
        {"ASCII voxels", short_header("BinaryData = False\n") + "1 2 3", ErrorCode::kUnsupported,
         "BinaryData False"},
        {"not an image",
         "ObjectType = Tube\nNDims = 3\nDimSize = 2 3 4\nElementType = MET_SHORT\nElementDataFile = LOCAL\n" + data, ErrorCode::kUnsupported,
         "ObjectType \"Tube\" is not supported (only Image)"},
        {"bad boolean", short_header("BinaryDataByteOrderMSB = maybe\n") + data, ErrorCode::kCorrupt,
         "BinaryDataByteOrderMSB \"maybe\" is not True or False"},
        {"LIST", short_header("", "LIST\na.raw\nb.raw"), ErrorCode::kUnsupported, "ElementDataFile LIST"},
        {"file pattern", short_header("", "slice%03d.raw 1 4 1"), ErrorCode::kUnsupported,
         "ElementDataFile pattern \"slice%03d.raw 1 4 1\""},
        {"empty ElementDataFile", short_header("", ""), ErrorCode::kCorrupt, "empty ElementDataFile"},
        {"missing data file", short_header("", "missing.raw"), ErrorCode::kIo, "data file missing.raw"},
        {"TransformMatrix with 8 values", short_header("TransformMatrix = 1 0 0 0 1 0 0 0\n") + data,
         ErrorCode::kCorrupt, "TransformMatrix has 8 values, needs 9"},
        {"Rotation not unit", short_header("Rotation = 2 0 0 0 1 0 0 0 1\n") + data, ErrorCode::kCorrupt,
         "Rotation direction of axis 0 is not a unit vector"},
        {"degenerate TransformMatrix", short_header("TransformMatrix = 1 0 0 1 0 0 0 0 1\n") + data,
         ErrorCode::kCorrupt, "TransformMatrix is degenerate"},
        {"NaN in TransformMatrix", short_header("TransformMatrix = nan 0 0 0 1 0 0 0 1\n") + data,
         ErrorCode::kCorrupt, "TransformMatrix value \"nan\" is not a finite number"},
        {"zero spacing", short_header("ElementSpacing = 1 0 1\n") + data, ErrorCode::kCorrupt,
         "ElementSpacing must be nonzero"},
        {"spacing text", short_header("ElementSpacing = 1 x 1\n") + data, ErrorCode::kCorrupt,
         "ElementSpacing value \"x\" is not a finite number"},
        {"infinite Offset", short_header("Offset = 0 inf 0\n") + data, ErrorCode::kCorrupt,
         "Offset value \"inf\""},
        {"Offset with 2 values", short_header("Origin = 1 2\n") + data, ErrorCode::kCorrupt,
         "Origin has 2 values, needs 3"},
        {"Offset and Position", short_header("Offset = 0 0 0\nPosition = 0 0 0\n") + data,
         ErrorCode::kCorrupt, "Position is given twice (also as Offset)"},
        {"DimSize twice", short_header("DimSize = 2 3 4\n") + data, ErrorCode::kCorrupt,
         "DimSize is given twice"},
        {"HeaderSize -2", short_header("HeaderSize = -2\n") + data, ErrorCode::kCorrupt, "bad HeaderSize"},
        {"HeaderSize inside the header", short_header("HeaderSize = 5\n") + data, ErrorCode::kCorrupt,
         "HeaderSize 5 points inside the header"},
        {"HeaderSize past the data", short_header("HeaderSize = 1000\n") + data, ErrorCode::kTruncated,
         "(after HeaderSize)"},
        {"HeaderSize -1 with compression", short_header("CompressedData = True\nHeaderSize = -1\n") + z,
         ErrorCode::kUnsupported, "HeaderSize -1"},
        {"bad zlib data", short_header("CompressedData = True\n") + "this is not zlib data at all",
         ErrorCode::kCorrupt, "compressed data after the header is not valid zlib data"},
        {"truncated zlib data", short_header("CompressedData = True\n") + z.substr(0, z.size() / 2),
         ErrorCode::kTruncated, "compressed data after the header ends after"},
        {"zlib data without its trailer", short_header("CompressedData = True\n") + z.substr(0, z.size() - 2),
         ErrorCode::kTruncated, "ends before its zlib trailer"},
        {"zlib data too short", short_header("CompressedData = True\n") + zlib(data.substr(0, 40)),
         ErrorCode::kTruncated, "decompresses to 40 bytes, DimSize and ElementType need 48"},
        {"zlib data too long", short_header("CompressedData = True\n") + zlib(data + "more"),
         ErrorCode::kCorrupt, "decompresses to more than the 48 bytes"},
        {"CompressedDataSize past the end",
         short_header("CompressedData = True\nCompressedDataSize = 100000\n") + z, ErrorCode::kTruncated,
         "CompressedDataSize is 100000"},
        {"CompressedDataSize text", short_header("CompressedData = True\nCompressedDataSize = big\n") + z,
         ErrorCode::kCorrupt, "bad CompressedDataSize \"big\""},
        {"a header line over 64 KiB", short_header("Comment = " + std::string(70000, 'x') + "\n") + data,
         ErrorCode::kCorrupt, "line 5 is longer than 65536 bytes"},
    };
    SUBCASE("each bad header or data") {
        for (const Case& c : cases) {
            CAPTURE(c.name);
            const std::string path = dir.write("bad.mha", c.content);
            auto r = read_metaimage(path);
            REQUIRE_FALSE(r.ok());
            CHECK(r.status().code() == c.code);
            CHECK_MESSAGE(contains(r.status().message(), c.message), r.status().message());
        }
    }

    SUBCASE("a header that never ends") {
        std::string endless;
        while (endless.size() <= (size_t(1) << 20)) endless += "Comment = filler\n";
        auto r = read_metaimage(dir.write("endless.mha", endless));
        CHECK(r.status().code() == ErrorCode::kTooLarge);
        CHECK(contains(r.status().message(), "header is longer than"));
    }
    SUBCASE("the caller's voxel limit") {
        ReadLimits limits;
        limits.max_voxels = 23;
        auto r = read_metaimage(dir.write("lim.mha", short_header("") + data), limits);
        CHECK(r.status().code() == ErrorCode::kTooLarge);
        CHECK(contains(r.status().message(), "more than the limit of 23"));
    }
    SUBCASE("a short data file is named") {
        dir.write("short.raw", data.substr(0, 7));
        auto r = read_metaimage(dir.write("short.mhd", short_header("", "short.raw")));
        CHECK(r.status().code() == ErrorCode::kTruncated);
        CHECK(contains(r.status().message(), "data file short.raw has 7 bytes"));
    }
    SUBCASE("bad compressed data in a data file are named") {
        dir.write("bad.zraw", "not zlib");
        auto r = read_metaimage(dir.write("z.mhd", short_header("CompressedData = True\n", "bad.zraw")));
        CHECK(r.status().code() == ErrorCode::kCorrupt);
        CHECK(contains(r.status().message(), "compressed data file bad.zraw is not valid zlib data"));
    }
    SUBCASE("a directory as data file") {
        fs::create_directories(dir.path / "d.raw");
        auto r = read_metaimage(dir.write("dir.mhd", short_header("", "d.raw")));
        CHECK(r.status().code() == ErrorCode::kIo);
        CHECK(contains(r.status().message(), "data file d.raw"));
    }
    SUBCASE("a missing header") {
        auto r = read_metaimage(dir.file("nothing.mha"));
        CHECK(r.status().code() == ErrorCode::kIo);
    }
}
