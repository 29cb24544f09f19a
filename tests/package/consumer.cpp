// What a user's program does with the installed package: encode a volume, read it back
// at random, write it as NRRD, and render it.
#include <cstdio>
#include <vector>

#include "wvol/render.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

int main(int argc, char** argv) {
    if (argc != 2) return 2;
    std::vector<int16_t> voxels(40 * 30 * 20);
    for (size_t i = 0; i < voxels.size(); ++i) voxels[i] = int16_t(i % 40 < 20 ? -1000 : 300);
    const wvol::VolumeView view{voxels.data(), wvol::VoxelType::kI16, {40, 30, 20}};
    auto encoded = wvol::encode(view, wvol::EncodeOptions{});
    if (!encoded.ok()) return 1;
    auto cv = wvol::CompressedVolume::from_bytes(encoded->bytes.data(), encoded->bytes.size());
    if (!cv.ok() || cv->voxel(5, 5, 5) > -900 || cv->voxel(30, 5, 5) < 200) return 1;
    if (!wvol::io::write_volume(argv[1], view, {.overwrite = true}).ok()) return 1;
    auto camera = wvol::render::camera_view(view, "front");
    auto tf = wvol::render::transfer_function_preset("bone");
    wvol::render::RenderOptions options;
    options.width = options.height = 32;
    auto image = wvol::render::render(*cv, *camera, *tf, options);
    if (!image.ok() || image->rgba.size() != 32 * 32 * 4) return 1;
    std::printf("consumer: %zu bytes, voxel(30,5,5) = %g\n", encoded->bytes.size(), cv->voxel(30, 5, 5));
    return 0;
}
