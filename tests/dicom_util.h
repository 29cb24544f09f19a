// DICOM series written by a small Explicit VR Little Endian writer, so that every field
// (and every wrong field) is under a test's control; GDCM only reads them
// (test_dicom.cpp, test_dicom_stream.cpp).
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "data_files.h"
#include "temp_dir.h"
#include "wvol/volume_io.h"

namespace wvol::test::dicom {

using wvol::test::TempDir;

constexpr uint32_t tag(uint16_t group, uint16_t element) { return uint32_t(group) << 16 | element; }

inline const uint32_t kTransferSyntax = tag(0x0002, 0x0010);
inline const uint32_t kMediaStorageClass = tag(0x0002, 0x0002);
inline const uint32_t kSeriesUid = tag(0x0020, 0x000e);
inline const uint32_t kInstanceNumber = tag(0x0020, 0x0013);
inline const uint32_t kPosition = tag(0x0020, 0x0032);
inline const uint32_t kOrientation = tag(0x0020, 0x0037);
inline const uint32_t kSamplesPerPixel = tag(0x0028, 0x0002);
inline const uint32_t kNumberOfFrames = tag(0x0028, 0x0008);
inline const uint32_t kRows = tag(0x0028, 0x0010);
inline const uint32_t kColumns = tag(0x0028, 0x0011);
inline const uint32_t kPixelSpacing = tag(0x0028, 0x0030);
inline const uint32_t kBitsAllocated = tag(0x0028, 0x0100);
inline const uint32_t kBitsStored = tag(0x0028, 0x0101);
inline const uint32_t kHighBit = tag(0x0028, 0x0102);
inline const uint32_t kPixelRepresentation = tag(0x0028, 0x0103);
inline const uint32_t kRescaleIntercept = tag(0x0028, 0x1052);
inline const uint32_t kRescaleSlope = tag(0x0028, 0x1053);
inline const uint32_t kPixelData = tag(0x7fe0, 0x0010);

inline const char* const kExplicitLittle = "1.2.840.10008.1.2.1";
inline const char* const kJpegLossless = "1.2.840.10008.1.2.4.70";
inline const char* const kRle = "1.2.840.10008.1.2.5";

// RLE Lossless data of 16-bit values: a 64-byte header, then the high-byte and the
// low-byte segment, each one replicate run of the first value's byte and literal runs.
inline std::string rle_frame(const std::vector<uint16_t>& values) {
    std::string segment[2];
    for (int k = 0; k < 2; ++k) {
        auto byte = [&](size_t i) { return char(k == 0 ? values[i] >> 8 : values[i] & 0xff); };
        segment[k] += char(-1);  // the first byte twice
        segment[k] += byte(0);
        segment[k] += char(values.size() - 3);  // the rest literally
        for (size_t i = 2; i < values.size(); ++i) segment[k] += byte(i);
        if (segment[k].size() % 2) segment[k] += char(-128);  // no-op padding
    }
    std::string header(64, '\0');
    const uint32_t fields[3] = {2, 64, uint32_t(64 + segment[0].size())};
    std::memcpy(header.data(), fields, sizeof fields);
    return header + segment[0] + segment[1];
}

// One DICOM Part 10 file: its elements by tag, each with its VR and value bytes.
struct DicomFile {
    std::map<uint32_t, std::pair<std::string, std::string>> elements;
    std::string transfer_syntax = kExplicitLittle;
    // Encapsulated pixel data (JPEG...): one fragment per frame, written with undefined length.
    std::vector<std::string> fragments;

    void text(uint32_t t, const char* vr, const std::string& value) { elements[t] = {vr, value}; }
    void us(uint32_t t, uint16_t v) {
        elements[t] = {"US", std::string(reinterpret_cast<const char*>(&v), 2)};
    }
    void erase(uint32_t t) { elements.erase(t); }
    template <class T>
    void pixels(const std::vector<T>& v) {
        elements[kPixelData] = {sizeof(T) == 1 ? "OB" : "OW",
                                std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T))};
    }

    static void put16(std::string& out, uint16_t v) { out.append(reinterpret_cast<const char*>(&v), 2); }
    static void put32(std::string& out, uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); }
    static void element(std::string& out, uint32_t t, const std::string& vr, std::string value) {
        if (value.size() % 2) value += (vr == "UI" || vr == "OB") ? '\0' : ' ';
        put16(out, uint16_t(t >> 16));
        put16(out, uint16_t(t));
        out += vr;
        if (vr == "OB" || vr == "OW" || vr == "SQ" || vr == "UN" || vr == "UT") {
            put16(out, 0);
            put32(out, uint32_t(value.size()));
        } else {
            put16(out, uint16_t(value.size()));
        }
        out += value;
    }

    std::string bytes() const {
        std::string meta;
        element(meta, tag(0x0002, 0x0001), "OB", std::string("\0\1", 2));
        const auto cls = elements.find(kMediaStorageClass);
        element(meta, kMediaStorageClass, "UI",
                cls != elements.end() ? cls->second.second : "1.2.840.10008.5.1.4.1.1.2");
        element(meta, tag(0x0002, 0x0003), "UI", "1.2.826.0.1.3680043.2.1125.1");
        element(meta, kTransferSyntax, "UI", transfer_syntax);
        element(meta, tag(0x0002, 0x0012), "UI", "1.2.826.0.1.3680043.2.1125.2");
        std::string out(128, '\0');
        out += "DICM";
        std::string length;
        put32(length, uint32_t(meta.size()));
        element(out, tag(0x0002, 0x0000), "UL", length);
        out += meta;
        for (const auto& [t, e] : elements) {
            if (t >> 16 == 2) continue;
            element(out, t, e.first, e.second);
        }
        if (!fragments.empty()) {
            put16(out, 0x7fe0);
            put16(out, 0x0010);
            out += "OB";
            put16(out, 0);
            put32(out, 0xffffffffu);
            auto item = [&](const std::string& data) {
                put16(out, 0xfffe);
                put16(out, 0xe000);
                put32(out, uint32_t(data.size()));
                out += data;
            };
            item("");  // empty basic offset table
            for (std::string f : fragments) {
                if (f.size() % 2) f += '\0';
                item(f);
            }
            put16(out, 0xfffe);
            put16(out, 0xe0dd);
            put32(out, 0);
        }
        return out;
    }
    void write(const std::string& path) const {
        const std::string b = bytes();
        std::ofstream(path, std::ios::binary | std::ios::trunc).write(b.data(), std::streamsize(b.size()));
    }
};

inline std::string ds(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.10g", v);
    return buf;
}

// A stored value that names its slice and voxel, so that order and layout are checked.
inline uint16_t stored_value(int slice, int x, int y) { return uint16_t(1000 + 100 * slice + 10 * y + x); }

// A CT slice of a small series: 4 columns, 3 rows, 12 bits stored in 16, intercept
// -1024, rows along `row`, columns along `col`, at `origin + z * normal`.
struct SeriesSpec {
    int columns = 4, rows = 3;
    double row[3] = {1, 0, 0}, col[3] = {0, 1, 0};
    double origin[3] = {-10, 20, 30};
    double row_spacing = 0.75, column_spacing = 0.5;  // PixelSpacing[0], PixelSpacing[1]
    std::string series_uid = "1.2.826.0.1.3680043.2.1125.10";
};

inline DicomFile ct_slice(const SeriesSpec& spec, int index, double z) {
    DicomFile f;
    f.text(tag(0x0008, 0x0060), "CS", "CT");
    f.text(kSeriesUid, "UI", spec.series_uid);
    f.text(kInstanceNumber, "IS", std::to_string(index + 1));
    const double n[3] = {spec.row[1] * spec.col[2] - spec.row[2] * spec.col[1],
                         spec.row[2] * spec.col[0] - spec.row[0] * spec.col[2],
                         spec.row[0] * spec.col[1] - spec.row[1] * spec.col[0]};
    f.text(kPosition, "DS", ds(spec.origin[0] + z * n[0]) + "\\" + ds(spec.origin[1] + z * n[1]) +
                                "\\" + ds(spec.origin[2] + z * n[2]));
    std::string iop;
    for (int i = 0; i < 3; ++i) iop += ds(spec.row[i]) + "\\";
    for (int i = 0; i < 3; ++i) iop += ds(spec.col[i]) + (i < 2 ? "\\" : "");
    f.text(kOrientation, "DS", iop);
    f.text(tag(0x0018, 0x0050), "DS", "1.25");
    f.us(kSamplesPerPixel, 1);
    f.text(tag(0x0028, 0x0004), "CS", "MONOCHROME2");
    f.us(kRows, uint16_t(spec.rows));
    f.us(kColumns, uint16_t(spec.columns));
    f.text(kPixelSpacing, "DS", ds(spec.row_spacing) + "\\" + ds(spec.column_spacing));
    f.us(kBitsAllocated, 16);
    f.us(kBitsStored, 12);
    f.us(kHighBit, 11);
    f.us(kPixelRepresentation, 0);
    f.text(kRescaleIntercept, "DS", "-1024");
    f.text(kRescaleSlope, "DS", "1");
    std::vector<uint16_t> px;
    for (int y = 0; y < spec.rows; ++y)
        for (int x = 0; x < spec.columns; ++x) px.push_back(stored_value(index, x, y));
    f.pixels(px);
    return f;
}

// `count` slices `gap` mm apart, written under names that run against position order.
inline std::vector<DicomFile> ct_series(const SeriesSpec& spec, int count, double gap = 2.5) {
    std::vector<DicomFile> out;
    for (int i = 0; i < count; ++i) out.push_back(ct_slice(spec, i, gap * i));
    return out;
}
inline void write_series(const TempDir& dir, const std::vector<DicomFile>& slices, const std::string& prefix = "IM") {
    for (size_t i = 0; i < slices.size(); ++i) {
        // Name order reverses position order; InstanceNumber is rotated by one.
        slices[i].write(dir.file(prefix + std::to_string(100 - i)));
    }
}

#define REQUIRE_DICOM()                                                             \
    do {                                                                            \
        if (!dicom_supported()) {                                                   \
            return wvol::test::skip("this build has no DICOM support (GDCM not found)"); \
        }                                                                           \
    } while (0)

}  // namespace wvol::test::dicom
