// wvol eval: a procedural CT head phantom, for demos, benchmarks and tests that need
// realistic content without shipping patient data.
#pragma once

#include <cstdint>

#include "wvol/volume_io.h"

namespace wvol::eval {

struct PhantomOptions {
    uint32_t size = 256;  // voxels per side (cube); any size >= 1
    uint64_t seed = 1;    // noise seed; the anatomy itself does not depend on it
    // When all three are set, the volume's shape instead of size^3: the head at the scale
    // of the largest side (which it fills as a cube of that side would), centred.
    Dims dims{0, 0, 0};
};

// The phantom's shape.
Dims phantom_dims(const PhantomOptions& options);

// Slices [z0, z1) of the phantom into `out` ((z1 - z0) * dims.x * dims.y voxels), the
// same values make_head_phantom gives there: a volume larger than memory is written slab
// by slab.
void head_phantom_slices(const PhantomOptions& options, uint32_t z0, uint32_t z1, int16_t* out);

// A procedural CT head in Hounsfield units: int16, size^3 voxels (or dims), spacing 1 mm, scaled so
// the head fills ~85% of the field whatever the size. Axes: x = left-right,
// y = anterior-posterior (face at low y), z = inferior-superior (top of head at high z).
// Gaussian noise (sigma ~8 HU in tissue, ~3 HU in air), values clamped to [-1024, 3071].
// The result depends only on the options, not on the number of threads used.
io::Volume make_head_phantom(const PhantomOptions& options);

}  // namespace wvol::eval
