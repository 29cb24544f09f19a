// Tests for the NIfTI reader and writer (formats/io/src/nifti.cpp). Input files are built
// here field by field at their offsets in the NIfTI-1 and NIfTI-2 layouts, independently
// of niftiio.
#include <doctest/doctest.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "data_files.h"
#include "temp_dir.h"
#include "nifti_util.h"
#include "volume_io_util.h"
#include "wvol/volume_io.h"

using wvol::Dims;
using wvol::ErrorCode;
using wvol::VoxelType;
using wvol::test::TempDir;
using namespace wvol::io;
using namespace wvol::test::nifti;

namespace {

template <class T>
std::vector<T> values_of(const Volume& v) {
    std::vector<T> out(v.data.size() / sizeof(T));
    std::memcpy(out.data(), v.data.data(), v.data.size());
    return out;
}

// gzip members, as .nii.gz files hold them.
std::string gzip(const std::string& data) { return wvol::test::io_util::compress(data, 31); }

std::string gunzip(const std::string& data) {
    z_stream zs{};
    REQUIRE(inflateInit2(&zs, 31) == Z_OK);
    std::string out;
    char buf[1 << 16];
    zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
    zs.avail_in = uInt(data.size());
    int rc;
    do {
        zs.next_out = reinterpret_cast<Bytef*>(buf);
        zs.avail_out = sizeof buf;
        rc = inflate(&zs, Z_NO_FLUSH);
        REQUIRE((rc == Z_OK || rc == Z_STREAM_END));
        out.append(buf, sizeof buf - zs.avail_out);
    } while (rc != Z_STREAM_END);
    inflateEnd(&zs);
    return out;
}

std::string get(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

template <class T>
T field(const std::string& bytes, size_t offset) {
    T v;
    std::memcpy(&v, bytes.data() + offset, sizeof v);
    return v;
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

std::vector<int16_t> ramp16(size_t n, int start = -5) {
    std::vector<int16_t> v(n);
    for (size_t i = 0; i < n; ++i) v[i] = int16_t(start + int(i) * 7);
    return v;
}

// Reads `bytes` written to a .nii (or .nii.gz when gzip) in `dir`.
wvol::Result<Volume> read_bytes(const TempDir& dir, const std::string& bytes, bool gz = false,
                                const ReadLimits& limits = {}) {
    const std::string path = dir.write(gz ? "in.nii.gz" : "in.nii", gz ? gzip(bytes) : bytes);
    return read_nifti(path, limits);
}

void check_fails(const TempDir& dir, const std::string& bytes, ErrorCode code,
                 const std::string& message, bool gz = false) {
    auto r = read_bytes(dir, bytes, gz);
    REQUIRE_FALSE(r.ok());
    CHECK(r.status().code() == code);
    CHECK_MESSAGE(contains(r.status().message(), message), r.status().message());
}

const VoxelType kAllTypes[] = {VoxelType::kU8, VoxelType::kI16, VoxelType::kU16, VoxelType::kF32};

Volume oblique_volume(VoxelType type, Dims dims, uint32_t seed) {
    Volume v;
    v.type = type;
    v.dims = dims;
    v.data.resize(size_t(dims.count()) * wvol::voxel_size(type));
    uint32_t s = seed * 2654435761u + 1;
    for (auto& b : v.data) {
        s = s * 1103515245u + 12345u;
        b = uint8_t(s >> 24);
    }
    if (type == VoxelType::kF32) {
        // Random bytes make NaNs with payloads; keep the floats ordinary.
        for (size_t i = 0; i < dims.count(); ++i) {
            const float f = float(i) * 0.25f - 3;
            std::memcpy(&v.data[4 * i], &f, 4);
        }
    }
    // A rotation of 30 degrees about z then a flip of the third axis (left-handed).
    const double c = std::cos(M_PI / 6), sn = std::sin(M_PI / 6);
    const double d[9] = {c, -sn, 0, sn, c, 0, 0, 0, -1};
    std::copy(d, d + 9, v.direction);
    v.spacing[0] = 0.5;
    v.spacing[1] = 0.75;
    v.spacing[2] = 2.5;
    v.origin[0] = -120.25;
    v.origin[1] = 33.5;
    v.origin[2] = 7;
    return v;
}

void check_geometry_near(const Volume& got, const Volume& want, double tol) {
    for (int i = 0; i < 3; ++i) {
        CHECK(got.spacing[i] == doctest::Approx(want.spacing[i]).epsilon(tol));
        CHECK(got.origin[i] == doctest::Approx(want.origin[i]).epsilon(tol));
    }
    for (int i = 0; i < 9; ++i) CHECK(std::fabs(got.direction[i] - want.direction[i]) < tol);
}

}  // namespace

TEST_CASE("NIfTI round trip .nii and .nii.gz for every type, geometry included") {
    TempDir dir;
    uint32_t seed = 0;
    for (VoxelType type : kAllTypes) {
        for (const Dims dims : {Dims{3, 1, 5}, Dims{1, 1, 1}, Dims{7, 6, 5}}) {
            const Volume v = oblique_volume(type, dims, ++seed);
            for (const std::string ext : {".nii", ".nii.gz"}) {
                CAPTURE(int(type));
                CAPTURE(ext);
                const std::string path = dir.file("v" + std::to_string(seed) + ext);
                REQUIRE(write_volume(path, v.view()).ok());
                auto r = read_volume(path, std::nullopt);
                REQUIRE_MESSAGE(r.ok(), r.status().message());
                CHECK(r->type == type);
                CHECK(r->dims == dims);
                CHECK(r->data == v.data);
                // The sform is float32 in NIfTI-1.
                check_geometry_near(*r, v, 1e-6);
            }
        }
    }
    CHECK_FALSE(dir.has_temp_files());
}

TEST_CASE("NIfTI writer: header fields, gzip of the same bytes, no overwrite") {
    TempDir dir;
    const Volume v = oblique_volume(VoxelType::kI16, Dims{4, 3, 2}, 7);
    const std::string nii = dir.file("a.nii"), gz = dir.file("a.nii.gz");
    REQUIRE(write_volume(nii, v.view()).ok());
    REQUIRE(write_volume(gz, v.view()).ok());
    const std::string bytes = get(nii);
    REQUIRE(bytes.size() == 352 + v.data.size());
    CHECK(gunzip(get(gz)) == bytes);
    CHECK(field<int32_t>(bytes, 0) == 348);
    CHECK(std::memcmp(bytes.data() + 344, "n+1\0", 4) == 0);
    CHECK(field<int16_t>(bytes, 40) == 3);
    CHECK(field<int16_t>(bytes, 42) == 4);
    CHECK(field<int16_t>(bytes, 44) == 3);
    CHECK(field<int16_t>(bytes, 46) == 2);
    CHECK(field<int16_t>(bytes, 70) == 4);   // int16
    CHECK(field<int16_t>(bytes, 72) == 16);  // bitpix
    CHECK(field<float>(bytes, 108) == 352);
    CHECK(field<float>(bytes, 112) == 0);  // scl_slope unset
    CHECK(field<uint8_t>(bytes, 123) == 2);  // mm
    CHECK(field<int16_t>(bytes, 252) == 1);  // qform: scanner
    CHECK(field<int16_t>(bytes, 254) == 1);  // sform: scanner
    CHECK(field<float>(bytes, 76) == -1);    // qfac of a left-handed frame
    // sform row r = RAS: LPS rows 0 and 1 negated.
    for (int r = 0; r < 3; ++r) {
        const double flip = r < 2 ? -1 : 1;
        for (int c = 0; c < 3; ++c) {
            CHECK(field<float>(bytes, 280 + 16 * r + 4 * c) ==
                  doctest::Approx(flip * v.direction[3 * r + c] * v.spacing[c]));
        }
        CHECK(field<float>(bytes, 280 + 16 * r + 12) == doctest::Approx(flip * v.origin[r]));
    }
    CHECK(bytes.substr(352) == std::string(v.data.begin(), v.data.end()));

    // The qform alone gives the same geometry (the axes are orthogonal).
    std::string qonly = bytes;
    qonly[254] = 0;
    qonly[255] = 0;
    auto q = read_bytes(dir, qonly);
    REQUIRE(q.ok());
    check_geometry_near(*q, v, 1e-6);

    auto again = write_volume(nii, v.view());
    CHECK(again.code() == ErrorCode::kIo);
    WriteOptions overwrite;
    overwrite.overwrite = true;
    CHECK(write_volume(nii, v.view(), overwrite).ok());
    CHECK(write_volume(gz, v.view(), overwrite).ok());

    Volume wide = v;
    wide.dims = Dims{40000, 1, 1};
    wide.data.assign(40000 * 2, 0);
    auto st = write_volume(dir.file("wide.nii"), wide.view());
    CHECK(st.code() == ErrorCode::kUnsupported);
    CHECK(contains(st.message(), "32767"));
    CHECK_FALSE(std::filesystem::exists(dir.file("wide.nii")));
    Volume far = v;
    far.origin[1] = 1e39;
    st = write_volume(dir.file("far.nii"), far.view());
    CHECK(st.code() == ErrorCode::kUnsupported);
    CHECK(contains(st.message(), "geometry value 1e+39 is beyond the float32 range"));
    CHECK_FALSE(std::filesystem::exists(dir.file("far.nii")));
    CHECK_FALSE(dir.has_temp_files());
}

TEST_CASE("NIfTI-2, big-endian, gzip, 2D and 4D-with-one-volume inputs") {
    TempDir dir;
    const auto values = ramp16(24);
    for (int version : {1, 2}) {
        for (bool big : {false, true}) {
            for (bool gz : {false, true}) {
                CAPTURE(version);
                CAPTURE(big);
                CAPTURE(gz);
                Fields f;
                f.version = version;
                f.big_endian = big;
                f.pixdim[1] = 0.5;
                f.pixdim[2] = 2;
                f.pixdim[3] = 3;
                auto r = read_bytes(dir, nifti_file(f, bytes_of(values, big)), gz);
                REQUIRE_MESSAGE(r.ok(), r.status().message());
                CHECK(r->type == VoxelType::kI16);
                CHECK(r->dims == Dims{2, 3, 4});
                CHECK(values_of<int16_t>(*r) == values);
                CHECK(r->spacing[0] == 0.5);
                CHECK(r->spacing[1] == 2);
                CHECK(r->spacing[2] == 3);
            }
        }
    }
    Fields f4;
    f4.dim[0] = 4;
    auto r4 = read_bytes(dir, nifti_file(f4, bytes_of(values)));
    REQUIRE(r4.ok());
    CHECK(r4->dims == Dims{2, 3, 4});

    Fields f2;
    f2.dim[0] = 2;
    f2.dim[3] = 0;  // past dim[0]: ignored
    auto r2 = read_bytes(dir, nifti_file(f2, bytes_of(ramp16(6))));
    REQUIRE(r2.ok());
    CHECK(r2->dims == Dims{2, 3, 1});

    // vox_offset beyond the extender (extensions skipped), and vox_offset 0 (read as 352).
    Fields fe;
    fe.vox_offset = 480;
    for (bool gz : {false, true}) {
        auto re = read_bytes(dir, nifti_file(fe, bytes_of(values)), gz);
        REQUIRE(re.ok());
        CHECK(values_of<int16_t>(*re) == values);
    }
    std::string zero = nifti_file(Fields{}, bytes_of(values));
    std::memset(&zero[108], 0, 4);
    auto rz = read_bytes(dir, zero);
    REQUIRE(rz.ok());
    CHECK(values_of<int16_t>(*rz) == values);

    // Two gzip members are one stream; an uncompressed .nii.gz reads too.
    const std::string file = nifti_file(Fields{}, bytes_of(values));
    const std::string two = gzip(file.substr(0, 200)) + gzip(file.substr(200));
    auto rm = read_nifti(dir.write("two.nii.gz", two));
    REQUIRE_MESSAGE(rm.ok(), rm.status().message());
    CHECK(values_of<int16_t>(*rm) == values);
    auto ru = read_nifti(dir.write("plain.nii.gz", file));
    REQUIRE(ru.ok());
}

TEST_CASE("NIfTI geometry: sform over qform over pixdim, RAS to LPS, units") {
    TempDir dir;
    const std::string data = bytes_of(ramp16(24));
    Fields f;
    f.pixdim[1] = 2;
    f.pixdim[2] = 3;
    f.pixdim[3] = 4;

    SUBCASE("pixdim only: origin 0, identity") {
        auto r = read_bytes(dir, nifti_file(f, data));
        REQUIRE(r.ok());
        const double id[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
        for (int i = 0; i < 9; ++i) CHECK(r->direction[i] == id[i]);
        for (int i = 0; i < 3; ++i) CHECK(r->origin[i] == 0);
        CHECK(r->spacing[0] == 2);
        CHECK(r->spacing[2] == 4);
    }
    SUBCASE("qform: 90 degrees about z, qfac -1") {
        f.qform_code = 1;
        f.quatern[2] = std::sqrt(0.5);  // d; b = c = 0
        f.qoffset[0] = 10;
        f.qoffset[1] = -20;
        f.qoffset[2] = 30;
        f.pixdim[0] = -1;
        f.sform_code = 0;
        f.srow[0][0] = 99;  // ignored: sform_code 0
        auto r = read_bytes(dir, nifti_file(f, data));
        REQUIRE(r.ok());
        // RAS rotation [[0,-1,0],[1,0,0],[0,0,1]], third column negated by qfac; LPS
        // negates rows 0 and 1.
        const double want[9] = {0, 1, 0, -1, 0, 0, 0, 0, -1};
        for (int i = 0; i < 9; ++i) CHECK(r->direction[i] == doctest::Approx(want[i]).epsilon(1e-6));
        CHECK(r->origin[0] == -10);
        CHECK(r->origin[1] == 20);
        CHECK(r->origin[2] == 30);
        CHECK(r->spacing[0] == doctest::Approx(2));
        CHECK(r->spacing[1] == doctest::Approx(3));
        CHECK(r->spacing[2] == doctest::Approx(4));
    }
    SUBCASE("sform wins over the qform; units in metres become mm") {
        f.version = 2;
        f.qform_code = 1;
        f.quatern[2] = std::sqrt(0.5);
        f.sform_code = 2;
        f.srow[0][0] = -0.002;  // RAS x flipped: LPS +x
        f.srow[1][2] = 0.003;   // index axis 2 along RAS +y: LPS -y
        f.srow[2][1] = 0.004;
        f.srow[0][3] = 0.1;
        f.srow[1][3] = 0.2;
        f.srow[2][3] = 0.3;
        f.xyzt_units = 1 | 8;  // metres, seconds
        auto r = read_bytes(dir, nifti_file(f, data));
        REQUIRE(r.ok());
        const double want[9] = {1, 0, 0, 0, 0, -1, 0, 1, 0};
        for (int i = 0; i < 9; ++i) CHECK(r->direction[i] == doctest::Approx(want[i]));
        CHECK(r->spacing[0] == doctest::Approx(2));
        CHECK(r->spacing[1] == doctest::Approx(4));
        CHECK(r->spacing[2] == doctest::Approx(3));
        CHECK(r->origin[0] == doctest::Approx(-100));
        CHECK(r->origin[1] == doctest::Approx(-200));
        CHECK(r->origin[2] == doctest::Approx(300));
    }
    SUBCASE("microns") {
        f.xyzt_units = 3;
        auto r = read_bytes(dir, nifti_file(f, data));
        REQUIRE(r.ok());
        CHECK(r->spacing[0] == doctest::Approx(0.002));
    }
}

TEST_CASE("NIfTI stored types and scl_slope become the narrowest exact type") {
    TempDir dir;
    Fields f;
    f.dim[1] = 4;
    f.dim[2] = 1;
    f.dim[3] = 1;
    auto read = [&](int16_t datatype, const std::string& data, double slope = 0, double inter = 0) {
        Fields g = f;
        g.datatype = datatype;
        g.scl_slope = slope;
        g.scl_inter = inter;
        auto r = read_bytes(dir, nifti_file(g, data));
        REQUIRE_MESSAGE(r.ok(), r.status().message());
        return std::move(r).value();
    };

    auto u8 = read(2, bytes_of(std::vector<uint8_t>{0, 1, 200, 255}));
    CHECK(u8.type == VoxelType::kU8);
    auto i8 = read(256, bytes_of(std::vector<int8_t>{-128, -1, 0, 127}));
    CHECK(i8.type == VoxelType::kI16);
    CHECK(values_of<int16_t>(i8) == std::vector<int16_t>{-128, -1, 0, 127});
    auto i32 = read(8, bytes_of(std::vector<int32_t>{-1024, 0, 3071, 32767}));
    CHECK(i32.type == VoxelType::kI16);
    CHECK(values_of<int16_t>(i32) == std::vector<int16_t>{-1024, 0, 3071, 32767});
    auto u32 = read(768, bytes_of(std::vector<uint32_t>{0, 1, 40000, 65535}));
    CHECK(u32.type == VoxelType::kU16);
    CHECK(values_of<uint16_t>(u32) == std::vector<uint16_t>{0, 1, 40000, 65535});
    auto big32 = read(8, bytes_of(std::vector<int32_t>{-70000, 0, 1, 16777216}));
    CHECK(big32.type == VoxelType::kF32);
    CHECK(values_of<float>(big32) == std::vector<float>{-70000, 0, 1, 16777216});
    auto i64 = read(1024, bytes_of(std::vector<int64_t>{-5, 0, 5, 32767}));
    CHECK(i64.type == VoxelType::kI16);
    auto u64 = read(1280, bytes_of(std::vector<uint64_t>{0, 1, uint64_t(1) << 40, 7}));
    CHECK(u64.type == VoxelType::kF32);
    CHECK(values_of<float>(u64)[2] == 1099511627776.0f);
    auto f64 = read(64, bytes_of(std::vector<double>{0.1, -2, 1e10, 3}));
    CHECK(f64.type == VoxelType::kF32);
    CHECK(values_of<float>(f64) == std::vector<float>{0.1f, -2, 1e10f, 3});
    const float nan = std::numeric_limits<float>::quiet_NaN();
    auto f32 = read(16, bytes_of(std::vector<float>{nan, 1.5f, -0.0f, 2}));
    CHECK(f32.type == VoxelType::kF32);
    CHECK(std::isnan(values_of<float>(f32)[0]));

    // Integral scaled values keep an integer type; the stored one when it fits.
    auto hu = read(4, bytes_of(std::vector<int16_t>{0, 2, 4, 6000}), 0.5, -1024);
    CHECK(hu.type == VoxelType::kI16);
    CHECK(values_of<int16_t>(hu) == std::vector<int16_t>{-1024, -1023, -1022, 1976});
    auto u8x2 = read(2, bytes_of(std::vector<uint8_t>{0, 1, 2, 255}), 2, 0);
    CHECK(u8x2.type == VoxelType::kI16);
    CHECK(values_of<int16_t>(u8x2) == std::vector<int16_t>{0, 2, 4, 510});
    auto u8keep = read(2, bytes_of(std::vector<uint8_t>{0, 1, 2, 100}), 2, 10);
    CHECK(u8keep.type == VoxelType::kU8);
    CHECK(values_of<uint8_t>(u8keep) == std::vector<uint8_t>{10, 12, 14, 210});
    auto frac = read(4, bytes_of(std::vector<int16_t>{0, 1, 2, 3}), 0.25, 0);
    CHECK(frac.type == VoxelType::kF32);
    CHECK(values_of<float>(frac) == std::vector<float>{0, 0.25f, 0.5f, 0.75f});
    auto fscaled = read(16, bytes_of(std::vector<float>{nan, 1, 2, 3}), 2, 1);
    CHECK(std::isnan(values_of<float>(fscaled)[0]));
    CHECK(values_of<float>(fscaled)[3] == 7);
    // Slope 1 inter 0, and a NaN slope, mean "unscaled".
    auto one = read(512, bytes_of(std::vector<uint16_t>{0, 1, 2, 65535}), 1, 0);
    CHECK(one.type == VoxelType::kU16);
    auto nan_slope = read(2, bytes_of(std::vector<uint8_t>{0, 1, 2, 3}), double(nan), 5);
    CHECK(nan_slope.type == VoxelType::kU8);
    CHECK(values_of<uint8_t>(nan_slope) == std::vector<uint8_t>{0, 1, 2, 3});
}

TEST_CASE("NIfTI must-fail inputs") {
    TempDir dir;
    const std::string data = bytes_of(ramp16(24));
    const std::string good = nifti_file(Fields{}, data);
    auto with = [&](auto change) {
        Fields f;
        change(f);
        return nifti_file(f, data);
    };

    check_fails(dir, "", ErrorCode::kTruncated, "header truncated: have 0 of the 348");
    check_fails(dir, good.substr(0, 100), ErrorCode::kTruncated, "have 100 of the 348 bytes of a NIfTI-1");
    check_fails(dir, with([](Fields& f) { f.version = 2; }).substr(0, 500), ErrorCode::kTruncated,
                "have 500 of the 540 bytes of a NIfTI-2");
    check_fails(dir, good.substr(0, 100), ErrorCode::kTruncated, "header truncated", true);
    std::string bad_size = good;
    bad_size[0] = 123;
    bad_size[1] = 0;
    check_fails(dir, bad_size, ErrorCode::kBadMagic, "sizeof_hdr is 123");
    check_fails(dir, with([](Fields& f) { f.magic = std::string("ni1\0", 4); }), ErrorCode::kUnsupported,
                "two-file NIfTI-1");
    check_fails(dir, with([](Fields& f) { f.magic = std::string(4, '\0'); }), ErrorCode::kBadMagic,
                "no NIfTI-1 magic \"n+1\" (ANALYZE 7.5");
    check_fails(dir, with([](Fields& f) { f.version = 2; f.magic = std::string("n+2\0\n\032\n\0", 8); }),
                ErrorCode::kCorrupt, "NIfTI-2 magic is damaged");
    check_fails(dir, with([](Fields& f) { f.dim[0] = 0; }), ErrorCode::kCorrupt, "dim[0] is 0, not 1 to 7");
    check_fails(dir, with([](Fields& f) { f.dim[0] = 8; }), ErrorCode::kCorrupt, "dim[0] is 8");
    check_fails(dir, with([](Fields& f) { f.dim[2] = 0; }), ErrorCode::kCorrupt,
                "dim[2] is 0; sizes must be at least 1");
    check_fails(dir, with([](Fields& f) { f.dim[3] = -4; }), ErrorCode::kCorrupt, "dim[3] is -4");
    check_fails(dir, with([](Fields& f) { f.dim[0] = 4; f.dim[4] = 3; }), ErrorCode::kUnsupported,
                "4D image with 3 volumes is not supported");
    check_fails(dir, with([](Fields& f) { f.dim[0] = 5; f.dim[5] = 3; }), ErrorCode::kUnsupported,
                "dim[5] is 3: more than one value per voxel");
    check_fails(dir, with([](Fields& f) { f.datatype = 128; }), ErrorCode::kUnsupported,
                "datatype RGB24 (128) is not supported");
    check_fails(dir, with([](Fields& f) { f.datatype = 32; }), ErrorCode::kUnsupported, "COMPLEX64");
    check_fails(dir, with([](Fields& f) { f.datatype = 7; }), ErrorCode::kCorrupt, "unknown datatype 7");
    check_fails(dir, with([](Fields& f) { f.dim[1] = f.dim[2] = f.dim[3] = 32767; }), ErrorCode::kTooLarge,
                "more than the limit");
    check_fails(dir, with([](Fields& f) { f.version = 2; f.dim[1] = int64_t(1) << 40; }),
                ErrorCode::kTooLarge, "exceeds 4294967295");
    {
        ReadLimits small;
        small.max_voxels = 23;
        auto r = read_bytes(dir, good, false, small);
        CHECK(r.status().code() == ErrorCode::kTooLarge);
    }
    check_fails(dir, good.substr(0, good.size() - 38), ErrorCode::kTruncated,
                "data truncated: have 10 bytes after vox_offset 352, need 48");
    check_fails(dir, good.substr(0, good.size() - 38), ErrorCode::kTruncated,
                "data truncated: have 10 bytes after vox_offset 352, need 48", true);
    check_fails(dir, with([](Fields& f) { f.vox_offset = 100; }), ErrorCode::kCorrupt,
                "vox_offset 100 lies inside the 348-byte header");
    check_fails(dir, with([](Fields& f) { f.vox_offset = 352.5; }), ErrorCode::kCorrupt,
                "vox_offset 352.5 is not a byte offset");
    check_fails(dir, with([](Fields& f) { f.vox_offset = double(NAN); }), ErrorCode::kCorrupt,
                "is not a byte offset");
    {
        std::string far = good;
        const float offset = 1e6f;
        std::memcpy(&far[108], &offset, 4);
        check_fails(dir, far, ErrorCode::kTruncated, "have 0 bytes after vox_offset 1000000");
        check_fails(dir, far, ErrorCode::kTruncated, "before the voxel data at vox_offset 1000000", true);
    }
    check_fails(dir, with([](Fields& f) { f.scl_slope = 2; f.scl_inter = double(INFINITY); }),
                ErrorCode::kCorrupt, "scl_slope is set but scl_inter inf is not finite");
    check_fails(dir, with([](Fields& f) { f.sform_code = 1; f.srow[0][0] = 1; f.srow[2][2] = 1; }),
                ErrorCode::kCorrupt, "the sform gives axis 1 a zero length");
    check_fails(dir, with([](Fields& f) { f.qform_code = 1; f.quatern[0] = double(NAN); }),
                ErrorCode::kCorrupt, "the qform gives axis 0 a non-finite length");
    check_fails(dir, with([](Fields& f) { f.sform_code = 1; f.srow[0][0] = f.srow[1][1] = f.srow[2][2] = 1;
                                         f.srow[1][3] = double(INFINITY); }),
                ErrorCode::kCorrupt, "the sform origin is not finite");
    {
        Fields f;
        f.datatype = 64;
        f.dim[1] = 2;
        f.dim[2] = f.dim[3] = 1;
        check_fails(dir, nifti_file(f, bytes_of(std::vector<double>{1, 1e300})), ErrorCode::kUnsupported,
                    "value 1e+300 is outside the float32 range");
        f.datatype = 4;
        f.scl_slope = 1e38;
        check_fails(dir, nifti_file(f, bytes_of(std::vector<int16_t>{1, 100})), ErrorCode::kUnsupported,
                    "(after scl_slope and scl_inter) is outside the float32 range");
    }

    // Damaged gzip: cut short, without its trailer, bytes changed, a tiny file declaring
    // a big volume.
    const std::string gz = gzip(good);
    auto fails_gz = [&](const std::string& bytes, ErrorCode code, const std::string& message) {
        auto r = read_nifti(dir.write("bad.nii.gz", bytes));
        REQUIRE_FALSE(r.ok());
        CHECK(r.status().code() == code);
        CHECK_MESSAGE(contains(r.status().message(), message), r.status().message());
    };
    fails_gz(gz.substr(0, gz.size() / 2), ErrorCode::kTruncated, "truncated");
    fails_gz(gz.substr(0, gz.size() - 8), ErrorCode::kTruncated, "gzip data end before their trailer");
    std::string crc = gz;
    crc[crc.size() - 8] ^= 0x55;
    fails_gz(crc, ErrorCode::kCorrupt, "gzip data are not valid (incorrect data check)");
    // One byte past the voxels: zlib yields it and meets the damaged check in one call,
    // and the check still counts.
    std::string crc_after_extra = gzip(good + "x");
    crc_after_extra[crc_after_extra.size() - 8] ^= 0x55;
    fails_gz(crc_after_extra, ErrorCode::kCorrupt, "gzip data are not valid (incorrect data check)");
    std::string garbled = gz;
    garbled[10] = char(garbled[10] | 0x06);  // deflate block type 3, which is reserved
    fails_gz(garbled, ErrorCode::kCorrupt, "gzip data are not valid (invalid block type)");
    fails_gz(gzip(with([](Fields& f) { f.dim[1] = f.dim[2] = 2048; f.dim[3] = 512; })), ErrorCode::kTruncated,
             "cannot hold the 4294967296 bytes of voxels");

    auto missing = read_nifti(dir.file("missing.nii"));
    CHECK(missing.status().code() == ErrorCode::kIo);
    auto directory = read_nifti(dir.path.string());
    CHECK(directory.status().code() == ErrorCode::kIo);
    CHECK(contains(directory.status().message(), "is a directory"));
    auto fifo = read_nifti("/dev/null");
    CHECK(fifo.status().code() == ErrorCode::kUnsupported);
    CHECK(contains(fifo.status().message(), "NIfTI input must be a regular file"));
}

TEST_CASE("NIfTI: headsq through .nii.gz equals the NRRD voxels" * doctest::test_suite("data")) {
    auto path = wvol::test::data_file("headsq.nrrd");
    if (!path) return;
    auto src = read_volume(*path, std::nullopt);
    REQUIRE_MESSAGE(src.ok(), src.status().message());
    TempDir dir;
    const std::string out = dir.file("headsq.nii.gz");
    REQUIRE(write_volume(out, src->view()).ok());
    auto back = read_volume(out, std::nullopt);
    REQUIRE_MESSAGE(back.ok(), back.status().message());
    CHECK(back->type == src->type);
    CHECK(back->dims == src->dims);
    CHECK(back->data == src->data);
    check_geometry_near(*back, *src, 1e-6);
}
