// wvol eval: a procedural CT head phantom, for demos, benchmarks and tests that need
// realistic content without shipping patient data.
#pragma once

#include <cstdint>

#include "wvol/volume_io.h"

namespace wvol::eval {

struct PhantomOptions {
    uint32_t size = 256;  // voxels per side (cube); any size >= 1
    uint64_t seed = 1;    // noise seed; the anatomy itself does not depend on it
};

// A procedural CT head in Hounsfield units: int16, size^3 voxels, spacing 1 mm, scaled so
// the head fills ~85% of the field whatever the size. Axes: x = left-right,
// y = anterior-posterior (face at low y), z = inferior-superior (top of head at high z).
// Gaussian noise (sigma ~8 HU in tissue, ~3 HU in air), values clamped to [-1024, 3071].
// The result depends only on the options, not on the number of threads used.
io::Volume make_head_phantom(const PhantomOptions& options);

}  // namespace wvol::eval
