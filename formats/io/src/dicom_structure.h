// Private to the DICOM reader: the Part 10 magic, and the walk over a file's element
// structure that must pass before GDCM sees the file (dicom_structure.cpp).
#pragma once

#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "endian.h"

namespace wvol::io::detail::dicom {

// DICOM pads text values with spaces (and sometimes NULs) to an even length.
inline std::string_view trim_padding(std::string_view s) {
    auto pad = [](char c) { return c == ' ' || c == '\0' || c == '\t' || c == '\r' || c == '\n'; };
    while (!s.empty() && pad(s.front())) s.remove_prefix(1);
    while (!s.empty() && pad(s.back())) s.remove_suffix(1);
    return s;
}

// Part 10: a 128-byte preamble, then "DICM". Needs no GDCM: the volume reader's format
// detection asks it too.
inline Result<bool> has_part10_magic(InputFile& in) {
    if (in.size() < 132) return false;
    uint8_t magic[4] = {};
    auto got = in.read_at(128, magic, 4);
    if (!got.ok()) return got.status();
    if (*got != 4) return false;
    return std::memcmp(magic, "DICM", 4) == 0;
}

// A native Pixel Data value: where it lies in the file; OW (16-bit words) or not.
struct NativePixels {
    uint64_t offset = 0;
    uint32_t length = 0;
    bool words = false;
};

// How and where a file stores its pixel data, as the structure walk finds it: those of
// the data set, not of nested items such as an icon.
struct PixelStorage {
    std::string transfer_syntax;
    bool rle = false;  // RLE Lossless: decoded here, not by GDCM
    // Implicit or Explicit VR Little Endian, Explicit VR Big Endian.
    bool native_syntax = false, big_endian = false;
    // The Pixel Data value when it has a defined length: read here, not by GDCM.
    std::optional<NativePixels> native;
    // Encapsulated pixel data: offset and length of each item, basic offset table first.
    std::vector<std::pair<uint64_t, uint32_t>> fragments;
};

// GDCM's parser asserts (aborts the process) on some malformed files, so a file is only
// handed to GDCM once its element structure has been walked here: every length within
// its container, sequences and items closed, nesting bounded, VRs as the dictionary gives
// them. false: no Part 10 magic (not a DICOM file); an error: a malformed one. `file`
// names it in messages.
Result<bool> check_structure(InputFile& in, const std::string& file, PixelStorage& storage);

}  // namespace wvol::io::detail::dicom
