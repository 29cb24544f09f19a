// Tests for the DICOM series reader (formats/io/src/dicom.cpp). The series are written
// here, by a small Explicit VR Little Endian writer, so that every field (and every
// wrong field) is under the test's control; GDCM only reads them.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "data_files.h"
#include "dicom_util.h"
#include "temp_dir.h"
#include "wvol/volume_io.h"

using wvol::Dims;
using wvol::ErrorCode;
using wvol::VoxelType;
using namespace wvol::io;
using wvol::test::TempDir;
using namespace wvol::test::dicom;

namespace {

int16_t i16_at(const Volume& v, size_t i) {
    int16_t out;
    std::memcpy(&out, v.data.data() + 2 * i, 2);
    return out;
}
float f32_at(const Volume& v, size_t i) {
    float out;
    std::memcpy(&out, v.data.data() + 4 * i, 4);
    return out;
}

bool has_warning(const DicomReport& r, const std::string& part) {
    return std::any_of(r.warnings.begin(), r.warnings.end(),
                       [&](const std::string& w) { return w.find(part) != std::string::npos; });
}

std::string warnings_text(const DicomReport& r) {
    std::string out;
    for (const auto& w : r.warnings) out += w + "\n";
    return out;
}

// The reader's error for a series; the test fails if the read succeeds.
wvol::Status read_error(const TempDir& dir, const DicomOptions& options = {}, const ReadLimits& limits = {}) {
    auto v = read_dicom_series(dir.path.string(), options, limits);
    REQUIRE_FALSE(v.ok());
    return v.status();
}

}  // namespace

TEST_SUITE_BEGIN("dicom");

TEST_CASE("DICOM series: sorted along the normal, geometry in LPS, rescaled to HU as i16") {
    REQUIRE_DICOM();
    TempDir dir;
    SeriesSpec spec;
    // Oblique: rows along (cos, sin, 0), columns along (0, 0, -1), normal (-sin, cos, 0)...
    const double c = std::cos(0.3), s = std::sin(0.3);
    spec.row[0] = c, spec.row[1] = s, spec.row[2] = 0;
    spec.col[0] = 0, spec.col[1] = 0, spec.col[2] = -1;
    auto slices = ct_series(spec, 5);
    // InstanceNumber against position order too: only the position may decide.
    for (size_t i = 0; i < slices.size(); ++i) {
        slices[i].text(kInstanceNumber, "IS", std::to_string((i + 2) % slices.size() + 1));
    }
    write_series(dir, slices);

    DicomReport report;
    auto v = read_dicom_series(dir.path.string(), {}, {}, &report);
    REQUIRE_MESSAGE(v.ok(), v.status().message());
    CHECK(v->type == VoxelType::kI16);
    CHECK(v->dims.x == 4);
    CHECK(v->dims.y == 3);
    CHECK(v->dims.z == 5);
    for (int k = 0; k < 5; ++k)
        for (int y = 0; y < 3; ++y)
            for (int x = 0; x < 4; ++x) {
                REQUIRE(i16_at(*v, size_t((k * 3 + y) * 4 + x)) == stored_value(k, x, y) - 1024);
            }
    CHECK(v->spacing[0] == doctest::Approx(0.5));
    CHECK(v->spacing[1] == doctest::Approx(0.75));
    CHECK(v->spacing[2] == doctest::Approx(2.5));
    for (int i = 0; i < 3; ++i) CHECK(v->origin[i] == doctest::Approx(spec.origin[i]));
    const double normal[3] = {-s, c, 0};  // row x column
    for (int r = 0; r < 3; ++r) {
        CHECK(v->direction[3 * r + 0] == doctest::Approx(spec.row[r]));
        CHECK(v->direction[3 * r + 1] == doctest::Approx(spec.col[r]));
        CHECK(v->direction[3 * r + 2] == doctest::Approx(normal[r]));
    }
    CHECK(report.series_uid == spec.series_uid);
    CHECK(report.slices == 5);
    CHECK(report.min_gap == doctest::Approx(2.5));
    CHECK(report.max_gap == doctest::Approx(2.5));
    CHECK_MESSAGE(report.warnings.empty(), warnings_text(report));

    // The same directory through the extension dispatch.
    auto w = read_volume(dir.path.string(), std::nullopt);
    REQUIRE_MESSAGE(w.ok(), w.status().message());
    CHECK(w->data == v->data);
}

TEST_CASE("DICOM series: a normal pointing against the file order still runs first to last") {
    REQUIRE_DICOM();
    TempDir dir;
    SeriesSpec spec;
    // Positions decrease along the normal as the slice index grows: sorted ascending along
    // the normal, the last slice written comes first.
    write_series(dir, ct_series(spec, 3, -2.0));
    auto v = read_dicom_series(dir.path.string());
    REQUIRE_MESSAGE(v.ok(), v.status().message());
    CHECK(i16_at(*v, 0) == stored_value(2, 0, 0) - 1024);
    CHECK(v->origin[2] == doctest::Approx(30 - 4.0));
    CHECK(v->direction[8] == doctest::Approx(1));
    CHECK(v->spacing[2] == doctest::Approx(2.0));
}

TEST_CASE("DICOM rescale: per-slice slope and intercept, f32 when not integral or out of int16") {
    REQUIRE_DICOM();
    SeriesSpec spec;
    SUBCASE("integral, different per slice: i16") {
        TempDir dir;
        auto slices = ct_series(spec, 2);
        slices[1].text(kRescaleIntercept, "DS", "-1000");
        slices[1].text(kRescaleSlope, "DS", "2");
        write_series(dir, slices);
        auto v = read_dicom_series(dir.path.string());
        REQUIRE_MESSAGE(v.ok(), v.status().message());
        CHECK(v->type == VoxelType::kI16);
        CHECK(i16_at(*v, 0) == stored_value(0, 0, 0) - 1024);
        CHECK(i16_at(*v, 12 + 5) == 2 * stored_value(1, 1, 1) - 1000);
    }
    SUBCASE("fractional slope: f32") {
        TempDir dir;
        auto slices = ct_series(spec, 2);
        slices[0].text(kRescaleSlope, "DS", "0.5");
        write_series(dir, slices);
        auto v = read_dicom_series(dir.path.string());
        REQUIRE_MESSAGE(v.ok(), v.status().message());
        CHECK(v->type == VoxelType::kF32);
        CHECK(v->data.size() == 24 * 4);
        CHECK(f32_at(*v, 7) == doctest::Approx(0.5 * stored_value(0, 3, 1) - 1024));
        CHECK(f32_at(*v, 12 + 7) == doctest::Approx(stored_value(1, 3, 1) - 1024));
    }
    SUBCASE("integral but beyond int16: f32") {
        TempDir dir;
        auto slices = ct_series(spec, 2);
        slices[1].text(kRescaleSlope, "DS", "100");
        write_series(dir, slices);
        auto v = read_dicom_series(dir.path.string());
        REQUIRE_MESSAGE(v.ok(), v.status().message());
        CHECK(v->type == VoxelType::kF32);
        CHECK(f32_at(*v, 12 + 11) == doctest::Approx(100.0 * stored_value(1, 3, 2) - 1024));
    }
    SUBCASE("no rescale fields: the stored values") {
        TempDir dir;
        auto slices = ct_series(spec, 2);
        for (auto& f : slices) {
            f.erase(kRescaleSlope);
            f.erase(kRescaleIntercept);
        }
        write_series(dir, slices);
        auto v = read_dicom_series(dir.path.string());
        REQUIRE_MESSAGE(v.ok(), v.status().message());
        CHECK(v->type == VoxelType::kI16);
        CHECK(i16_at(*v, 13) == stored_value(1, 1, 0));
    }
}

TEST_CASE("DICOM pixel formats: signed 16, BitsStored 12 with overlay bits, unsigned and signed 8") {
    REQUIRE_DICOM();
    SeriesSpec spec;
    spec.columns = 2;
    spec.rows = 2;
    SUBCASE("signed 12 of 16: sign-extended, bits above BitsStored ignored") {
        TempDir dir;
        auto slices = ct_series(spec, 2);
        for (auto& f : slices) {
            f.us(kPixelRepresentation, 1);
            f.erase(kRescaleIntercept);
            // -1, -2048, 2047, 5 in 12 bits, with junk in the top four bits.
            f.pixels(std::vector<uint16_t>{0xffff, 0x5800, 0xa7ff, 0xf005});
        }
        write_series(dir, slices);
        auto v = read_dicom_series(dir.path.string());
        REQUIRE_MESSAGE(v.ok(), v.status().message());
        CHECK(v->type == VoxelType::kI16);
        CHECK(i16_at(*v, 0) == -1);
        CHECK(i16_at(*v, 1) == -2048);
        CHECK(i16_at(*v, 2) == 2047);
        CHECK(i16_at(*v, 3) == 5);
    }
    SUBCASE("unsigned 16 above 32767 without rescale: f32 keeps the values") {
        TempDir dir;
        auto slices = ct_series(spec, 2);
        for (auto& f : slices) {
            f.us(kBitsStored, 16);
            f.us(kHighBit, 15);
            f.erase(kRescaleIntercept);
            f.pixels(std::vector<uint16_t>{0, 1, 40000, 65535});
        }
        write_series(dir, slices);
        auto v = read_dicom_series(dir.path.string());
        REQUIRE_MESSAGE(v.ok(), v.status().message());
        CHECK(v->type == VoxelType::kF32);
        CHECK(f32_at(*v, 2) == 40000.0f);
        CHECK(f32_at(*v, 3) == 65535.0f);
    }
    SUBCASE("8 bits, unsigned and signed") {
        for (int is_signed = 0; is_signed < 2; ++is_signed) {
            TempDir dir;
            auto slices = ct_series(spec, 2);
            for (auto& f : slices) {
                f.us(kBitsAllocated, 8);
                f.us(kBitsStored, 8);
                f.us(kHighBit, 7);
                f.us(kPixelRepresentation, uint16_t(is_signed));
                f.erase(kRescaleIntercept);
                f.pixels(std::vector<uint8_t>{0, 1, 200, 255});
            }
            write_series(dir, slices);
            auto v = read_dicom_series(dir.path.string());
            REQUIRE_MESSAGE(v.ok(), v.status().message());
            CHECK(v->type == VoxelType::kI16);
            CHECK(i16_at(*v, 2) == (is_signed ? 200 - 256 : 200));
            CHECK(i16_at(*v, 3) == (is_signed ? -1 : 255));
        }
    }
    SUBCASE("8 allocated, 6 stored, signed (GDCM's raw codec asserts on it: read without it)") {
        for (const bool with_high_bit : {true, false}) {
            CAPTURE(with_high_bit);
            TempDir dir;
            auto slices = ct_series(spec, 2);
            for (auto& f : slices) {
                f.us(kBitsAllocated, 8);
                f.us(kBitsStored, 6);
                if (with_high_bit) {
                    f.us(kHighBit, 5);
                } else {
                    f.erase(kHighBit);  // as dicom_fuzzer's input: BitsStored - 1 is assumed
                }
                f.us(kPixelRepresentation, 1);
                f.erase(kRescaleIntercept);
                // 31, -32, -1, 5 in 6 bits, with junk in the top two bits.
                f.pixels(std::vector<uint8_t>{31, 0x60, 0xff, 0xc5});
            }
            write_series(dir, slices);
            auto v = read_dicom_series(dir.path.string());
            REQUIRE_MESSAGE(v.ok(), v.status().message());
            CHECK(v->type == VoxelType::kI16);
            CHECK(i16_at(*v, 0) == 31);
            CHECK(i16_at(*v, 1) == -32);
            CHECK(i16_at(*v, 2) == -1);
            CHECK(i16_at(*v, 3) == 5);
        }
    }
}

TEST_CASE("DICOM JPEG lossless slices decode through GDCM") {
    REQUIRE_DICOM();
    // A 4x3 image of 12-bit values, 1000 + 10 y + x, encoded by `gdcmconv --jpeg`
    // (JPEG lossless, process 14, selection value 1): the stream of its one fragment.
    static const unsigned char jpeg[] = {
        0xff, 0xd8, 0xff, 0xc3, 0x00, 0x0b, 0x10, 0x00, 0x03, 0x00, 0x04, 0x01, 0x01, 0x11, 0x00,
        0xff, 0xc4, 0x00, 0x16, 0x00, 0x01, 0x01, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x01, 0x04, 0x0f, 0xff, 0xda, 0x00, 0x08, 0x01, 0x01,
        0x00, 0x01, 0x00, 0x00, 0xc0, 0xf9, 0xd5, 0xa9, 0x5a, 0x95, 0xff, 0xd9, 0x00};
    TempDir dir;
    SeriesSpec spec;
    auto slices = ct_series(spec, 2);
    for (auto& f : slices) {
        f.erase(kPixelData);
        f.transfer_syntax = kJpegLossless;
        f.fragments = {std::string(reinterpret_cast<const char*>(jpeg), sizeof jpeg)};
    }
    write_series(dir, slices);
    auto v = read_dicom_series(dir.path.string());
    REQUIRE_MESSAGE(v.ok(), v.status().message());
    for (int y = 0; y < 3; ++y)
        for (int x = 0; x < 4; ++x) CHECK(i16_at(*v, size_t(12 + 4 * y + x)) == stored_value(0, x, y) - 1024);

    SUBCASE("a JPEG frame larger than Rows x Columns (GDCM asserts on it)") {
        for (auto& f : slices) f.us(kRows, 2);
        write_series(dir, slices);
        const auto e = read_error(dir);
        CHECK(e.code() == ErrorCode::kCorrupt);
        CHECK_MESSAGE(e.message().find("holds a 4x3 image of 1 components at 16 bits, the header says 4x2") != std::string::npos,
                      e.message());
    }
    SUBCASE("a damaged JPEG stream is an error, not garbage") {
        slices[1].fragments[0].resize(sizeof jpeg / 2);
        slices[1].write(dir.file("IM99"));
        auto w = read_dicom_series(dir.path.string());
        REQUIRE_FALSE(w.ok());
        CHECK(w.status().code() == ErrorCode::kCorrupt);
        CHECK(w.status().message().find("IM99") != std::string::npos);
    }
}

TEST_CASE("DICOM RLE lossless slices decode (without GDCM's RLE decoder)") {
    REQUIRE_DICOM();
    TempDir dir;
    SeriesSpec spec;
    auto slices = ct_series(spec, 2);
    std::vector<uint16_t> values(12);
    for (int i = 0; i < 12; ++i) values[i] = stored_value(1, i % 4, i / 4);
    values[1] = values[0];  // the replicate run
    for (auto& f : slices) {
        f.erase(kPixelData);
        f.transfer_syntax = kRle;
        f.fragments = {rle_frame(values)};
    }
    write_series(dir, slices);
    auto v = read_dicom_series(dir.path.string());
    REQUIRE_MESSAGE(v.ok(), v.status().message());
    for (int i = 0; i < 12; ++i) CHECK(i16_at(*v, size_t(12 + i)) == values[i] - 1024);

    SUBCASE("damaged: a bad segment offset, a short segment, a wrong segment count") {
        std::string frame = rle_frame(values);
        const uint32_t beyond = 4096;
        std::memcpy(&frame[8], &beyond, 4);  // segment 2 starts, so segment 1 ends, past the data
        slices[1].fragments = {frame};
        slices[1].write(dir.file("IM99"));
        auto e = read_error(dir);
        CHECK(e.code() == ErrorCode::kCorrupt);
        CHECK_MESSAGE(e.message().find("RLE pixel data of slice file IM99 has a bad offset for segment 1") != std::string::npos,
                      e.message());

        frame = rle_frame(values);
        slices[1].fragments = {frame.substr(0, frame.size() - 6)};
        slices[1].write(dir.file("IM99"));
        e = read_error(dir);
        CHECK(e.code() == ErrorCode::kCorrupt);
        CHECK_MESSAGE(e.message().find("segment 2 decodes to fewer bytes than Rows x Columns") != std::string::npos,
                      e.message());

        frame = rle_frame(values);
        frame[0] = 3;
        slices[1].fragments = {frame};
        slices[1].write(dir.file("IM99"));
        e = read_error(dir);
        CHECK(e.code() == ErrorCode::kCorrupt);
        CHECK_MESSAGE(e.message().find("has 3 segments, BitsAllocated 16 needs 2") != std::string::npos, e.message());
    }
}

TEST_CASE("DICOM gaps: a missing slice and uneven spacing are warnings; z spacing is the median") {
    REQUIRE_DICOM();
    SeriesSpec spec;
    TempDir dir;
    std::vector<DicomFile> slices;
    // Positions 0, 2, 4, 8, 10.1: one slice missing between 4 and 8, and one gap uneven.
    const double z[] = {0, 2, 4, 8, 10.1};
    for (int i = 0; i < 5; ++i) slices.push_back(ct_slice(spec, i, z[i]));
    write_series(dir, slices);
    DicomReport report;
    auto v = read_dicom_series(dir.path.string(), {}, {}, &report);
    REQUIRE_MESSAGE(v.ok(), v.status().message());
    // Gaps 2, 2, 4, 2.1: the median (the upper of the middle two) is 2.1.
    CHECK(v->spacing[2] == doctest::Approx(2.1));
    CHECK(report.min_gap == doctest::Approx(2));
    CHECK(report.max_gap == doctest::Approx(4));
    CHECK_MESSAGE(has_warning(report, "gap of 4 mm between slice files IM98 and IM97"), warnings_text(report));
    CHECK_MESSAGE(has_warning(report, "1 slice missing?"), warnings_text(report));
    CHECK_MESSAGE(has_warning(report,
                              "uneven slice spacing: gaps from 2 to 4 mm; median 2.1 mm used; slices 4 "
                              "and 5 of 5 (IM97, IM96) are off by more than a tenth of a slice"),
                  warnings_text(report));
}

TEST_CASE("DICOM gaps: two missing slices near one end displace only the slices beyond them") {
    REQUIRE_DICOM();
    SeriesSpec spec;
    TempDir dir;
    // 20 slices 1.25 mm apart with the 17th and 18th missing: 18 files, one gap of 3.75 mm.
    std::vector<DicomFile> slices;
    for (int i = 0; i < 20; ++i) {
        if (i != 16 && i != 17) slices.push_back(ct_slice(spec, int(slices.size()), 1.25 * i));
    }
    write_series(dir, slices);
    DicomReport report;
    auto v = read_dicom_series(dir.path.string(), {}, {}, &report);
    REQUIRE_MESSAGE(v.ok(), v.status().message());
    CHECK(v->dims.z == 18);
    // The mean, 23.75 / 17, would put every slice but the first off its position.
    CHECK(v->spacing[2] == doctest::Approx(1.25));
    CHECK(v->origin[2] == doctest::Approx(spec.origin[2]));
    CHECK(report.min_gap == doctest::Approx(1.25));
    CHECK(report.max_gap == doctest::Approx(3.75));
    CHECK_MESSAGE(has_warning(report,
                              "gap of 3.75 mm between slice files IM85 and IM84, 3 times the median gap "
                              "of 1.25 mm: 2 slices missing?"),
                  warnings_text(report));
    CHECK_MESSAGE(has_warning(report,
                              "uneven slice spacing: gaps from 1.25 to 3.75 mm; median 1.25 mm used; "
                              "slices 17 and 18 of 18 (IM84, IM83) are off by more than a tenth of a slice"),
                  warnings_text(report));
    CHECK(i16_at(*v, 16 * 12) == stored_value(16, 0, 0) - 1024);

    SUBCASE("jitter within a tenth of a slice names no slice") {
        TempDir jitter;
        std::vector<DicomFile> even;
        for (int i = 0; i < 6; ++i) even.push_back(ct_slice(spec, i, 2.0 * i + (i == 3 ? 0.1 : 0)));
        write_series(jitter, even);
        DicomReport r;
        auto w = read_dicom_series(jitter.path.string(), {}, {}, &r);
        REQUIRE_MESSAGE(w.ok(), w.status().message());
        CHECK(w->spacing[2] == doctest::Approx(2.0));
        CHECK_MESSAGE(
            has_warning(r, "median 2 mm used; every slice lies within a tenth of a slice of its place"),
            warnings_text(r));
    }
}

TEST_CASE("DICOM one file: a one-slice volume, found by its preamble whatever its name") {
    REQUIRE_DICOM();
    SeriesSpec spec;
    TempDir dir;
    const DicomFile slice = ct_slice(spec, 0, 0);
    for (const char* name : {"one.dcm", "IM0001.IMA", "IM0002"}) {
        const std::string path = dir.file(name);
        slice.write(path);
        CHECK(is_dicom_file(path));
        DicomReport report;
        auto v = read_dicom_series(path, {}, {}, &report);
        REQUIRE_MESSAGE(v.ok(), v.status().message());
        CHECK(v->dims == Dims{4, 3, 1});
        CHECK(v->type == VoxelType::kI16);
        CHECK(i16_at(*v, 5) == stored_value(0, 1, 1) - 1024);
        CHECK(v->spacing[0] == doctest::Approx(0.5));
        CHECK(v->spacing[1] == doctest::Approx(0.75));
        CHECK(v->spacing[2] == doctest::Approx(1.25));  // SliceThickness
        for (int i = 0; i < 3; ++i) CHECK(v->origin[i] == doctest::Approx(spec.origin[i]));
        CHECK(report.slices == 1);
        CHECK(report.series_uid == spec.series_uid);
        CHECK_MESSAGE(has_warning(report,
                                  "read as a one-slice volume (a series is read from the directory of its "
                                  "slices): z spacing is its SliceThickness, 1.25 mm"),
                      warnings_text(report));

        auto w = read_volume(path, std::nullopt);
        REQUIRE_MESSAGE(w.ok(), w.status().message());
        CHECK(w->data == v->data);
        CHECK(w->spacing[2] == v->spacing[2]);
    }

    SUBCASE("without SliceThickness: 1 mm, even with SpacingBetweenSlices") {
        DicomFile thin = slice;
        thin.erase(tag(0x0018, 0x0050));
        thin.text(tag(0x0018, 0x0088), "DS", "3");
        const std::string path = dir.file("thin");
        thin.write(path);
        DicomReport report;
        auto v = read_dicom_series(path, {}, {}, &report);
        REQUIRE_MESSAGE(v.ok(), v.status().message());
        CHECK(v->spacing[2] == 1.0);
        CHECK_MESSAGE(has_warning(report, "no SliceThickness, z spacing set to 1 mm"), warnings_text(report));
    }
    SUBCASE("a DICOMDIR or a DICOM file without an image: a directory is expected") {
        DicomFile dicomdir;
        dicomdir.text(kMediaStorageClass, "UI", "1.2.840.10008.1.3.10");
        dicomdir.text(tag(0x0004, 0x1130), "CS", "FILESET");
        const std::string path = dir.file("DICOMDIR");
        dicomdir.write(path);
        auto v = read_volume(path, std::nullopt);
        REQUIRE_FALSE(v.ok());
        CHECK(v.status().code() == ErrorCode::kInvalidArgument);
        CHECK_MESSAGE(v.status().message() ==
                          "not a DICOM image slice (a DICOMDIR (an index of files, not an "
                          "image)): a DICOM series is read from the directory of its slices",
                      v.status().message());
    }
    SUBCASE("another file still needs a raw layout; raw wins over the preamble") {
        const std::string text = dir.write("notes.IMA", std::string(200, 'x'));
        CHECK_FALSE(is_dicom_file(text));
        CHECK_FALSE(is_dicom_file(dir.path.string()));
        CHECK_FALSE(is_dicom_file(dir.file("missing")));
        auto r = read_volume(text, std::nullopt);
        REQUIRE_FALSE(r.ok());
        CHECK(r.status().message() == "raw input needs --dims and --type");
        const std::string path = dir.file("one.dcm");
        slice.write(path);
        RawLayout layout;
        layout.dims = Dims{4, 3, 1};
        auto raw = read_volume(path, layout);
        REQUIRE_FALSE(raw.ok());
        CHECK_MESSAGE(raw.status().message().find("bytes, 4x3x1 i16 needs 24") != std::string::npos,
                      raw.status().message());
    }
}

TEST_CASE("DICOM directory: other files and a DICOMDIR are skipped with warnings") {
    REQUIRE_DICOM();
    TempDir dir;
    SeriesSpec spec;
    write_series(dir, ct_series(spec, 2));
    dir.write("README.txt", "notes about this series\n");
    dir.write("empty", "");
    std::filesystem::create_directory(dir.path / "sub");
    DicomFile dicomdir;
    dicomdir.text(kMediaStorageClass, "UI", "1.2.840.10008.1.3.10");
    dicomdir.text(tag(0x0004, 0x1130), "CS", "FILESET");
    dicomdir.write(dir.file("DICOMDIR"));
    DicomFile report_object;  // DICOM, but no image in it
    report_object.text(tag(0x0008, 0x0060), "CS", "SR");
    report_object.text(kSeriesUid, "UI", "1.2.3.99");
    report_object.write(dir.file("SR0001"));

    DicomReport report;
    auto v = read_dicom_series(dir.path.string(), {}, {}, &report);
    REQUIRE_MESSAGE(v.ok(), v.status().message());
    CHECK(v->dims.z == 2);
    CHECK_MESSAGE(has_warning(report, "skipped README.txt: not a DICOM file"), warnings_text(report));
    CHECK_MESSAGE(has_warning(report, "skipped empty: not a DICOM file"), warnings_text(report));
    CHECK_MESSAGE(has_warning(report, "skipped DICOMDIR: a DICOMDIR"), warnings_text(report));
    CHECK_MESSAGE(has_warning(report, "skipped SR0001: DICOM without an image"), warnings_text(report));
    CHECK_MESSAGE(has_warning(report, "skipped sub: a subdirectory"), warnings_text(report));
}

TEST_CASE("DICOM several series: an error lists them; series_uid chooses one") {
    REQUIRE_DICOM();
    TempDir dir;
    SeriesSpec a, b;
    b.series_uid = "1.2.826.0.1.3680043.2.1125.20";
    b.columns = 2;
    write_series(dir, ct_series(a, 3), "A");
    write_series(dir, ct_series(b, 2), "B");

    const auto e = read_error(dir);
    CHECK(e.code() == ErrorCode::kInvalidArgument);
    CHECK_MESSAGE(e.message().find("2 series: 1.2.826.0.1.3680043.2.1125.10 (3 slices), "
                                   "1.2.826.0.1.3680043.2.1125.20 (2 slices)") != std::string::npos,
                  e.message());
    CHECK(e.message().find("--series UID") != std::string::npos);

    DicomOptions choose;
    choose.series_uid = b.series_uid;
    DicomReport report;
    auto v = read_dicom_series(dir.path.string(), choose, {}, &report);
    REQUIRE_MESSAGE(v.ok(), v.status().message());
    CHECK(v->dims.x == 2);
    CHECK(v->dims.z == 2);
    CHECK(report.series_uid == b.series_uid);

    choose.series_uid = "1.2.3.4";
    const auto unknown = read_error(dir, choose);
    CHECK(unknown.code() == ErrorCode::kInvalidArgument);
    CHECK_MESSAGE(unknown.message().find("no series 1.2.3.4 in the directory; it holds 1.2.826.0.1.3680043.2.1125.10 (3 slices)") !=
                      std::string::npos,
                  unknown.message());
}

TEST_CASE("DICOM without positions: InstanceNumber order and header spacing, with a warning") {
    REQUIRE_DICOM();
    TempDir dir;
    SeriesSpec spec;
    auto slices = ct_series(spec, 3);
    for (auto& f : slices) {
        f.erase(kPosition);
        f.erase(kOrientation);
    }
    write_series(dir, slices);
    DicomReport report;
    auto v = read_dicom_series(dir.path.string(), {}, {}, &report);
    REQUIRE_MESSAGE(v.ok(), v.status().message());
    CHECK(i16_at(*v, 0) == stored_value(0, 0, 0) - 1024);
    CHECK(i16_at(*v, 24) == stored_value(2, 0, 0) - 1024);
    CHECK(v->spacing[2] == doctest::Approx(1.25));  // SliceThickness
    CHECK_MESSAGE(has_warning(report, "ordered by InstanceNumber"), warnings_text(report));

    SUBCASE("a single slice") {
        TempDir one;
        slices[0].write(one.file("only"));
        DicomReport r1;
        auto s = read_dicom_series(one.path.string(), {}, {}, &r1);
        REQUIRE_MESSAGE(s.ok(), s.status().message());
        CHECK(s->dims.z == 1);
        CHECK(s->spacing[2] == doctest::Approx(1.25));
        CHECK_MESSAGE(has_warning(r1, "origin and direction unknown"), warnings_text(r1));
    }
}

// Inserts an encoded element into the file meta group of a Part 10 file and updates the
// group length (at byte 140, the value of the first element, (0002,0000) UL).
namespace {
void insert_meta_element(std::string& file, size_t at, const std::string& element) {
    file.insert(at, element);
    uint32_t group_length;
    std::memcpy(&group_length, &file[140], 4);
    group_length += uint32_t(element.size());
    std::memcpy(&file[140], &group_length, 4);
}
}  // namespace

TEST_CASE("DICOM must-fail: bad series are refused with the code and a message that says why") {
    REQUIRE_DICOM();
    SeriesSpec spec;
    struct Case {
        const char* name;
        void (*damage)(std::vector<DicomFile>&);
        ErrorCode code;
        const char* message;
    };
    const Case cases[] = {
        {"multi-frame", [](auto& s) { s[1].text(kNumberOfFrames, "IS", "3"); },
         ErrorCode::kUnsupported, "multi-frame DICOM is not supported"},
        {"BitsAllocated 32", [](auto& s) { for (auto& f : s) f.us(kBitsAllocated, 32); },
         ErrorCode::kUnsupported, "BitsAllocated 32: only 8 and 16 are supported"},
        {"colour", [](auto& s) { s[0].us(kSamplesPerPixel, 3); },
         ErrorCode::kUnsupported, "SamplesPerPixel 3"},
        {"palette", [](auto& s) { s[1].text(tag(0x0028, 0x0004), "CS", "PALETTE COLOR"); },
         ErrorCode::kUnsupported, "PhotometricInterpretation \"PALETTE COLOR\": only MONOCHROME1 and MONOCHROME2"},
        {"HighBit", [](auto& s) { s[0].us(kHighBit, 15); },
         ErrorCode::kUnsupported, "HighBit 15 with BitsStored 12"},
        {"BitsStored above BitsAllocated", [](auto& s) { s[0].us(kBitsStored, 17); },
         ErrorCode::kCorrupt, "BitsStored 17 with BitsAllocated 16"},
        {"missing BitsAllocated", [](auto& s) { s[2].erase(kBitsAllocated); },
         ErrorCode::kCorrupt, "misses BitsAllocated"},
        {"Rows 0", [](auto& s) { s[0].us(kRows, 0); },
         ErrorCode::kCorrupt, "Rows 0 and Columns 4"},
        {"US of 4 bytes", [](auto& s) { s[0].text(kColumns, "US", "abcd"); },
         ErrorCode::kCorrupt, "bad Columns: 4 bytes where a US value has 2"},
        {"PixelRepresentation 2", [](auto& s) { s[0].us(kPixelRepresentation, 2); },
         ErrorCode::kCorrupt, "PixelRepresentation 2"},
        {"Rows differ", [](auto& s) {
             s[1].us(kRows, 2);
             s[1].pixels(std::vector<uint16_t>(8));
         }, ErrorCode::kUnsupported, "differ in Rows: 3 in IM100, 2 in IM99"},
        {"orientation differs", [](auto& s) { s[2].text(kOrientation, "DS", "1\\0\\0\\0\\0.9\\0.43589"); },
         ErrorCode::kUnsupported, "differ in ImageOrientationPatient"},
        {"pixel spacing differs", [](auto& s) { s[2].text(kPixelSpacing, "DS", "0.75\\0.6"); },
         ErrorCode::kUnsupported, "differ in PixelSpacing"},
        {"pixel format differs", [](auto& s) { s[1].us(kPixelRepresentation, 1); },
         ErrorCode::kUnsupported, "differ in pixel format"},
        {"duplicate position", [](auto& s) { s[2].text(kPosition, "DS", "-10\\20\\32.5"); },
         ErrorCode::kCorrupt, "are at the same position (32.5 mm along the slice normal)"},
        {"position missing on one slice", [](auto& s) { s[1].erase(kPosition); },
         ErrorCode::kCorrupt, "ImagePositionPatient is missing in slice file IM99"},
        {"orientation missing on one slice", [](auto& s) { s[1].erase(kOrientation); },
         ErrorCode::kCorrupt, "ImageOrientationPatient is missing in slice file IM99"},
        {"VR against the dictionary (GDCM asserts on it)", [](auto& s) {
             std::string iop = s[1].elements[kOrientation].second;
             s[1].text(kOrientation, "DA", iop);
         }, ErrorCode::kCorrupt, "element (0020,0037) has VR DA, the standard gives it DS"},
        {"two-valued position", [](auto& s) { s[0].text(kPosition, "DS", "1\\2"); },
         ErrorCode::kCorrupt, "bad ImagePositionPatient: \"1\\2\" does not have 3 values"},
        {"non-numeric spacing", [](auto& s) { s[0].text(kPixelSpacing, "DS", "0.5\\abc"); },
         ErrorCode::kCorrupt, "bad PixelSpacing: \"0.5\\abc\" is not a number"},
        {"negative spacing", [](auto& s) { for (auto& f : s) f.text(kPixelSpacing, "DS", "-0.5\\0.5"); },
         ErrorCode::kCorrupt, "spacings must be positive"},
        {"orientation not orthogonal", [](auto& s) { for (auto& f : s) f.text(kOrientation, "DS", "1\\0\\0\\1\\0\\0"); },
         ErrorCode::kCorrupt, "not orthogonal unit vectors"},
        {"RescaleSlope 0", [](auto& s) { s[0].text(kRescaleSlope, "DS", "0"); },
         ErrorCode::kCorrupt, "bad RescaleSlope: 0 maps every voxel"},
        {"huge RescaleSlope", [](auto& s) { s[0].text(kRescaleSlope, "DS", "1e300"); },
         ErrorCode::kCorrupt, "beyond the float range"},
        {"bad InstanceNumber", [](auto& s) { s[0].text(kInstanceNumber, "IS", "1.5"); },
         ErrorCode::kCorrupt, "bad InstanceNumber: \"1.5\" is not an integer"},
        {"truncated pixel data", [](auto& s) { s[1].pixels(std::vector<uint16_t>(5)); },
         ErrorCode::kTruncated, "slice file IM99 has 10 bytes of pixel data, Rows x Columns need 24"},
        {"no pixel data", [](auto& s) { s[1].erase(kPixelData); },
         ErrorCode::kCorrupt, "IM99"},
        {"no positions, no instance numbers", [](auto& s) {
             for (auto& f : s) {
                 f.erase(kPosition);
                 f.erase(kInstanceNumber);
             }
         }, ErrorCode::kCorrupt, "the slices cannot be ordered"},
        {"no positions, same instance numbers", [](auto& s) {
             for (auto& f : s) {
                 f.erase(kPosition);
                 f.text(kInstanceNumber, "IS", "7");
             }
         }, ErrorCode::kCorrupt, "have the same InstanceNumber"},
    };
    for (const Case& c : cases) {
        CAPTURE(c.name);
        TempDir dir;
        auto slices = ct_series(spec, 3);
        c.damage(slices);
        write_series(dir, slices);
        const auto e = read_error(dir);
        CHECK(e.code() == c.code);
        CHECK_MESSAGE(e.message().find(c.message) != std::string::npos, e.message());
    }

    SUBCASE("a truncated slice file with the DICOM magic") {
        TempDir dir;
        write_series(dir, ct_series(spec, 2));
        const std::string whole = ct_slice(spec, 5, 20).bytes();
        dir.write("IM50", whole.substr(0, 200));
        const auto e = read_error(dir);
        CHECK(e.code() == ErrorCode::kTruncated);
        CHECK_MESSAGE(e.message().find("slice file IM50 ends within the element at byte") != std::string::npos,
                      e.message());
    }
    SUBCASE("a sequence delimiter with a length (GDCM would allocate it)") {
        TempDir dir;
        DicomFile f = ct_slice(spec, 0, 0);
        f.erase(kPixelData);
        f.transfer_syntax = kJpegLossless;
        f.fragments = {std::string(16, '\0')};
        std::string b = f.bytes();
        const uint32_t huge = 0x6d636467;
        std::memcpy(&b[b.size() - 4], &huge, 4);  // the delimiter ends the file
        dir.write("IM1", b);
        const auto e = read_error(dir);
        CHECK(e.code() == ErrorCode::kCorrupt);
        CHECK_MESSAGE(e.message().find("slice file IM1 is malformed at byte") != std::string::npos, e.message());
        CHECK_MESSAGE(e.message().find("a delimiter with a nonzero length") != std::string::npos, e.message());
    }
    SUBCASE("file meta information and nothing after it (GDCM asserts on it)") {
        TempDir dir;
        DicomFile().write(dir.file("META"));
        const auto e = read_error(dir);
        CHECK(e.code() == ErrorCode::kCorrupt);
        CHECK_MESSAGE(e.message().find("no data set after the file meta information") != std::string::npos, e.message());
    }
    SUBCASE("a file meta element twice (GDCM reads the data set in the first syntax, a walk in the last)") {
        TempDir dir;
        std::string b = ct_slice(spec, 0, 0).bytes();
        std::string first;
        DicomFile::element(first, kTransferSyntax, "UI", kExplicitLittle);
        std::string second;
        DicomFile::element(second, kTransferSyntax, "UI", "1.2.840.10008.1.2.2");  // big endian
        const size_t at = b.find(first);
        REQUIRE(at != std::string::npos);
        insert_meta_element(b, at + first.size(), second);
        dir.write("IM1", b);
        const auto e = read_error(dir);
        CHECK(e.code() == ErrorCode::kCorrupt);
        CHECK_MESSAGE(e.message().find("file meta element (0002,0010) appears twice") != std::string::npos, e.message());
    }
    SUBCASE("a sequence in the file meta information (GDCM asserts on it)") {
        TempDir dir;
        std::string b = ct_slice(spec, 0, 0).bytes();
        std::string sequence;
        DicomFile::element(sequence, 0x00020031u, "SQ", std::string(2, '\0'));
        insert_meta_element(b, 144, sequence);  // right after the group length
        dir.write("IM1", b);
        const auto e = read_error(dir);
        CHECK(e.code() == ErrorCode::kCorrupt);
        CHECK_MESSAGE(e.message().find("slice file IM1 is malformed at byte 144: a sequence in the file meta "
                                       "information") != std::string::npos,
                      e.message());
    }
    SUBCASE("a compressed transfer syntax with native pixel data") {
        TempDir dir;
        DicomFile f = ct_slice(spec, 0, 0);
        f.transfer_syntax = kJpegLossless;
        dir.write("IM1", f.bytes());
        const auto e = read_error(dir);
        CHECK(e.code() == ErrorCode::kCorrupt);
        CHECK_MESSAGE(e.message().find("slice file IM1 has the compressed transfer syntax 1.2.840.10008.1.2.4.70 but "
                                       "its pixel data is not encapsulated") != std::string::npos,
                      e.message());
    }
    SUBCASE("a second Pixel Data element (GDCM decodes the first)") {
        TempDir dir;
        std::string b = ct_slice(spec, 0, 0).bytes();
        DicomFile::element(b, kPixelData, "OW", std::string(24, '\0'));
        dir.write("IM1", b);
        const auto e = read_error(dir);
        CHECK(e.code() == ErrorCode::kCorrupt);
        CHECK_MESSAGE(e.message().find("a second Pixel Data element") != std::string::npos, e.message());
    }
    SUBCASE("more voxels than the limit") {
        TempDir dir;
        write_series(dir, ct_series(spec, 3));
        ReadLimits small;
        small.max_voxels = 35;  // 4 x 3 x 3 = 36
        const auto e = read_error(dir, {}, small);
        CHECK(e.code() == ErrorCode::kTooLarge);
        CHECK_MESSAGE(e.message().find("36 voxels, more than the limit of 35") != std::string::npos, e.message());
    }
    SUBCASE("an absurd Rows x Columns against the default limit") {
        TempDir dir;
        auto slices = ct_series(spec, 3);
        for (auto& f : slices) {
            f.us(kRows, 65535);
            f.us(kColumns, 65535);
        }
        write_series(dir, slices);
        // 65535^2 x 3 is under 2^34: the small pixel data is what fails, after the limit check.
        ReadLimits limits;
        limits.max_voxels = uint64_t(1) << 32;
        const auto e = read_error(dir, {}, limits);
        CHECK(e.code() == ErrorCode::kTooLarge);
    }
    SUBCASE("empty directory, only other files, not a directory, no such path") {
        TempDir dir;
        auto e = read_error(dir);
        CHECK(e.code() == ErrorCode::kCorrupt);
        CHECK_MESSAGE(e.message().find("no DICOM image slices in the directory (it is empty)") != std::string::npos, e.message());
        dir.write("a.txt", "hello");
        e = read_error(dir);
        CHECK(e.code() == ErrorCode::kCorrupt);
        CHECK_MESSAGE(e.message().find("(1 file skipped; a.txt: not a DICOM file (no DICM magic") != std::string::npos, e.message());

        auto f = read_dicom_series(dir.file("a.txt"));
        REQUIRE_FALSE(f.ok());
        CHECK(f.status().code() == ErrorCode::kInvalidArgument);
        CHECK(f.status().message().find("not a directory") != std::string::npos);
        auto g = read_dicom_series(dir.file("nothing here"));
        REQUIRE_FALSE(g.ok());
        CHECK(g.status().code() == ErrorCode::kIo);
    }
}

TEST_SUITE_END();
