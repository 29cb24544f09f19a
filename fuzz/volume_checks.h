// What the volume-file reader targets check of a volume a reader accepted.
#pragma once

#include <cmath>

#include "fuzz_util.h"
#include "wvol/volume_io.h"

namespace wvol::fuzz {

// The volume's size matches its header, under the voxel limit the reader was given.
inline void check_volume(const io::Volume& v, const io::ReadLimits& lim) {
    accepted();
    WVOL_FUZZ_CHECK(v.dims.count() <= lim.max_voxels);
    WVOL_FUZZ_CHECK(v.data.size() == size_t(v.dims.count()) * voxel_size(v.type));
}

// Its geometry is what the writers and the codec require.
inline void check_geometry(const io::Volume& v) {
    for (double s : v.spacing) WVOL_FUZZ_CHECK(std::isfinite(s) && s > 0);
    for (double o : v.origin) WVOL_FUZZ_CHECK(std::isfinite(o));
    for (double d : v.direction) WVOL_FUZZ_CHECK(std::isfinite(d));
}

}  // namespace wvol::fuzz
