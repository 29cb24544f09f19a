// wvol eval: slice images of a decoded volume beside its original (`wvol report --slices`):
// the middle slice across each axis as three panels, original | decoded | signed error.
#pragma once

#include <cstdint>
#include <string>

#include "wvol/status.h"
#include "wvol/types.h"

namespace wvol::eval {

inline constexpr int kSlicePlanes = 3;  // axial, coronal, sagittal

const char* slice_plane_name(int plane);                    // "axial", "coronal", "sagittal"
char slice_fixed_axis(int plane);                           // 'z', 'y', 'x'
std::string slice_path(const std::string& dir, int plane);  // DIR/axial.png, ...

struct Slice {
    int plane = 0;
    uint32_t index = 0;      // the fixed coordinate
    double error_scale = 1;  // the error panel spans [-scale, +scale]
    uint32_t width = 0, height = 0;
    std::string path;
};

// Writes the PNG of `plane` to `path` (refusing an existing file without `force`). Grey
// maps [lo, hi]; the error runs blue - white (0) - red over the slice's own max error;
// NaN and Inf are magenta. Pixels are square in mm (nearest-neighbour resampling), at
// most 4096 on a side; z runs upwards in the coronal and sagittal views.
Result<Slice> write_slice(const std::string& path, int plane, const VolumeView& original,
                          const VolumeView& decoded, double lo, double hi, bool force);

}  // namespace wvol::eval
