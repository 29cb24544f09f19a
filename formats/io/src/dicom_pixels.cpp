// One slice's pixels: native and RLE data read here, the rest through GDCM
// (dicom_pixels.h).
#include "dicom_pixels.h"

#include <algorithm>
#include <climits>
#include <cstring>
#include <new>

#include "dicom_gdcm.h"

namespace wvol::io::detail::dicom {
namespace {

// Native pixel data is read here, not through GDCM's raw codec, which asserts on legal
// layouts it does not expect (8 bits allocated with fewer stored: dicom_fuzzer).
Status read_native(const Slice& s, std::vector<char>& buffer) {
    if (!s.storage.native_syntax) {
        return Status::Corrupt("slice file " + s.file + " has the compressed transfer syntax " +
                               s.storage.transfer_syntax + " but its pixel data is not encapsulated");
    }
    if (!s.storage.native) return Status::Corrupt("slice file " + s.file + " has no pixel data");
    if (s.storage.big_endian && s.pixels.bits_allocated == 8 && s.storage.native->words) {
        // Two samples to a word, byte-swapped: a corner of a retired syntax, not worth a code path.
        return unsupported("slice file " + s.file +
                           " has 8-bit pixels in OW words in Explicit VR Big Endian");
    }
    const size_t bytes = size_t(s.rows) * s.columns * (s.pixels.bits_allocated / 8);
    if (s.storage.native->length < bytes) {
        return Status(ErrorCode::kTruncated,
                      "slice file " + s.file + " has " + std::to_string(s.storage.native->length) +
                          " bytes of pixel data, Rows x Columns need " + std::to_string(bytes));
    }
    InputFile in;
    WVOL_RETURN_IF_ERROR(in.open(s.path, "slice file " + s.file));
    auto got = in.read_at(s.storage.native->offset, buffer.data(), bytes);
    if (!got.ok()) return got.status();
    if (*got != bytes)
        return Status(ErrorCode::kTruncated, "slice file " + s.file + " ends within its pixel data");
    if (s.storage.big_endian && s.pixels.bits_allocated == 16) {
        for (size_t i = 0; i + 1 < bytes; i += 2) std::swap(buffer[i], buffer[i + 1]);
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
    if (s.storage.fragments.size() < 2)
        return Status::Corrupt(what + " has no fragment after the offset table");
    uint64_t total = 0;
    for (size_t i = 1; i < s.storage.fragments.size(); ++i) total += s.storage.fragments[i].second;
    std::vector<uint8_t> data;
    try {
        data.resize(size_t(total));
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "cannot allocate memory for the " + what);
    }
    InputFile in;
    WVOL_RETURN_IF_ERROR(in.open(s.path, "slice file " + s.file));
    size_t at = 0;
    for (size_t i = 1; i < s.storage.fragments.size(); ++i) {
        auto got = in.read_at(s.storage.fragments[i].first, data.data() + at, s.storage.fragments[i].second);
        if (!got.ok()) return got.status();
        if (*got != s.storage.fragments[i].second)
            return Status(ErrorCode::kTruncated, what + " is cut short");
        at += *got;
    }
    auto le32 = [&](size_t offset) {
        return uint32_t(data[offset]) | uint32_t(data[offset + 1]) << 8 | uint32_t(data[offset + 2]) << 16 |
               uint32_t(data[offset + 3]) << 24;
    };
    if (data.size() < 64) return Status::Corrupt(what + " is shorter than its 64-byte header");
    const size_t width = s.pixels.bits_allocated / 8;
    const uint32_t segments = le32(0);
    if (segments != width) {
        return Status::Corrupt(what + " has " + std::to_string(segments) + " segments, BitsAllocated " +
                               std::to_string(s.pixels.bits_allocated) + " needs " + std::to_string(width));
    }
    const size_t pixels = size_t(s.rows) * s.columns;
    for (uint32_t k = 0; k < segments; ++k) {
        const uint64_t start = le32(4 + 4 * k);
        const uint64_t end = k + 1 < segments ? le32(8 + 4 * k) : data.size();
        if (start < 64 || start > end || end > data.size()) {
            return Status::Corrupt(what + " has a bad offset for segment " + std::to_string(k + 1));
        }
        // Little-endian words: the first (most significant) segment fills the high bytes.
        char* plane = buffer.data() + (width - 1 - k);
        if (!unpack_segment(data.data() + start, size_t(end - start), plane, pixels, width)) {
            return Status::Corrupt(what + ": segment " + std::to_string(k + 1) +
                                   " decodes to fewer bytes than Rows x Columns");
        }
    }
    return Status::Ok();
}

}  // namespace

Result<std::pair<int32_t, int32_t>> decode_slice(const Slice& s, std::vector<char>& buffer, uint16_t* stage) {
    if (s.storage.rle) {
        WVOL_RETURN_IF_ERROR(decode_rle(s, buffer));
    } else if (s.storage.fragments.empty()) {
        WVOL_RETURN_IF_ERROR(read_native(s, buffer));
    } else {
        WVOL_RETURN_IF_ERROR(decode_compressed(s, buffer));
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
        const int32_t value =
            s.pixels.is_signed && (raw & sign) ? int32_t(raw) - int32_t(mask) - 1 : int32_t(raw);
        lo = std::min(lo, value);
        hi = std::max(hi, value);
        stage[i] = uint16_t(value);  // the two's complement bits when negative
    }
    return std::pair<int32_t, int32_t>(lo, hi);
}

}  // namespace wvol::io::detail::dicom
