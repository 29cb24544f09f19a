// Access to a lazily opened file (bench/lazy.sh; bench/RESULTS.md, "Lazily opened files"):
// open, one voxel at random cold (its chunk not yet read) and warm, and a random axial
// slice cold and warm, with the peak resident size. CACHE_BYTES 0 opens eagerly instead.
// Built against a build tree's static codec, as bench/ab's programs are.
// argv: FILE.wvol CACHE_BYTES THREADS
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "wvol/wvol.h"

using clk = std::chrono::steady_clock;
static double sec(clk::time_point a) { return std::chrono::duration<double>(clk::now() - a).count(); }
static double med(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : v[v.size() / 2];
}
static double peak_rss_mb() {
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return double(ru.ru_maxrss) / 1024;
}

int main(int argc, char** argv) {
    if (argc < 4) return std::fprintf(stderr, "usage: lazy_access FILE.wvol CACHE_BYTES THREADS\n"), 2;
    wvol::OpenOptions oo;
    oo.cell_ranges = false;
    oo.cache_bytes = std::strtoull(argv[2], nullptr, 10);
    oo.lazy = oo.cache_bytes > 0;
    const int threads = std::atoi(argv[3]);
    oo.threads = threads;
    auto t0 = clk::now();
    auto cv = wvol::CompressedVolume::open(argv[1], oo);
    const double open_s = sec(t0);
    if (!cv.ok()) return std::fprintf(stderr, "%s: %s\n", argv[1], cv.status().message().c_str()), 1;
    const wvol::Dims d = cv->info().dims;
    std::printf("open_s %.4f rss_after_open_mb %.1f\n", open_s, peak_rss_mb());
    std::mt19937 rng(11);
    // Voxels at random: the first read of each touches a chunk not read before (cold, for a
    // lazy open), the second the same voxel (warm).
    std::vector<double> cold_ns, warm_ns;
    double sink = 0;
    for (int i = 0; i < 200; ++i) {
        const uint32_t x = rng() % d.x, y = rng() % d.y, z = rng() % d.z;
        t0 = clk::now();
        sink += cv->voxel(x, y, z);
        cold_ns.push_back(sec(t0) * 1e9);
        t0 = clk::now();
        sink += cv->voxel(x, y, z);
        warm_ns.push_back(sec(t0) * 1e9);
    }
    std::printf("voxel_cold_us %.1f voxel_warm_ns %.0f\n", med(cold_ns) / 1000, med(warm_ns));
    // Axial slices at random z: cold (the layer's chunks not yet read), then the same again.
    std::vector<uint8_t> slice(uint64_t(d.x) * d.y * wvol::voxel_size(cv->info().type));
    std::vector<double> cold_ms, warm_ms;
    for (int i = 0; i < 5; ++i) {
        const uint32_t z = rng() % d.z;
        const wvol::Box box{0, 0, z, d.x, d.y, z + 1};
        for (int pass = 0; pass < 2; ++pass) {
            t0 = clk::now();
            const wvol::Status s = cv->region(box, slice.data(), slice.size(), 0, threads);
            (pass ? warm_ms : cold_ms).push_back(sec(t0) * 1e3);
            if (!s.ok()) return std::fprintf(stderr, "%s: %s\n", argv[1], s.message().c_str()), 1;
        }
        sink += slice[slice.size() / 2];
    }
    std::printf("slice_cold_ms %.1f slice_warm_ms %.1f\n", med(cold_ms), med(warm_ms));
    const wvol::CacheStats cs = cv->cache_stats();
    std::printf("peak_rss_mb %.1f cache_peak_mb %.1f expansions %llu evictions %llu (%g)\n", peak_rss_mb(),
                double(cs.peak_bytes) / 1e6, (unsigned long long)cs.expansions, (unsigned long long)cs.evictions,
                sink > 0 ? 1.0 : 0.0);
}
