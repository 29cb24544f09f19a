// Private to the DICOM reader: one slice file as the reader sees it, the attributes it
// reads, and scanning a file into a Slice (dicom_slice.cpp). The parts after the scan
// (arrangement, pixel decoding) work on Slices and never on GDCM's objects.
#pragma once

#include <array>
#include <charconv>
#include <cstdint>
#include <exception>
#include <new>
#include <optional>
#include <string>
#include <system_error>

#include "dicom_structure.h"
#include "endian.h"

namespace wvol::io::detail::dicom {

using Vec3 = std::array<double, 3>;

inline double dot(const Vec3& a, const Vec3& b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
inline Vec3 cross(const Vec3& a, const Vec3& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

// For messages: six significant digits.
inline std::string number(double d) {
    char buf[32];
    auto [p, ec] = std::to_chars(buf, buf + sizeof buf, d, std::chars_format::general, 6);
    return ec == std::errc() ? std::string(buf, p) : std::string("?");
}

// An attribute the reader uses: its tag and its keyword, which names it in messages.
struct Field {
    uint16_t group, element;
    const char* name;
};
inline constexpr Field kRows{0x0028, 0x0010, "Rows"};
inline constexpr Field kColumns{0x0028, 0x0011, "Columns"};
inline constexpr Field kSamplesPerPixel{0x0028, 0x0002, "SamplesPerPixel"};
inline constexpr Field kBitsAllocated{0x0028, 0x0100, "BitsAllocated"};
inline constexpr Field kBitsStored{0x0028, 0x0101, "BitsStored"};
inline constexpr Field kHighBit{0x0028, 0x0102, "HighBit"};
inline constexpr Field kPixelRepresentation{0x0028, 0x0103, "PixelRepresentation"};
inline constexpr Field kNumberOfFrames{0x0028, 0x0008, "NumberOfFrames"};
inline constexpr Field kPixelSpacing{0x0028, 0x0030, "PixelSpacing"};
inline constexpr Field kRescaleIntercept{0x0028, 0x1052, "RescaleIntercept"};
inline constexpr Field kRescaleSlope{0x0028, 0x1053, "RescaleSlope"};
inline constexpr Field kPosition{0x0020, 0x0032, "ImagePositionPatient"};
inline constexpr Field kOrientation{0x0020, 0x0037, "ImageOrientationPatient"};
inline constexpr Field kInstanceNumber{0x0020, 0x0013, "InstanceNumber"};
inline constexpr Field kSeriesUid{0x0020, 0x000e, "SeriesInstanceUID"};
inline constexpr Field kSeriesDescription{0x0008, 0x103e, "SeriesDescription"};
inline constexpr Field kSliceThickness{0x0018, 0x0050, "SliceThickness"};
inline constexpr Field kSpacingBetweenSlices{0x0018, 0x0088, "SpacingBetweenSlices"};
inline constexpr Field kPhotometric{0x0028, 0x0004, "PhotometricInterpretation"};
inline constexpr Field kMediaStorageClass{0x0002, 0x0002, "MediaStorageSOPClassUID"};
inline constexpr Field kPixelData{0x7fe0, 0x0010, "PixelData"};

struct PixelLayout {
    uint16_t bits_allocated = 16, bits_stored = 16, high_bit = 15;
    bool is_signed = false;
    bool operator==(const PixelLayout&) const = default;
    std::string text() const {
        return std::to_string(bits_allocated) + "/" + std::to_string(bits_stored) + "/" +
               std::to_string(high_bit) + (is_signed ? " signed" : " unsigned");
    }
};

struct Slice {
    std::string file, path;  // file: the name in the directory, for messages
    std::string series_uid, series_description;
    uint16_t rows = 0, columns = 0;
    PixelLayout pixels;
    std::optional<Vec3> position;
    std::optional<std::array<double, 6>> orientation;
    std::optional<std::array<double, 2>> pixel_spacing;  // row spacing, column spacing
    std::optional<double> slice_thickness, spacing_between;
    std::optional<int64_t> instance;
    double slope = 1, intercept = 0;
    double key = 0;  // the position along the slice normal, or the instance number
    PixelStorage storage;
};

// Turns what GDCM throws into a status that names the file; GDCM is not built to
// survive hostile input, so nothing it throws may escape.
template <class F>
auto guarded(const std::string& file, F&& f) -> decltype(f()) {
    try {
        return f();
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "out of memory reading slice file " + file);
    } catch (const std::exception& e) {
        return Status::Corrupt("GDCM failed on slice file " + file + ": " + e.what());
    } catch (...) {
        return Status::Corrupt("GDCM failed on slice file " + file);
    }
}

// The slice in `path` (named `file` in messages), or nullopt with `skip_reason` set for
// a file that is no single image slice, which a directory may hold (not DICOM, a
// DICOMDIR, no image in it).
Result<std::optional<Slice>> scan_file(const std::string& path, const std::string& file,
                                       std::string& skip_reason);

}  // namespace wvol::io::detail::dicom
