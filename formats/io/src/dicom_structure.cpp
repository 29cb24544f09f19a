// The element structure walk that must pass before GDCM sees a file (dicom_structure.h).
#include "dicom_structure.h"

#include <gdcmDicts.h>
#include <gdcmGlobal.h>
#include <gdcmTag.h>
#include <gdcmVR.h>

#include <cstdio>
#include <set>

namespace wvol::io::detail::dicom {
namespace {

class StructureCheck {
public:
    StructureCheck(InputFile& in, const std::string& file, PixelStorage& storage)
        : in_(in), file_(file), storage_(storage) {}

    Result<bool> run() {
        auto part10 = has_part10_magic(in_);
        if (!part10.ok() || !*part10) return part10;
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
        return Status(ErrorCode::kTruncated,
                      "slice file " + file_ + " ends within the element at byte " + std::to_string(offset));
    }
    Status malformed(uint64_t offset, const std::string& why) const {
        return Status::Corrupt("slice file " + file_ + " is malformed at byte " + std::to_string(offset) +
                               ": " + why);
    }
    uint16_t u16(const uint8_t* p) const {
        return big_ ? uint16_t(p[0] << 8 | p[1]) : uint16_t(p[1] << 8 | p[0]);
    }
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
        for (const char* v : {"AE", "AS", "AT", "CS", "DA", "DS", "DT", "FL", "FD", "IS", "LO",
                              "LT", "PN", "SH", "SL", "SS", "ST", "TM", "UI", "UL", "US"}) {
            if (std::memcmp(vr, v, 2) == 0) return true;
        }
        return false;
    }

    // GDCM asserts when it reads an attribute whose VR in the file contradicts its
    // dictionary; such files are refused here (private and unknown tags are not checked).
    Status check_vr(uint64_t offset, uint32_t tag, const char* vr) const {
        if ((tag >> 16) % 2) return Status::Ok();
        const gdcm::Tag t(uint16_t(tag >> 16), uint16_t(tag));
        const gdcm::VR expected =
            gdcm::Global::GetInstance().GetDicts().GetPublicDict().GetDictEntry(t).GetVR();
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
            if (std::memcmp(vr, "SQ", 2) == 0)
                return malformed(offset, "a sequence in the file meta information");
            WVOL_RETURN_IF_ERROR(check_vr(offset, uint32_t(u16(h)) << 16 | u16(h + 2), vr));
            uint64_t header = 8;
            uint32_t length = u16(h + 6);
            if (long_vr(vr)) {
                WVOL_RETURN_IF_ERROR(read(offset, h, 12));
                header = 12;
                length = u32(h + 8);
            }
            if (length == kUndefined || offset + header + length > in_.size()) {
                return length == kUndefined
                           ? malformed(offset, "undefined length in the file meta information")
                           : truncated(offset);
            }
            if (u16(h + 2) == 0x0010) {
                if (length > 64) return malformed(offset, "TransferSyntaxUID longer than 64 bytes");
                syntax.resize(length);
                WVOL_RETURN_IF_ERROR(read(offset + header, syntax.data(), length));
                syntax = std::string(trim_padding(syntax));
            }
            any = true;
            offset += header + length;
        }
        if (!any) return malformed(132, "no file meta information after the DICM magic");
        // GDCM asserts at the end of file right after the meta group.
        if (offset >= in_.size()) return malformed(offset, "no data set after the file meta information");
        if (syntax.empty()) return malformed(132, "no TransferSyntaxUID in the file meta information");
        if (syntax == "1.2.840.10008.1.2.1.99") {
            return unsupported("slice file " + file_ +
                               " uses the Deflated Explicit VR transfer syntax, "
                               "which is not supported");
        }
        storage_.transfer_syntax = syntax;
        implicit_ = syntax == "1.2.840.10008.1.2";
        big_ = syntax == "1.2.840.10008.1.2.2";
        storage_.rle = syntax == "1.2.840.10008.1.2.5";
        storage_.big_endian = big_;
        storage_.native_syntax = implicit_ || big_ || syntax == "1.2.840.10008.1.2.1";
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
                storage_.native = NativePixels{value, length, !implicit_ && !std::memcmp(h + 4, "OW", 2)};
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
            if (keep) storage_.fragments.emplace_back(offset + 8, length);
            offset += 8 + length;
        }
    }

    InputFile& in_;
    const std::string& file_;
    PixelStorage& storage_;
    bool implicit_ = false, big_ = false;
    bool pixel_data_seen_ = false;  // in the data set, not in nested items
};

}  // namespace

Result<bool> check_structure(InputFile& in, const std::string& file, PixelStorage& storage) {
    StructureCheck check(in, file, storage);
    return check.run();
}

}  // namespace wvol::io::detail::dicom
