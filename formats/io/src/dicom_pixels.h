// Private to the DICOM reader: one slice's pixels, decoded into the stored values
// (dicom_pixels.cpp). Native and RLE pixel data are read here; the other compressed
// syntaxes go to GDCM in a child process (dicom_gdcm.h).
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "dicom_slice.h"

namespace wvol::io::detail::dicom {

// Decodes one slice's pixels through `buffer` (Rows x Columns x BitsAllocated / 8 bytes)
// into `stage` (16-bit words, sign-extended where signed) and returns the stored
// values' range.
Result<std::pair<int32_t, int32_t>> decode_slice(const Slice& s, std::vector<char>& buffer, uint16_t* stage);

}  // namespace wvol::io::detail::dicom
