// Private to the DICOM reader: from the scanned slices of one series to the volume's
// grid and geometry (dicom_arrange.cpp).
//
// Geometry (DICOM's patient frame is already LPS): the origin is the first slice's
// ImagePositionPatient; x runs along a row (ImageOrientationPatient[0..2], spacing
// PixelSpacing[1]), y down a column (IOP[3..5], PixelSpacing[0]), z along the normal
// row x column, from the first slice to the last. Evenly spaced slices take the mean
// gap, (last - first) / (slices - 1), so that the end slices lie where the files say;
// unevenly spaced ones the median gap, so that a few missing slices displace only the
// slices beyond them, which the warning names.
#pragma once

#include <vector>

#include "dicom_slice.h"
#include "wvol/volume_io.h"

namespace wvol::io::detail::dicom {

// Every slice must share the first one's grid, orientation and pixel format.
Status check_agreement(const std::vector<Slice>& slices);

// Where the z spacing comes from when the positions cannot give it (one slice, or none
// with a position): SpacingBetweenSlices, else SliceThickness, for a slice of a
// directory; SliceThickness for a file given alone, which has no series to be spaced in.
enum class Source { kDirectory, kOneFile };

// Sorts the slices, sets the volume's spacing, origin and direction, and fills the
// report's gaps and warnings.
Status arrange(std::vector<Slice>& slices, Source source, Volume& v, DicomReport& report);

}  // namespace wvol::io::detail::dicom
