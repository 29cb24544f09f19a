// Access timings of one file for A/B builds of the codec (bench/ab/README.md): open (1 thread),
// full decode (1 thread), 1M random voxel(),
// 1M voxels(), 200k random cell(); RUNS times, medians. argv: FILE.wvol RUNS [CACHE_BYTES]
// With CACHE_BYTES the file is opened lazily (OpenOptions::lazy) with that cache; the
// decode then warms it, so the reads after it are warm where the cache holds the volume.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>
#include "wvol/wvol.h"
using clk = std::chrono::steady_clock;
static double sec(clk::time_point a) { return std::chrono::duration<double>(clk::now() - a).count(); }
static double med(std::vector<double> v) { std::sort(v.begin(), v.end()); return v[v.size() / 2]; }
int main(int argc, char** argv) {
    const int runs = atoi(argv[2]);
    std::vector<double> t_open, t_dec, t_vox, t_voxs, t_cell;
    double sink = 0;
    for (int r = 0; r < runs; ++r) {
        wvol::OpenOptions oo; oo.threads = 1; oo.cell_ranges = false;
        if (argc > 3) { oo.lazy = true; oo.cache_bytes = std::strtoull(argv[3], nullptr, 10); }
        auto t0 = clk::now();
        auto cv = wvol::CompressedVolume::open(argv[1], oo);
        t_open.push_back(sec(t0));
        if (!cv.ok()) { std::printf("%s\n", cv.status().message().c_str()); return 1; }
        const auto& info = cv->info();
        std::vector<uint8_t> out(info.original_bytes);
        t0 = clk::now();
        if (!cv->decode(out.data(), out.size(), 1).ok()) return 1;
        t_dec.push_back(sec(t0));
        std::mt19937 rng(7 + r);
        const uint32_t n = 1000000;
        std::vector<uint32_t> xyz(3 * n);
        for (uint32_t i = 0; i < n; ++i) {
            xyz[3 * i] = rng() % info.dims.x; xyz[3 * i + 1] = rng() % info.dims.y; xyz[3 * i + 2] = rng() % info.dims.z;
        }
        t0 = clk::now();
        for (uint32_t i = 0; i < n; ++i) sink += cv->voxel(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
        t_vox.push_back(sec(t0) / n * 1e9);
        std::vector<double> vo(n);
        t0 = clk::now();
        cv->voxels(xyz.data(), n, vo.data());
        t_voxs.push_back(sec(t0) / n * 1e9);
        sink += vo[n / 2];
        const uint32_t nc = 200000;
        std::vector<uint8_t> cell(64 * 4);
        t0 = clk::now();
        for (uint32_t i = 0; i < nc; ++i) {
            cv->cell(xyz[3 * i] / 4, xyz[3 * i + 1] / 4, xyz[3 * i + 2] / 4, cell.data());
            sink += cell[3];
        }
        t_cell.push_back(sec(t0) / nc * 1e9);
    }
    std::printf("%s: open %.3f s, decode %.3f s, voxel %.1f ns, voxels %.1f ns, cell %.1f ns (%g)\n", argv[1],
                med(t_open), med(t_dec), med(t_vox), med(t_voxs), med(t_cell), sink > 0 ? 1.0 : 0.0);
}
