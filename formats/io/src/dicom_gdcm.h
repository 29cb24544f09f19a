// Private to the DICOM reader: the compressed transfer syntaxes other than RLE (JPEG,
// JPEG-LS, JPEG 2000), decoded by GDCM in a child process once the stream's own header
// agrees with the slice's (dicom_gdcm.cpp).
#pragma once

#include <vector>

#include "dicom_slice.h"

namespace wvol::io::detail::dicom {

// Fills `buffer` with the slice's Rows x Columns samples, BitsAllocated / 8 bytes each.
Status decode_compressed(const Slice& s, std::vector<char>& buffer);

}  // namespace wvol::io::detail::dicom
