// DICOM series reading through GDCM: a directory of single-frame slices, grouped by
// SeriesInstanceUID, sorted by position along the slice normal, rescaled to modality units.
//
// Geometry (DICOM's patient frame is already LPS): the origin is the first slice's
// ImagePositionPatient; x runs along a row (ImageOrientationPatient[0..2], spacing
// PixelSpacing[1]), y down a column (IOP[3..5], PixelSpacing[0]), z along the normal
// row x column, from the first slice to the last. The z spacing is the mean gap,
// (last - first) / (slices - 1) along the normal, so that the end slices lie where the
// files say; uneven or missing slices are reported in DicomReport::warnings.
//
// A single slice, or slices without ImagePositionPatient (then ordered by InstanceNumber,
// with a warning), take their z spacing from SpacingBetweenSlices or SliceThickness.
//
// Only Part 10 files (128-byte preamble, "DICM") are read; each file's element structure
// is checked here before GDCM sees it (see StructureCheck). Slice attributes are parsed
// here from the values GDCM reads (never its ImageHelper heuristics). Native and RLE pixel
// data are read here; GDCM's ImageReader decodes only the other compressed syntaxes (JPEG
// lossless and others), in a child process (decode_with_gdcm_isolated).
#include "wvol/volume_io.h"

#ifdef WVOL_WITH_GDCM

#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gdcmDataSet.h>
#include <gdcmDicts.h>
#include <gdcmFileMetaInformation.h>
#include <gdcmGlobal.h>
#include <gdcmImage.h>
#include <gdcmImageReader.h>
#include <gdcmReader.h>
#include <gdcmTag.h>
#include <gdcmTrace.h>
#include <gdcmTransferSyntax.h>
#include <gdcmVR.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cfloat>
#include <charconv>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <map>
#include <new>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "endian.h"

namespace wvol::io {
namespace {

namespace fs = std::filesystem;

// Agreement between slices: IOP components are direction cosines (1e-3 is about 0.06
// degrees); PixelSpacing is compared relative to its size.
constexpr double kOrientationTolerance = 1e-3;
constexpr double kSpacingTolerance = 1e-4;
// Positions closer than this along the normal are the same slice.
constexpr double kDuplicateGapMm = 1e-3;
// Skipped files are listed one by one up to this count, then summed up.
constexpr size_t kMaxSkipWarnings = 10;

const char* const kDicomdirClass = "1.2.840.10008.1.3.10";

Status corrupt(std::string message) { return Status(ErrorCode::kCorrupt, std::move(message)); }
Status unsupported(std::string message) {
    return Status(ErrorCode::kUnsupported, std::move(message));
}

std::string quote(std::string_view s) {
    std::string out = "\"";
    out.append(s.substr(0, 60));
    if (s.size() > 60) out += "...";
    out += '"';
    return out;
}

std::string number(double d) {
    char buf[32];
    auto [p, ec] = std::to_chars(buf, buf + sizeof buf, d, std::chars_format::general, 6);
    return ec == std::errc() ? std::string(buf, p) : std::string("?");
}

// DICOM pads text values with spaces (and sometimes NULs) to an even length.
std::string_view trim(std::string_view s) {
    auto pad = [](char c) { return c == ' ' || c == '\0' || c == '\t' || c == '\r' || c == '\n'; };
    while (!s.empty() && pad(s.front())) s.remove_prefix(1);
    while (!s.empty() && pad(s.back())) s.remove_suffix(1);
    return s;
}

struct Field {
    gdcm::Tag tag;
    const char* name;
};
const Field kRows{gdcm::Tag(0x0028, 0x0010), "Rows"};
const Field kColumns{gdcm::Tag(0x0028, 0x0011), "Columns"};
const Field kSamplesPerPixel{gdcm::Tag(0x0028, 0x0002), "SamplesPerPixel"};
const Field kBitsAllocated{gdcm::Tag(0x0028, 0x0100), "BitsAllocated"};
const Field kBitsStored{gdcm::Tag(0x0028, 0x0101), "BitsStored"};
const Field kHighBit{gdcm::Tag(0x0028, 0x0102), "HighBit"};
const Field kPixelRepresentation{gdcm::Tag(0x0028, 0x0103), "PixelRepresentation"};
const Field kNumberOfFrames{gdcm::Tag(0x0028, 0x0008), "NumberOfFrames"};
const Field kPixelSpacing{gdcm::Tag(0x0028, 0x0030), "PixelSpacing"};
const Field kRescaleIntercept{gdcm::Tag(0x0028, 0x1052), "RescaleIntercept"};
const Field kRescaleSlope{gdcm::Tag(0x0028, 0x1053), "RescaleSlope"};
const Field kPosition{gdcm::Tag(0x0020, 0x0032), "ImagePositionPatient"};
const Field kOrientation{gdcm::Tag(0x0020, 0x0037), "ImageOrientationPatient"};
const Field kInstanceNumber{gdcm::Tag(0x0020, 0x0013), "InstanceNumber"};
const Field kSeriesUid{gdcm::Tag(0x0020, 0x000e), "SeriesInstanceUID"};
const Field kSeriesDescription{gdcm::Tag(0x0008, 0x103e), "SeriesDescription"};
const Field kSliceThickness{gdcm::Tag(0x0018, 0x0050), "SliceThickness"};
const Field kSpacingBetweenSlices{gdcm::Tag(0x0018, 0x0088), "SpacingBetweenSlices"};
const Field kPhotometric{gdcm::Tag(0x0028, 0x0004), "PhotometricInterpretation"};
const Field kMediaStorageClass{gdcm::Tag(0x0002, 0x0002), "MediaStorageSOPClassUID"};
const gdcm::Tag kPixelData(0x7fe0, 0x0010);

// Reads one slice file's attributes; `file` (the name in the directory) goes into messages.
class Attributes {
public:
    Attributes(const gdcm::DataSet& ds, std::string file) : ds_(ds), file_(std::move(file)) {}

    bool has(const Field& f) const {
        return ds_.FindDataElement(f.tag) && !ds_.GetDataElement(f.tag).IsEmpty();
    }

    // A text value (VR IS, DS, UI, CS, LO...), trimmed; nullopt when absent or empty.
    std::optional<std::string> text(const Field& f) const {
        if (!ds_.FindDataElement(f.tag)) return std::nullopt;
        const gdcm::ByteValue* bv = ds_.GetDataElement(f.tag).GetByteValue();
        if (!bv || bv->GetLength() == 0 || !bv->GetPointer()) return std::nullopt;
        const std::string_view s = trim(std::string_view(bv->GetPointer(), bv->GetLength()));
        if (s.empty()) return std::nullopt;
        return std::string(s);
    }

    // A US value, read as GDCM holds it (host order, whatever the transfer syntax).
    Result<std::optional<uint16_t>> us(const Field& f) const {
        if (!ds_.FindDataElement(f.tag)) return std::optional<uint16_t>();
        const gdcm::ByteValue* bv = ds_.GetDataElement(f.tag).GetByteValue();
        if (!bv || bv->GetLength() == 0) return std::optional<uint16_t>();
        if (bv->GetLength() != 2 || !bv->GetPointer()) {
            return bad(f, std::to_string(bv->GetLength()) + " bytes where a US value has 2");
        }
        uint16_t v;
        std::memcpy(&v, bv->GetPointer(), 2);
        return std::optional<uint16_t>(v);
    }

    Result<uint16_t> required_us(const Field& f) const {
        auto v = us(f);
        if (!v.ok()) return v.status();
        if (!*v) return corrupt(where() + "misses " + f.name);
        return **v;
    }

    // `count` backslash-separated decimal strings (VR DS), all finite.
    template <size_t N>
    Result<std::optional<std::array<double, N>>> decimals(const Field& f) const {
        auto s = text(f);
        if (!s) return std::optional<std::array<double, N>>();
        std::array<double, N> out{};
        std::string_view rest = *s;
        for (size_t i = 0; i < N; ++i) {
            const size_t sep = rest.find('\\');
            if ((sep == std::string_view::npos) != (i == N - 1)) {
                return bad(f, quote(*s) + " does not have " + std::to_string(N) +
                                  (N == 1 ? " value" : " values"));
            }
            auto v = parse_decimal(rest.substr(0, sep));
            if (!v || !std::isfinite(*v)) return bad(f, quote(*s) + " is not a number");
            out[i] = *v;
            if (sep != std::string_view::npos) rest.remove_prefix(sep + 1);
        }
        return std::optional<std::array<double, N>>(out);
    }

    Result<std::optional<double>> decimal(const Field& f) const {
        auto v = decimals<1>(f);
        if (!v.ok()) return v.status();
        if (!*v) return std::optional<double>();
        return std::optional<double>((**v)[0]);
    }

    // An integer string (VR IS).
    Result<std::optional<int64_t>> integer(const Field& f) const {
        auto s = text(f);
        if (!s) return std::optional<int64_t>();
        std::string_view t = *s;
        if (!t.empty() && t.front() == '+') t.remove_prefix(1);
        int64_t v = 0;
        auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
        if (ec != std::errc() || p != t.data() + t.size()) {
            return bad(f, quote(*s) + " is not an integer");
        }
        return std::optional<int64_t>(v);
    }

    std::string where() const { return "slice file " + file_ + " "; }
    Status bad(const Field& f, const std::string& why) const {
        return corrupt(where() + "has a bad " + f.name + ": " + why);
    }

private:
    static std::optional<double> parse_decimal(std::string_view s) {
        s = trim(s);
        if (!s.empty() && s.front() == '+') s.remove_prefix(1);
        double v = 0;
        auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
        if (s.empty() || ec != std::errc() || p != s.data() + s.size()) return std::nullopt;
        return v;
    }

    const gdcm::DataSet& ds_;
    std::string file_;
};

using Vec3 = std::array<double, 3>;

double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 cross(const Vec3& a, const Vec3& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

struct PixelLayout {
    uint16_t bits_allocated = 16, bits_stored = 16, high_bit = 15;
    bool is_signed = false;
    bool operator==(const PixelLayout&) const = default;
    std::string text() const {
        return std::to_string(bits_allocated) + "/" + std::to_string(bits_stored) + "/" +
               std::to_string(high_bit) + (is_signed ? " signed" : " unsigned");
    }
};

// A native Pixel Data value: where it lies in the file; OW (16-bit words) or not.
struct NativePixels {
    uint64_t offset = 0;
    uint32_t length = 0;
    bool words = false;
};

struct Slice {
    std::string file, path;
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
    bool rle = false;  // RLE Lossless: decoded here, not by GDCM
    std::string transfer_syntax;
    std::vector<std::pair<uint64_t, uint32_t>> fragments;  // offset and length of each
    bool native_syntax = false, big_endian = false;
    std::optional<NativePixels> native;  // read here, not by GDCM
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
        return corrupt("GDCM failed on slice file " + file + ": " + e.what());
    } catch (...) {
        return corrupt("GDCM failed on slice file " + file);
    }
}

// GDCM's parser asserts (aborts the process) on some malformed files, so a file is
// only handed to GDCM once its element structure has been walked here: every length
// within its container, sequences and items closed, nesting bounded. Only Part 10
// files (preamble and "DICM") are read.
class StructureCheck {
public:
    StructureCheck(detail::InputFile& in, const std::string& file) : in_(in), file_(file) {}

    // false: no Part 10 magic (not a DICOM file); an error: a malformed one.
    Result<bool> run() {
        uint8_t magic[4] = {};
        if (in_.size() < 132) return false;
        WVOL_RETURN_IF_ERROR(read(128, magic, 4));
        if (std::memcmp(magic, "DICM", 4) != 0) return false;
        auto data_start = meta(132);
        if (!data_start.ok()) return data_start.status();
        auto end = elements(*data_start, in_.size(), 0, false);
        if (!end.ok()) return end.status();
        return true;
    }

private:
    static constexpr uint32_t kUndefined = 0xffffffffu;
    static constexpr int kMaxDepth = 32;
    static constexpr uint32_t kItem = 0xfffee000u, kItemEnd = 0xfffee00du, kSequenceEnd = 0xfffee0ddu;
    static constexpr uint32_t kPixelDataTag = 0x7fe00010u;

    Status read(uint64_t offset, void* buf, size_t n) {
        auto got = in_.read_at(offset, buf, n);
        if (!got.ok()) return got.status();
        if (*got != n) return truncated(offset);
        return Status::Ok();
    }
    Status truncated(uint64_t offset) const {
        return Status(ErrorCode::kTruncated, "slice file " + file_ + " ends within the element at byte " +
                                                 std::to_string(offset));
    }
    Status malformed(uint64_t offset, const std::string& why) const {
        return corrupt("slice file " + file_ + " is malformed at byte " + std::to_string(offset) +
                       ": " + why);
    }
    uint16_t u16(const uint8_t* p) const { return big_ ? uint16_t(p[0] << 8 | p[1]) : uint16_t(p[1] << 8 | p[0]); }
    uint32_t u32(const uint8_t* p) const {
        return big_ ? uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | p[3]
                    : uint32_t(p[3]) << 24 | uint32_t(p[2]) << 16 | uint32_t(p[1]) << 8 | p[0];
    }
    static bool long_vr(const char* vr) {
        for (const char* v : {"OB", "OD", "OF", "OL", "OV", "OW", "SQ", "UC", "UN", "UR", "UT", "SV", "UV"}) {
            if (std::memcmp(vr, v, 2) == 0) return true;
        }
        return false;
    }
    static bool known_vr(const char* vr) {
        if (long_vr(vr)) return true;
        for (const char* v : {"AE", "AS", "AT", "CS", "DA", "DS", "DT", "FL", "FD", "IS", "LO", "LT",
                              "PN", "SH", "SL", "SS", "ST", "TM", "UI", "UL", "US"}) {
            if (std::memcmp(vr, v, 2) == 0) return true;
        }
        return false;
    }

    // GDCM asserts when it reads an attribute whose VR in the file contradicts its
    // dictionary; such files are refused here (private and unknown tags are not checked).
    Status check_vr(uint64_t offset, uint32_t tag, const char* vr) const {
        if ((tag >> 16) % 2) return Status::Ok();
        const gdcm::Tag t(uint16_t(tag >> 16), uint16_t(tag));
        const gdcm::VR expected = gdcm::Global::GetInstance().GetDicts().GetPublicDict().GetDictEntry(t).GetVR();
        const gdcm::VR found(gdcm::VR::GetVRTypeFromFile(vr));
        if (expected == gdcm::VR::INVALID || expected.Compatible(found)) return Status::Ok();
        char name[16];
        std::snprintf(name, sizeof name, "(%04x,%04x)", tag >> 16, tag & 0xffff);
        return malformed(offset, std::string("element ") + name + " has VR " + std::string(vr, 2) +
                                     ", the standard gives it " + gdcm::VR::GetVRString(expected));
    }

    // The file meta group (always Explicit VR Little Endian); sets the data set's syntax.
    Result<uint64_t> meta(uint64_t offset) {
        std::string syntax;
        bool any = false;
        std::set<uint16_t> seen;
        while (offset + 8 <= in_.size()) {
            uint8_t h[12];
            WVOL_RETURN_IF_ERROR(read(offset, h, 8));
            if (u16(h) != 0x0002) break;
            // GDCM keeps the first of repeated elements, this walk the last: with two
            // TransferSyntaxUIDs each would read the data set in a different syntax, and
            // this check would vouch for a structure GDCM never sees.
            if (!seen.insert(u16(h + 2)).second) {
                char name[16];
                std::snprintf(name, sizeof name, "(0002,%04x)", u16(h + 2));
                return malformed(offset, std::string("file meta element ") + name + " appears twice");
            }
            const char* vr = reinterpret_cast<const char*>(h + 4);
            if (!known_vr(vr)) return malformed(offset, "unknown VR in the file meta information");
            // No file meta element is a sequence, and GDCM's meta reader asserts on one.
            if (std::memcmp(vr, "SQ", 2) == 0) return malformed(offset, "a sequence in the file meta information");
            WVOL_RETURN_IF_ERROR(check_vr(offset, uint32_t(u16(h)) << 16 | u16(h + 2), vr));
            uint64_t header = 8;
            uint32_t length = u16(h + 6);
            if (long_vr(vr)) {
                WVOL_RETURN_IF_ERROR(read(offset, h, 12));
                header = 12;
                length = u32(h + 8);
            }
            if (length == kUndefined || offset + header + length > in_.size()) {
                return length == kUndefined ? malformed(offset, "undefined length in the file meta information")
                                            : truncated(offset);
            }
            if (u16(h + 2) == 0x0010) {
                if (length > 64) return malformed(offset, "TransferSyntaxUID longer than 64 bytes");
                syntax.resize(length);
                WVOL_RETURN_IF_ERROR(read(offset + header, syntax.data(), length));
                syntax = std::string(trim(syntax));
            }
            any = true;
            offset += header + length;
        }
        if (!any) return malformed(132, "no file meta information after the DICM magic");
        // GDCM asserts at the end of file right after the meta group.
        if (offset >= in_.size()) return malformed(offset, "no data set after the file meta information");
        if (syntax.empty()) return malformed(132, "no TransferSyntaxUID in the file meta information");
        if (syntax == "1.2.840.10008.1.2.1.99") {
            return unsupported("slice file " + file_ + " uses the Deflated Explicit VR transfer syntax, "
                               "which is not supported");
        }
        transfer_syntax = syntax;
        implicit_ = syntax == "1.2.840.10008.1.2";
        rle = syntax == "1.2.840.10008.1.2.5";
        big_ = syntax == "1.2.840.10008.1.2.2";
        native_syntax = implicit_ || big_ || syntax == "1.2.840.10008.1.2.1";
        return offset;
    }

    // Elements from `offset` up to `end`, or (in an item of undefined length) up to its
    // item delimiter; returns the offset after them.
    Result<uint64_t> elements(uint64_t offset, uint64_t end, int depth, bool until_delimiter) {
        while (until_delimiter || offset < end) {
            uint8_t h[12];
            if (offset + 8 > end) return truncated(offset);
            WVOL_RETURN_IF_ERROR(read(offset, h, 8));
            const uint32_t tag = uint32_t(u16(h)) << 16 | u16(h + 2);
            if (tag == kItemEnd && until_delimiter) return delimiter(offset, h);
            if (tag >> 16 == 0xfffe) return malformed(offset, "item tag outside a sequence");
            if (tag >> 16 == 0x0002) return malformed(offset, "file meta element in the data set");
            // GDCM decodes the first; the fragments kept here must be its.
            if (tag == kPixelDataTag && depth == 0 && std::exchange(pixel_data_seen_, true))
                return malformed(offset, "a second Pixel Data element");
            uint64_t header = 8;
            uint32_t length = 0;
            bool sequence_vr = false, bytes_vr = false;
            if (implicit_) {
                length = u32(h + 4);
            } else {
                const char* vr = reinterpret_cast<const char*>(h + 4);
                if (!known_vr(vr)) return malformed(offset, "unknown VR");
                WVOL_RETURN_IF_ERROR(check_vr(offset, tag, vr));
                sequence_vr = std::memcmp(vr, "SQ", 2) == 0 || std::memcmp(vr, "UN", 2) == 0;
                bytes_vr = std::memcmp(vr, "OB", 2) == 0 || std::memcmp(vr, "OW", 2) == 0;
                if (long_vr(vr)) {
                    if (offset + 12 > end) return truncated(offset);
                    WVOL_RETURN_IF_ERROR(read(offset, h, 12));
                    header = 12;
                    length = u32(h + 8);
                } else {
                    length = u16(h + 6);
                }
            }
            const uint64_t value = offset + header;
            if (length == kUndefined) {
                Result<uint64_t> after = uint64_t(0);
                if (tag == kPixelDataTag && (implicit_ || bytes_vr)) {
                    after = fragments(value, end, depth == 0);
                } else if (implicit_ || sequence_vr) {
                    // A UN of undefined length holds Implicit VR items (CP-246).
                    const bool was_implicit = implicit_;
                    if (!implicit_ && !std::memcmp(h + 4, "UN", 2)) implicit_ = true;
                    after = items(value, end, depth + 1, true);
                    implicit_ = was_implicit;
                } else {
                    return malformed(offset, "undefined length on an element that is not a sequence");
                }
                if (!after.ok()) return after.status();
                offset = *after;
                continue;
            }
            if (value + length > end) return truncated(offset);
            if (tag == kPixelDataTag && depth == 0) {
                native_pixels = NativePixels{value, length, !implicit_ && !std::memcmp(h + 4, "OW", 2)};
            }
            // An SQ holds items; GDCM also reads an implicit or UN value that starts with
            // an item tag as a sequence.
            bool holds_items = !implicit_ && !std::memcmp(h + 4, "SQ", 2);
            if (!holds_items && length >= 8 && (implicit_ || sequence_vr)) {
                uint8_t first[4];
                WVOL_RETURN_IF_ERROR(read(value, first, 4));
                holds_items = u16(first) == 0xfffe && u16(first + 2) == 0xe000;
            }
            if (holds_items && length > 0) {
                auto after = items(value, value + length, depth + 1, false);
                if (!after.ok()) return after.status();
            }
            offset = value + length;
        }
        if (offset != end) return malformed(offset, "elements overrun their container");
        return offset;
    }

    // Items of a sequence, up to `end` or (undefined length) its sequence delimiter.
    Result<uint64_t> items(uint64_t offset, uint64_t end, int depth, bool until_delimiter) {
        if (depth > kMaxDepth) {
            return malformed(offset, "sequences nested deeper than " + std::to_string(kMaxDepth));
        }
        while (until_delimiter || offset < end) {
            uint8_t h[8];
            if (offset + 8 > end) return truncated(offset);
            WVOL_RETURN_IF_ERROR(read(offset, h, 8));
            const uint32_t tag = uint32_t(u16(h)) << 16 | u16(h + 2);
            const uint32_t length = u32(h + 4);
            if (tag == kSequenceEnd && until_delimiter) return delimiter(offset, h);
            if (tag != kItem) return malformed(offset, "a sequence holds something other than items");
            Result<uint64_t> after = uint64_t(0);
            if (length == kUndefined) {
                after = elements(offset + 8, end, depth, true);
            } else {
                if (offset + 8 + length > end) return truncated(offset);
                after = elements(offset + 8, offset + 8 + length, depth, false);
            }
            if (!after.ok()) return after.status();
            offset = *after;
        }
        if (offset != end) return malformed(offset, "items overrun their sequence");
        return offset;
    }

    // The offset after an item or sequence delimiter, whose length must be 0: GDCM reads
    // any other as the length of a value to allocate.
    Result<uint64_t> delimiter(uint64_t offset, const uint8_t* h) const {
        if (u32(h + 4) != 0) return malformed(offset, "a delimiter with a nonzero length");
        return offset + 8;
    }

    // Encapsulated pixel data: items of defined length up to the sequence delimiter.
    Result<uint64_t> fragments(uint64_t offset, uint64_t end, bool keep) {
        for (;;) {
            uint8_t h[8];
            if (offset + 8 > end) return truncated(offset);
            WVOL_RETURN_IF_ERROR(read(offset, h, 8));
            const uint32_t tag = uint32_t(u16(h)) << 16 | u16(h + 2);
            const uint32_t length = u32(h + 4);
            if (tag == kSequenceEnd) return delimiter(offset, h);
            if (tag != kItem || length == kUndefined) {
                return malformed(offset, "encapsulated pixel data holds something other than fragments");
            }
            if (offset + 8 + length > end) return truncated(offset);
            if (keep) pixel_fragments.emplace_back(offset + 8, length);
            offset += 8 + length;
        }
    }

    detail::InputFile& in_;
    const std::string& file_;
    bool implicit_ = false, big_ = false;
    bool pixel_data_seen_ = false;  // in the data set, not in nested items

public:
    // Found by run(): RLE Lossless, and the encapsulated pixel data's items (offset and
    // length), basic offset table first; those of the data set, not of nested items
    // such as an icon.
    bool rle = false;
    std::string transfer_syntax;
    std::vector<std::pair<uint64_t, uint32_t>> pixel_fragments;
    // Native (uncompressed) syntaxes: Implicit or Explicit VR Little Endian, Explicit VR Big
    // Endian; and the data set's Pixel Data when it has a defined length.
    bool native_syntax = false;
    std::optional<NativePixels> native_pixels;
    bool big_endian() const { return big_; }
};

// The slice in `path`, or nullopt with `skip_reason` set for a file that is not a
// single image slice we can skip (not DICOM, a DICOMDIR, no image in it).
Result<std::optional<Slice>> scan_file(const std::string& path, const std::string& file,
                                       std::string& skip_reason) {
    detail::InputFile in;
    WVOL_RETURN_IF_ERROR(in.open(path, "slice file " + file));
    StructureCheck structure(in, file);
    auto part10 = structure.run();
    if (!part10.ok()) return part10.status();
    if (!*part10) {
        skip_reason = "not a DICOM file (no DICM magic after a 128-byte preamble)";
        return std::optional<Slice>();
    }
    gdcm::Reader reader;
    reader.SetFileName(path.c_str());
    // The header only: the pixels are decoded later, one slice at a time.
    if (!reader.ReadUpToTag(kPixelData)) {
        return corrupt("GDCM cannot parse the header of slice file " + file);
    }
    const gdcm::File& f = reader.GetFile();
    Attributes meta(f.GetHeader(), file);
    if (meta.text(kMediaStorageClass) == kDicomdirClass) {
        skip_reason = "a DICOMDIR (an index of files, not an image)";
        return std::optional<Slice>();
    }
    Attributes a(f.GetDataSet(), file);
    if (!a.has(kRows) && !a.has(kColumns)) {
        skip_reason = "DICOM without an image (no Rows and Columns)";
        return std::optional<Slice>();
    }

    Slice s;
    s.file = file;
    s.path = path;
    s.rle = structure.rle;
    s.transfer_syntax = structure.transfer_syntax;
    s.fragments = std::move(structure.pixel_fragments);
    s.native_syntax = structure.native_syntax;
    s.big_endian = structure.big_endian();
    s.native = structure.native_pixels;
    auto frames = a.integer(kNumberOfFrames);
    if (!frames.ok()) return frames.status();
    if (*frames && **frames > 1) {
        return unsupported(a.where() + "is a multi-frame image (" + std::to_string(**frames) +
                           " frames): multi-frame DICOM is not supported, only series of "
                           "single-frame slices");
    }
    auto rows = a.required_us(kRows);
    if (!rows.ok()) return rows.status();
    auto columns = a.required_us(kColumns);
    if (!columns.ok()) return columns.status();
    if (*rows == 0 || *columns == 0) {
        return corrupt(a.where() + "has Rows " + std::to_string(*rows) + " and Columns " +
                       std::to_string(*columns) + " (both must be at least 1)");
    }
    s.rows = *rows;
    s.columns = *columns;

    auto samples = a.us(kSamplesPerPixel);
    if (!samples.ok()) return samples.status();
    if (*samples && **samples != 1) {
        return unsupported(a.where() + "has SamplesPerPixel " + std::to_string(**samples) +
                           " (colour): only single-sample (grey) images are supported");
    }
    // Grey values only: a palette's indices are no modality values.
    if (auto photometric = a.text(kPhotometric);
        photometric && *photometric != "MONOCHROME1" && *photometric != "MONOCHROME2") {
        return unsupported(a.where() + "has PhotometricInterpretation " + quote(*photometric) +
                           ": only MONOCHROME1 and MONOCHROME2 are supported");
    }
    auto allocated = a.required_us(kBitsAllocated);
    if (!allocated.ok()) return allocated.status();
    if (*allocated != 8 && *allocated != 16) {
        return unsupported(a.where() + "has BitsAllocated " + std::to_string(*allocated) +
                           ": only 8 and 16 are supported");
    }
    auto stored = a.us(kBitsStored);
    if (!stored.ok()) return stored.status();
    const uint16_t bits_stored = stored->value_or(*allocated);
    if (bits_stored == 0 || bits_stored > *allocated) {
        return corrupt(a.where() + "has BitsStored " + std::to_string(bits_stored) +
                       " with BitsAllocated " + std::to_string(*allocated));
    }
    auto high = a.us(kHighBit);
    if (!high.ok()) return high.status();
    const uint16_t high_bit = high->value_or(uint16_t(bits_stored - 1));
    if (high_bit != bits_stored - 1) {
        return unsupported(a.where() + "has HighBit " + std::to_string(high_bit) +
                           " with BitsStored " + std::to_string(bits_stored) +
                           ": only HighBit = BitsStored - 1 is supported");
    }
    auto representation = a.required_us(kPixelRepresentation);
    if (!representation.ok()) return representation.status();
    if (*representation > 1) {
        return corrupt(a.where() + "has PixelRepresentation " + std::to_string(*representation) +
                       " (0 unsigned or 1 signed)");
    }
    s.pixels = PixelLayout{*allocated, bits_stored, high_bit, *representation == 1};

    auto position = a.decimals<3>(kPosition);
    if (!position.ok()) return position.status();
    s.position = *position;
    auto orientation = a.decimals<6>(kOrientation);
    if (!orientation.ok()) return orientation.status();
    s.orientation = *orientation;
    auto spacing = a.decimals<2>(kPixelSpacing);
    if (!spacing.ok()) return spacing.status();
    if (*spacing && !((**spacing)[0] > 0 && (**spacing)[1] > 0)) {
        return a.bad(kPixelSpacing, "spacings must be positive");
    }
    s.pixel_spacing = *spacing;
    auto thickness = a.decimal(kSliceThickness);
    if (!thickness.ok()) return thickness.status();
    if (*thickness && **thickness > 0) s.slice_thickness = *thickness;
    auto between = a.decimal(kSpacingBetweenSlices);
    if (!between.ok()) return between.status();
    if (*between && **between > 0) s.spacing_between = *between;
    auto instance = a.integer(kInstanceNumber);
    if (!instance.ok()) return instance.status();
    s.instance = *instance;

    auto slope = a.decimal(kRescaleSlope);
    if (!slope.ok()) return slope.status();
    auto intercept = a.decimal(kRescaleIntercept);
    if (!intercept.ok()) return intercept.status();
    s.slope = slope->value_or(1.0);
    s.intercept = intercept->value_or(0.0);
    if (s.slope == 0) return a.bad(kRescaleSlope, "0 maps every voxel to the intercept");

    s.series_uid = a.text(kSeriesUid).value_or("");
    s.series_description = a.text(kSeriesDescription).value_or("");
    return std::optional<Slice>(std::move(s));
}

std::string series_name(const std::string& uid) {
    return uid.empty() ? std::string("(no SeriesInstanceUID)") : uid;
}

// "1.2.3 (40 slices, "CT HEAD"), 1.2.4 (1 slice)"
std::string series_listing(const std::map<std::string, std::vector<Slice>>& series) {
    std::string out;
    for (const auto& [uid, slices] : series) {
        if (!out.empty()) out += ", ";
        out += series_name(uid) + " (" + std::to_string(slices.size()) +
               (slices.size() == 1 ? " slice" : " slices");
        if (!slices.front().series_description.empty()) {
            out += ", " + quote(slices.front().series_description);
        }
        out += ")";
    }
    return out;
}

// Every slice must share the first one's grid, orientation and pixel format.
Status check_agreement(const std::vector<Slice>& slices) {
    const Slice& first = slices.front();
    auto differs = [&](const Slice& s, const char* field, const std::string& a,
                       const std::string& b) {
        return Status(ErrorCode::kUnsupported,
                      "slices of one series differ in " + std::string(field) + ": " + a +
                          " in " + first.file + ", " + b + " in " + s.file);
    };
    auto values = [](const auto& v, size_t n) {
        std::string out;
        // Appended piecewise: `"\\" + std::string` trips GCC 12's -Wrestrict false positive.
        for (size_t i = 0; i < n; ++i) {
            if (i) out += '\\';
            out += number(v[i]);
        }
        return out;
    };
    for (const Slice& s : slices) {
        if (s.rows != first.rows) {
            return differs(s, "Rows", std::to_string(first.rows), std::to_string(s.rows));
        }
        if (s.columns != first.columns) {
            return differs(s, "Columns", std::to_string(first.columns), std::to_string(s.columns));
        }
        if (!(s.pixels == first.pixels)) {
            return differs(s, "pixel format (BitsAllocated/BitsStored/HighBit, PixelRepresentation)",
                           first.pixels.text(), s.pixels.text());
        }
        for (const Field* f : {&kOrientation, &kPixelSpacing}) {
            const bool here = f == &kOrientation ? s.orientation.has_value() : s.pixel_spacing.has_value();
            const bool there = f == &kOrientation ? first.orientation.has_value()
                                                  : first.pixel_spacing.has_value();
            if (here != there) {
                return corrupt(std::string(f->name) + " is missing in slice file " +
                               (here ? first.file : s.file) + " but present in " +
                               (here ? s.file : first.file));
            }
        }
        if (s.orientation) {
            for (int i = 0; i < 6; ++i) {
                if (std::fabs((*s.orientation)[i] - (*first.orientation)[i]) > kOrientationTolerance) {
                    return differs(s, kOrientation.name, values(*first.orientation, 6),
                                   values(*s.orientation, 6));
                }
            }
        }
        if (s.pixel_spacing) {
            for (int i = 0; i < 2; ++i) {
                const double a = (*first.pixel_spacing)[i], b = (*s.pixel_spacing)[i];
                if (std::fabs(a - b) > kSpacingTolerance * std::max(a, b)) {
                    return differs(s, kPixelSpacing.name, values(*first.pixel_spacing, 2),
                                   values(*s.pixel_spacing, 2));
                }
            }
        }
    }
    return Status::Ok();
}

// Unit row and column directions from ImageOrientationPatient.
Result<std::array<Vec3, 2>> axes(const Slice& s) {
    const auto& o = *s.orientation;
    Vec3 row{o[0], o[1], o[2]}, col{o[3], o[4], o[5]};
    const double lr = std::sqrt(dot(row, row)), lc = std::sqrt(dot(col, col));
    if (!(std::fabs(lr - 1) < 0.01 && std::fabs(lc - 1) < 0.01) ||
        std::fabs(dot(row, col)) > 0.01) {
        return corrupt("slice file " + s.file + " has a bad ImageOrientationPatient: " +
                       "its row and column directions are not orthogonal unit vectors");
    }
    for (auto& v : row) v /= lr;
    for (auto& v : col) v /= lc;
    return std::array<Vec3, 2>{row, col};
}

// Sorts the slices, sets the volume's geometry and fills the report's gaps and warnings.
Status arrange(std::vector<Slice>& slices, Volume& v, DicomReport& report) {
    const Slice& first = slices.front();
    if (first.pixel_spacing) {
        v.spacing[0] = (*first.pixel_spacing)[1];
        v.spacing[1] = (*first.pixel_spacing)[0];
    } else {
        report.warnings.push_back("no PixelSpacing: x and y spacing set to 1 mm");
    }
    Vec3 row{1, 0, 0}, col{0, 1, 0};
    if (first.orientation) {
        auto a = axes(first);
        if (!a.ok()) return a.status();
        row = (*a)[0];
        col = (*a)[1];
    }
    Vec3 normal = cross(row, col);

    // A spacing from the headers, for when positions cannot give one.
    auto declared_spacing = [&]() {
        if (first.spacing_between) return *first.spacing_between;
        if (first.slice_thickness) return *first.slice_thickness;
        report.warnings.push_back("no SpacingBetweenSlices or SliceThickness: z spacing set to 1 mm");
        return 1.0;
    };

    const size_t with_geometry = size_t(std::count_if(slices.begin(), slices.end(), [](const Slice& s) {
        return s.position && s.orientation;
    }));
    if (with_geometry != 0 && with_geometry != slices.size()) {
        const auto lacking = std::find_if(slices.begin(), slices.end(), [](const Slice& s) {
            return !(s.position && s.orientation);
        });
        return corrupt(std::string(lacking->position ? kOrientation.name : kPosition.name) +
                       " is missing in slice file " + lacking->file + " but " +
                       std::to_string(with_geometry) + " of the " +
                       std::to_string(slices.size()) + " slices have positions");
    }

    if (with_geometry == 0) {
        // Without positions only the instance numbers can order the slices, and only the
        // header can say how far apart they are.
        if (slices.size() > 1) {
            for (Slice& s : slices) {
                if (!s.instance) {
                    return corrupt("slice file " + s.file + " has neither ImagePositionPatient " +
                                   "nor InstanceNumber: the slices cannot be ordered");
                }
                s.key = double(*s.instance);
            }
            std::stable_sort(slices.begin(), slices.end(),
                             [](const Slice& a, const Slice& b) { return a.key < b.key; });
            for (size_t i = 1; i < slices.size(); ++i) {
                if (slices[i].key == slices[i - 1].key) {
                    return corrupt("slice files " + slices[i - 1].file + " and " + slices[i].file +
                                   " have the same InstanceNumber and no ImagePositionPatient");
                }
            }
            report.warnings.push_back(
                "no ImagePositionPatient/ImageOrientationPatient: slices ordered by "
                "InstanceNumber, geometry from the header's spacing only");
        } else {
            report.warnings.push_back(
                "no ImagePositionPatient/ImageOrientationPatient: origin and direction unknown");
        }
        if (slices.front().position) {
            for (int i = 0; i < 3; ++i) v.origin[i] = (*slices.front().position)[i];
        }
        v.spacing[2] = declared_spacing();
    } else {
        for (Slice& s : slices) s.key = dot(*s.position, normal);
        std::stable_sort(slices.begin(), slices.end(),
                         [](const Slice& a, const Slice& b) { return a.key < b.key; });
        for (int i = 0; i < 3; ++i) v.origin[i] = (*slices.front().position)[i];
        const size_t n = slices.size();
        if (n == 1) {
            v.spacing[2] = declared_spacing();
        } else {
            std::vector<double> gaps(n - 1);
            for (size_t i = 0; i + 1 < n; ++i) {
                gaps[i] = slices[i + 1].key - slices[i].key;
                if (gaps[i] < kDuplicateGapMm) {
                    return corrupt("slice files " + slices[i].file + " and " + slices[i + 1].file +
                                   " are at the same position (" + number(slices[i].key) +
                                   " mm along the slice normal)");
                }
            }
            report.min_gap = *std::min_element(gaps.begin(), gaps.end());
            report.max_gap = *std::max_element(gaps.begin(), gaps.end());
            std::vector<double> sorted = gaps;
            std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
            const double median = sorted[sorted.size() / 2];
            const double span = slices.back().key - slices.front().key;
            v.spacing[2] = span / double(n - 1);
            for (size_t i = 0; i + 1 < n; ++i) {
                if (gaps[i] > 1.5 * median) {
                    const long missing = std::max(1L, std::lround(gaps[i] / median) - 1);
                    report.warnings.push_back(
                        "gap of " + number(gaps[i]) + " mm between slice files " + slices[i].file +
                        " and " + slices[i + 1].file + ", " + number(gaps[i] / median) +
                        " times the median gap of " + number(median) + " mm: " +
                        std::to_string(missing) + (missing == 1 ? " slice" : " slices") +
                        " missing?");
                }
            }
            if (report.max_gap - report.min_gap > 0.01 * median) {
                report.warnings.push_back("uneven slice spacing: gaps from " +
                                          number(report.min_gap) + " to " +
                                          number(report.max_gap) + " mm (median " +
                                          number(median) + "); z spacing is their mean, " +
                                          number(v.spacing[2]) + " mm");
            }
            // Positions that wander across the slice plane (a tilted gantry) make a
            // sheared volume, which a grid with the normal as z axis only approximates.
            double drift = 0;
            for (const Slice& s : slices) {
                Vec3 d;
                for (int i = 0; i < 3; ++i) {
                    d[i] = (*s.position)[i] - (*slices.front().position)[i] - (s.key - slices.front().key) * normal[i];
                }
                drift = std::max(drift, std::sqrt(dot(d, d)));
            }
            if (drift > 0.5 * std::min(v.spacing[0], v.spacing[1])) {
                report.warnings.push_back(
                    "slice positions drift up to " + number(drift) +
                    " mm across the slice plane (tilted gantry?): the volume is not sheared "
                    "to follow them");
            }
        }
    }
    // + 0.0 turns the -0 of a cross product into 0, which headers then print as such.
    for (int r = 0; r < 3; ++r) {
        v.direction[3 * r + 0] = row[r] + 0.0;
        v.direction[3 * r + 1] = col[r] + 0.0;
        v.direction[3 * r + 2] = normal[r] + 0.0;
    }
    return Status::Ok();
}

// PackBits runs of one RLE segment into `plane` (every `stride`th byte), which must fill.
bool unpack_segment(const uint8_t* in, size_t size, char* plane, size_t count, size_t stride) {
    size_t i = 0, n = 0;
    while (n < count && i < size) {
        const int8_t control = int8_t(in[i++]);
        if (control >= 0) {
            const size_t literal = size_t(control) + 1;
            if (literal > size - i) return false;
            const size_t run = std::min(literal, count - n);
            for (size_t k = 0; k < run; ++k) plane[(n + k) * stride] = char(in[i + k]);
            i += literal;
            n += run;
        } else if (control != -128) {
            if (i == size) return false;
            const size_t run = std::min<size_t>(size_t(1 - control), count - n);
            for (size_t k = 0; k < run; ++k) plane[(n + k) * stride] = char(in[i]);
            ++i;
            n += run;
        }
    }
    return n == count;
}

// RLE Lossless (PS3.5 Annex G), decoded here: GDCM's decoder crashes on damaged
// segment tables. Segments hold the bytes of each sample, most significant first.
Status decode_rle(const Slice& s, std::vector<char>& buffer) {
    const std::string what = "RLE pixel data of slice file " + s.file;
    if (s.fragments.size() < 2) return corrupt(what + " has no fragment after the offset table");
    uint64_t total = 0;
    for (size_t i = 1; i < s.fragments.size(); ++i) total += s.fragments[i].second;
    std::vector<uint8_t> data;
    try {
        data.resize(size_t(total));
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "cannot allocate memory for the " + what);
    }
    detail::InputFile in;
    WVOL_RETURN_IF_ERROR(in.open(s.path, "slice file " + s.file));
    size_t at = 0;
    for (size_t i = 1; i < s.fragments.size(); ++i) {
        auto got = in.read_at(s.fragments[i].first, data.data() + at, s.fragments[i].second);
        if (!got.ok()) return got.status();
        if (*got != s.fragments[i].second) return Status(ErrorCode::kTruncated, what + " is cut short");
        at += *got;
    }
    auto le32 = [&](size_t offset) {
        return uint32_t(data[offset]) | uint32_t(data[offset + 1]) << 8 |
               uint32_t(data[offset + 2]) << 16 | uint32_t(data[offset + 3]) << 24;
    };
    if (data.size() < 64) return corrupt(what + " is shorter than its 64-byte header");
    const size_t width = s.pixels.bits_allocated / 8;
    const uint32_t segments = le32(0);
    if (segments != width) {
        return corrupt(what + " has " + std::to_string(segments) + " segments, BitsAllocated " +
                       std::to_string(s.pixels.bits_allocated) + " needs " + std::to_string(width));
    }
    const size_t pixels = size_t(s.rows) * s.columns;
    for (uint32_t k = 0; k < segments; ++k) {
        const uint64_t start = le32(4 + 4 * k);
        const uint64_t end = k + 1 < segments ? le32(8 + 4 * k) : data.size();
        if (start < 64 || start > end || end > data.size()) {
            return corrupt(what + " has a bad offset for segment " + std::to_string(k + 1));
        }
        // Little-endian words: the first (most significant) segment fills the high bytes.
        char* plane = buffer.data() + (width - 1 - k);
        if (!unpack_segment(data.data() + start, size_t(end - start), plane, pixels, width)) {
            return corrupt(what + ": segment " + std::to_string(k + 1) +
                           " decodes to fewer bytes than Rows x Columns");
        }
    }
    return Status::Ok();
}

// GDCM's JPEG, JPEG-LS and JPEG 2000 paths assert when the stream's image is larger
// than Rows x Columns says, so the stream's own header is read first and must agree.
Status check_compressed_header(const Slice& s) {
    const std::string& ts = s.transfer_syntax;
    const bool jpeg = ts.rfind("1.2.840.10008.1.2.4.", 0) == 0;
    const int kind = !jpeg ? 0 : ts == "1.2.840.10008.1.2.4.90" || ts == "1.2.840.10008.1.2.4.91" ? 2 : 1;
    const bool known_jpeg = ts == "1.2.840.10008.1.2.4.50" || ts == "1.2.840.10008.1.2.4.51" ||
                            ts == "1.2.840.10008.1.2.4.57" || ts == "1.2.840.10008.1.2.4.70" ||
                            ts == "1.2.840.10008.1.2.4.80" || ts == "1.2.840.10008.1.2.4.81";
    if (kind == 0 || (kind == 1 && !known_jpeg)) {
        return unsupported("slice file " + s.file + " uses the compressed transfer syntax " + ts +
                           ", which is not supported (JPEG, JPEG-LS, JPEG 2000 and RLE are)");
    }
    const std::string what = "compressed pixel data of slice file " + s.file;
    if (s.fragments.size() < 2) return corrupt(what + " has no fragment after the offset table");
    std::vector<uint8_t> head(std::min<size_t>(s.fragments[1].second, size_t(1) << 16));
    detail::InputFile in;
    WVOL_RETURN_IF_ERROR(in.open(s.path, "slice file " + s.file));
    auto got = in.read_at(s.fragments[1].first, head.data(), head.size());
    if (!got.ok()) return got.status();
    head.resize(*got);
    auto be16 = [&](size_t i) { return uint32_t(head[i]) << 8 | head[i + 1]; };
    auto be32 = [&](size_t i) { return be16(i) << 16 | be16(i + 2); };
    uint64_t width = 0, height = 0, components = 0, precision = 0;
    if (kind == 2) {
        // A J2K codestream: SOC, then SIZ with the image and tile sizes.
        if (head.size() < 43 || be16(0) != 0xff4f || be16(2) != 0xff51) {
            return corrupt(what + " is not a JPEG 2000 codestream (no SOC and SIZ markers)");
        }
        width = uint64_t(be32(8)) - std::min<uint32_t>(be32(8), be32(16));
        height = uint64_t(be32(12)) - std::min<uint32_t>(be32(12), be32(20));
        components = be16(40);
        precision = (head[42] & 0x7f) + 1u;
    } else {
        // JPEG and JPEG-LS: marker segments from SOI to the start of scan, with nothing
        // between them (GDCM asserts on any warning libjpeg gives about the header).
        if (head.size() < 4 || be16(0) != 0xffd8) return corrupt(what + " does not start with a JPEG SOI marker");
        bool have_frame = false;
        for (size_t i = 2;;) {
            if (i >= head.size() || head[i] != 0xff) {
                return corrupt(what + " has stray bytes between JPEG markers");
            }
            while (i < head.size() && head[i] == 0xff) ++i;  // fill bytes
            if (i + 3 > head.size()) return corrupt(what + " has no JPEG start of scan in its first 64 KiB");
            const uint8_t marker = head[i];
            if (marker == 0xda) break;
            if (marker == 0x01 || (marker >= 0xd0 && marker <= 0xd7)) {  // no length field
                ++i;
                continue;
            }
            if (marker == 0x00 || marker == 0xd8 || marker == 0xd9) {
                return corrupt(what + " has a misplaced JPEG marker before its scan");
            }
            const size_t length = be16(i + 1);
            if (length < 2 || i + 1 + length > head.size()) return corrupt(what + " has a cut JPEG marker segment");
            const bool frame = (marker >= 0xc0 && marker <= 0xcf && marker != 0xc4 && marker != 0xc8 &&
                                marker != 0xcc) || marker == 0xf7;
            if (frame) {
                if (have_frame || length < 8) return corrupt(what + " has a bad or second JPEG frame header");
                precision = head[i + 3];
                height = be16(i + 4);
                width = be16(i + 6);
                components = head[i + 8];
                have_frame = true;
            }
            if (marker == 0xe0 && length >= 8 && std::memcmp(&head[i + 3], "JFIF\0", 5) == 0 &&
                head[i + 8] != 1) {
                return corrupt(what + " has a JFIF marker of an unknown major version");
            }
            i += 1 + length;
        }
        if (!have_frame) return corrupt(what + " has no JPEG frame header before its scan");
    }
    const uint64_t bytes_per_sample = (precision + 7) / 8;
    if (width != s.columns || height != s.rows || components != 1 ||
        bytes_per_sample != s.pixels.bits_allocated / 8u) {
        return corrupt(what + " holds a " + std::to_string(width) + "x" + std::to_string(height) +
                       " image of " + std::to_string(components) + " components at " +
                       std::to_string(precision) + " bits, the header says " +
                       std::to_string(s.columns) + "x" + std::to_string(s.rows) + ", 1 sample, " +
                       std::to_string(s.pixels.bits_allocated) + " bits allocated");
    }
    return Status::Ok();
}

// Native pixel data is read here, not through GDCM's raw codec, which asserts on legal
// layouts it does not expect (8 bits allocated with fewer stored: dicom_fuzzer).
Status read_native(const Slice& s, std::vector<char>& buffer) {
    if (!s.native_syntax) {
        return corrupt("slice file " + s.file + " has the compressed transfer syntax " + s.transfer_syntax +
                       " but its pixel data is not encapsulated");
    }
    if (!s.native) return corrupt("slice file " + s.file + " has no pixel data");
    if (s.big_endian && s.pixels.bits_allocated == 8 && s.native->words) {
        // Two samples to a word, byte-swapped: a corner of a retired syntax, not worth a code path.
        return unsupported("slice file " + s.file + " has 8-bit pixels in OW words in Explicit VR Big Endian");
    }
    const size_t bytes = size_t(s.rows) * s.columns * (s.pixels.bits_allocated / 8);
    if (s.native->length < bytes) {
        return Status(ErrorCode::kTruncated, "slice file " + s.file + " has " + std::to_string(s.native->length) +
                                                 " bytes of pixel data, Rows x Columns need " + std::to_string(bytes));
    }
    detail::InputFile in;
    WVOL_RETURN_IF_ERROR(in.open(s.path, "slice file " + s.file));
    auto got = in.read_at(s.native->offset, buffer.data(), bytes);
    if (!got.ok()) return got.status();
    if (*got != bytes) return Status(ErrorCode::kTruncated, "slice file " + s.file + " ends within its pixel data");
    if (s.big_endian && s.pixels.bits_allocated == 16) {
        for (size_t i = 0; i + 1 < bytes; i += 2) std::swap(buffer[i], buffer[i + 1]);
    }
    return Status::Ok();
}

// GDCM decodes the compressed transfer syntaxes other than RLE.
Status decode_with_gdcm(const Slice& s, std::vector<char>& buffer) {
    gdcm::ImageReader reader;
    reader.SetFileName(s.path.c_str());
    if (!reader.Read()) return corrupt("GDCM cannot read the image in slice file " + s.file);
    const gdcm::Image& image = reader.GetImage();
    const char* syntax = reader.GetFile().GetHeader().GetDataSetTransferSyntax().GetString();
    const std::string in_syntax = std::string(" (transfer syntax ") + (syntax ? syntax : "unknown") + ")";
    const unsigned* dims = image.GetDimensions();
    const unsigned ndims = image.GetNumberOfDimensions();
    if (ndims < 2 || ndims > 3 || (ndims == 3 && dims[2] != 1) || dims[0] != s.columns ||
        dims[1] != s.rows) {
        return corrupt("GDCM reads slice file " + s.file + " as an image of other dimensions " +
                       "than its Rows and Columns");
    }
    const size_t bytes = size_t(s.rows) * s.columns * (s.pixels.bits_allocated / 8);
    if (image.GetBufferLength() != bytes) {
        return corrupt("slice file " + s.file + " decodes to " +
                       std::to_string(image.GetBufferLength()) + " bytes, Rows x Columns need " +
                       std::to_string(bytes) + in_syntax);
    }
    // Raw pixel data shorter than the image: GDCM would read past it or fail vaguely.
    const gdcm::DataSet& ds = reader.GetFile().GetDataSet();
    if (!ds.FindDataElement(kPixelData)) return corrupt("slice file " + s.file + " has no pixel data");
    if (const gdcm::ByteValue* bv = ds.GetDataElement(kPixelData).GetByteValue();
        bv && bv->GetLength() < bytes) {
        return Status(ErrorCode::kTruncated,
                      "slice file " + s.file + " has " + std::to_string(bv->GetLength()) +
                          " bytes of pixel data, Rows x Columns need " + std::to_string(bytes));
    }
    if (!image.GetBuffer(buffer.data())) {
        return corrupt("GDCM cannot decode the pixel data of slice file " + s.file + in_syntax);
    }
    return Status::Ok();
}

// GDCM's JPEG, JPEG-LS and JPEG 2000 codecs still crash on some damaged streams that pass
// check_compressed_header (a JPEG 2000 header, found by dicom_fuzzer), so compressed
// slices are decoded in a child process: a crash, abort or hang there becomes an error
// naming the slice, and the caller's process never runs GDCM's codecs. The pixels come
// back through a shared mapping; the cost is one fork per compressed slice.
Status decode_with_gdcm_isolated(const Slice& s, std::vector<char>& buffer) {
    struct Reply {
        int code;
        char message[1000];
    };
    const size_t size = sizeof(Reply) + buffer.size();
    void* shared = ::mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    if (shared == MAP_FAILED) return Status(ErrorCode::kOutOfMemory, "cannot map memory to decode slice file " + s.file);
    struct Unmap {
        void* p;
        size_t n;
        ~Unmap() { ::munmap(p, n); }
    } unmap{shared, size};
    auto* reply = static_cast<Reply*>(shared);
    reply->code = -1;
    const pid_t pid = ::fork();
    if (pid < 0) return Status(ErrorCode::kOutOfMemory, "cannot fork to decode slice file " + s.file);
    // CharLS spent 19 s on a damaged 8 x 6 JPEG-LS slice of 572 bytes (dicom_fuzzer), so the
    // child gets 2 s plus 1 s per million pixels, ample for a real slice's decode.
    const unsigned limit_s = unsigned(2 + uint64_t(s.rows) * s.columns / 1000000);
    if (pid == 0) {
        // The child dies by the signal itself: no sanitizer or fuzzer handler may report
        // GDCM's crash as ours, and a hang ends at the alarm.
        for (int sig : {SIGSEGV, SIGBUS, SIGABRT, SIGFPE, SIGILL, SIGALRM}) ::signal(sig, SIG_DFL);
        ::alarm(limit_s);
        std::vector<char> pixels(buffer.size());
        Status st = guarded(s.file, [&] { return decode_with_gdcm(s, pixels); });
        if (st.ok()) std::memcpy(reply + 1, pixels.data(), pixels.size());
        std::snprintf(reply->message, sizeof reply->message, "%s", st.message().c_str());
        reply->code = int(st.code());
        ::_exit(0);
    }
    int wstatus = 0;
    while (::waitpid(pid, &wstatus, 0) < 0 && errno == EINTR) {
    }
    if (WIFSIGNALED(wstatus) && WTERMSIG(wstatus) == SIGALRM)
        return corrupt("GDCM took over " + std::to_string(limit_s) + " s decoding the compressed pixel data of slice file " +
                       s.file + " (a damaged stream?)");
    if (WIFSIGNALED(wstatus) || !WIFEXITED(wstatus) || WEXITSTATUS(wstatus) != 0 || reply->code < 0) {
        const std::string how = WIFSIGNALED(wstatus) ? "signal " + std::to_string(WTERMSIG(wstatus)) : "an exit";
        return corrupt("GDCM failed (" + how + ") decoding the compressed pixel data of slice file " + s.file);
    }
    if (reply->code != 0) return Status(ErrorCode(reply->code), reply->message);
    std::memcpy(buffer.data(), reply + 1, buffer.size());
    return Status::Ok();
}

// Decodes one slice's pixels into `stage` (16-bit words, sign-extended where signed)
// and returns the stored values' range.
Result<std::pair<int32_t, int32_t>> decode_slice(const Slice& s, std::vector<char>& buffer,
                                                 uint16_t* stage) {
    if (s.rle) {
        WVOL_RETURN_IF_ERROR(decode_rle(s, buffer));
    } else if (s.fragments.empty()) {
        WVOL_RETURN_IF_ERROR(read_native(s, buffer));
    } else {
        WVOL_RETURN_IF_ERROR(check_compressed_header(s));
        WVOL_RETURN_IF_ERROR(decode_with_gdcm_isolated(s, buffer));
    }
    const size_t pixels = size_t(s.rows) * s.columns;
    const size_t width = s.pixels.bits_allocated / 8;

    // Bits above BitsStored may hold overlays; the stored value is the low bits.
    const uint32_t mask = (uint32_t(1) << s.pixels.bits_stored) - 1;
    const uint32_t sign = uint32_t(1) << (s.pixels.bits_stored - 1);
    int32_t lo = INT32_MAX, hi = INT32_MIN;
    for (size_t i = 0; i < pixels; ++i) {
        uint32_t raw;
        if (width == 1) {
            raw = uint8_t(buffer[i]);
        } else {
            uint16_t w;
            std::memcpy(&w, buffer.data() + 2 * i, 2);
            raw = w;
        }
        raw &= mask;
        const int32_t value = s.pixels.is_signed && (raw & sign) ? int32_t(raw) - int32_t(mask) - 1
                                                                 : int32_t(raw);
        lo = std::min(lo, value);
        hi = std::max(hi, value);
        stage[i] = uint16_t(value);  // the two's complement bits when negative
    }
    return std::pair<int32_t, int32_t>(lo, hi);
}

bool integral(double d) { return std::floor(d) == d && std::fabs(d) < 2147483648.0; }

Result<Volume> read_series(const std::string& directory, const DicomOptions& options,
                           const ReadLimits& limits, DicomReport& report) {
    std::error_code ec;
    const fs::file_status st = fs::status(directory, ec);
    if (ec) return detail::errno_status("cannot open the DICOM directory", ec.value());
    if (!fs::is_directory(st)) {
        return Status(ErrorCode::kInvalidArgument,
                      "not a directory: a DICOM series is read from the directory of its slices");
    }
    std::vector<std::string> names;
    fs::directory_iterator it(directory, ec);
    if (ec) return detail::errno_status("cannot list the DICOM directory", ec.value());
    for (; it != fs::directory_iterator(); it.increment(ec)) {
        if (ec) return detail::errno_status("cannot list the DICOM directory", ec.value());
        names.push_back(it->path().filename().string());
    }
    // Name order only makes the warnings and the choice among equal keys repeatable.
    std::sort(names.begin(), names.end());

    std::map<std::string, std::vector<Slice>> series;
    size_t skipped = 0;
    std::string first_skip;
    auto skip = [&](const std::string& name, const std::string& why) {
        ++skipped;
        if (first_skip.empty()) first_skip = name + ": " + why;
        if (skipped <= kMaxSkipWarnings) report.warnings.push_back("skipped " + name + ": " + why);
    };
    for (const std::string& name : names) {
        const std::string path = (fs::path(directory) / name).string();
        if (!fs::is_regular_file(path, ec)) {
            skip(name, fs::is_directory(path, ec) ? "a subdirectory (not searched)"
                                                  : "not a regular file");
            continue;
        }
        std::string reason;
        auto slice = guarded(name, [&] { return scan_file(path, name, reason); });
        if (!slice.ok()) return slice.status();
        if (!*slice) {
            skip(name, reason);
            continue;
        }
        series[(*slice)->series_uid].push_back(std::move(**slice));
    }
    if (skipped > kMaxSkipWarnings) {
        report.warnings.push_back("skipped " + std::to_string(skipped - kMaxSkipWarnings) +
                                  " more files that are not DICOM image slices");
    }
    if (series.empty()) {
        return corrupt("no DICOM image slices in the directory" +
                       (first_skip.empty() ? std::string(" (it is empty)")
                                           : " (" + std::to_string(skipped) +
                                                 (skipped == 1 ? " file" : " files") +
                                                 " skipped; " + first_skip + ")"));
    }

    std::vector<Slice>* chosen = nullptr;
    if (!options.series_uid.empty()) {
        auto found = series.find(options.series_uid);
        if (found == series.end()) {
            return Status(ErrorCode::kInvalidArgument,
                          "no series " + options.series_uid + " in the directory; it holds " +
                              series_listing(series));
        }
        chosen = &found->second;
    } else if (series.size() > 1) {
        return Status(ErrorCode::kInvalidArgument,
                      "the directory holds " + std::to_string(series.size()) +
                          " series: " + series_listing(series) +
                          "; choose one with --series UID");
    } else {
        chosen = &series.begin()->second;
    }
    std::vector<Slice>& slices = *chosen;
    report.series_uid = slices.front().series_uid;
    report.slices = slices.size();

    WVOL_RETURN_IF_ERROR(check_agreement(slices));
    const uint64_t sizes[3] = {slices.front().columns, slices.front().rows, slices.size()};
    // Stored values are staged as 16-bit words, then rescaled in place or widened to f32.
    auto staged_bytes = detail::checked_volume_bytes(sizes, VoxelType::kI16, limits);
    if (!staged_bytes.ok()) return staged_bytes.status();

    Volume v;
    v.dims = Dims{uint32_t(sizes[0]), uint32_t(sizes[1]), uint32_t(sizes[2])};
    WVOL_RETURN_IF_ERROR(arrange(slices, v, report));

    const size_t pixels = size_t(sizes[0]) * sizes[1];
    std::vector<char> buffer;
    try {
        buffer.resize(pixels * (slices.front().pixels.bits_allocated / 8));
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "cannot allocate a slice buffer");
    }
    WVOL_RETURN_IF_ERROR(detail::allocate(v.data, *staged_bytes));
    auto* stage = reinterpret_cast<uint16_t*>(v.data.data());
    bool fits_i16 = true;
    for (size_t k = 0; k < slices.size(); ++k) {
        const Slice& s = slices[k];
        auto range = guarded(s.file, [&] { return decode_slice(s, buffer, stage + k * pixels); });
        if (!range.ok()) return range.status();
        const double a = s.slope * range->first + s.intercept;
        const double b = s.slope * range->second + s.intercept;
        const double lo = std::min(a, b), hi = std::max(a, b);
        if (!(lo >= -FLT_MAX && hi <= FLT_MAX)) {
            return corrupt("slice file " + s.file + ": RescaleSlope " + number(s.slope) +
                           " and RescaleIntercept " + number(s.intercept) +
                           " take values beyond the float range");
        }
        fits_i16 = fits_i16 && integral(s.slope) && integral(s.intercept) && lo >= -32768 &&
                   hi <= 32767;
    }

    const bool is_signed = slices.front().pixels.is_signed;
    auto stored = [&](size_t i) {
        return is_signed ? int32_t(int16_t(stage[i])) : int32_t(stage[i]);
    };
    if (fits_i16) {
        v.type = VoxelType::kI16;
        for (size_t k = 0; k < slices.size(); ++k) {
            const int64_t slope = int64_t(slices[k].slope), intercept = int64_t(slices[k].intercept);
            for (size_t i = k * pixels; i < (k + 1) * pixels; ++i) {
                const int16_t out = int16_t(stored(i) * slope + intercept);
                std::memcpy(&stage[i], &out, 2);
            }
        }
        return v;
    }
    v.type = VoxelType::kF32;
    auto float_bytes = detail::checked_volume_bytes(sizes, VoxelType::kF32, limits);
    if (!float_bytes.ok()) return float_bytes.status();
    WVOL_RETURN_IF_ERROR(detail::allocate(v.data, *float_bytes));
    stage = reinterpret_cast<uint16_t*>(v.data.data());
    // Widened from the end so that no 16-bit word is overwritten before it is read.
    for (size_t k = slices.size(); k-- > 0;) {
        const double slope = slices[k].slope, intercept = slices[k].intercept;
        for (size_t i = (k + 1) * pixels; i-- > k * pixels;) {
            const float out = float(stored(i) * slope + intercept);
            std::memcpy(v.data.data() + 4 * i, &out, 4);
        }
    }
    return v;
}

}  // namespace

bool dicom_supported() { return true; }

Result<Volume> read_dicom_series(const std::string& directory, const DicomOptions& options,
                                 const ReadLimits& limits, DicomReport* report) {
    // GDCM prints its own warnings and errors to stderr; ours come back as values.
    static const bool quiet = [] {
        gdcm::Trace::WarningOff();
        gdcm::Trace::ErrorOff();
        gdcm::Trace::DebugOff();
        return true;
    }();
    (void)quiet;
    DicomReport local;
    DicomReport& r = report ? *report : local;
    r = DicomReport{};
    try {
        return read_series(directory, options, limits, r);
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "out of memory reading the DICOM series");
    } catch (const std::exception& e) {
        return corrupt(std::string("reading the DICOM series failed: ") + e.what());
    }
}

}  // namespace wvol::io

#else  // !WVOL_WITH_GDCM

namespace wvol::io {

bool dicom_supported() { return false; }

Result<Volume> read_dicom_series(const std::string&, const DicomOptions&, const ReadLimits&,
                                 DicomReport*) {
    return Status(ErrorCode::kUnsupported,
                  "this build has no DICOM support: install libgdcm-dev and reconfigure");
}

}  // namespace wvol::io

#endif
