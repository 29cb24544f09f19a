// Built with nothing but `pkg-config --static --cflags --libs wvol-codec`: the codec needs
// only zstd and xxHash.
#include <cstdio>

#include "wvol/wvol.h"

int main() {
    const uint8_t voxels[8] = {1, 2, 3, 4, 5, 6, 7, 8};
    wvol::EncodeOptions options;
    options.lossless = true;
    auto encoded = wvol::encode(wvol::VolumeView{voxels, wvol::VoxelType::kU8, {2, 2, 2}}, options);
    if (!encoded.ok()) return 1;
    auto cv = wvol::CompressedVolume::from_bytes(encoded->bytes.data(), encoded->bytes.size());
    if (!cv.ok() || cv->voxel(1, 1, 1) != 8) return 1;
    std::printf("codec_only: %zu bytes\n", encoded->bytes.size());
    return 0;
}
