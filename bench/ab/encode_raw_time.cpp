// Times wvol::encode on a raw volume, 5 runs: for A/B builds of the codec (bench/ab/README.md).
// Needs only the codec library. argv: RAW X Y Z u8|i16|u16|f32 THREADS KEEP LABEL
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>
#include "wvol/wvol.h"
int main(int argc, char** argv) {
    if (argc != 9) return 2;
    std::ifstream f(argv[1], std::ios::binary);
    std::vector<uint8_t> d((std::istreambuf_iterator<char>(f)), {});
    wvol::VolumeView v;
    v.data = d.data();
    v.dims = {uint32_t(atoi(argv[2])), uint32_t(atoi(argv[3])), uint32_t(atoi(argv[4]))};
    const std::string t = argv[5];
    v.type = t == "u8" ? wvol::VoxelType::kU8 : t == "u16" ? wvol::VoxelType::kU16
             : t == "f32" ? wvol::VoxelType::kF32 : wvol::VoxelType::kI16;
    if (d.size() != v.dims.count() * wvol::voxel_size(v.type)) return 2;
    for (int r = 0; r < 5; ++r) {
        wvol::EncodeOptions o;
        o.keep_percent = atof(argv[7]);
        o.threads = atoi(argv[6]);
        auto t0 = std::chrono::steady_clock::now();
        auto e = wvol::encode(v, o);
        double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (!e.ok()) return 1;
        printf("%s %.4f s %zu bytes\n", argv[8], s, e->bytes.size());
    }
}
