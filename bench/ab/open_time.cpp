// Times CompressedVolume::open of one file, 7 runs: for A/B builds of the codec (bench/ab/README.md).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include "wvol/wvol.h"
int main(int argc, char** argv) {
    for (int r = 0; r < 7; ++r) {
        wvol::OpenOptions o; o.threads = atoi(argv[2]);
        auto t0 = std::chrono::steady_clock::now();
        auto v = wvol::CompressedVolume::open(argv[1], o);
        double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (!v.ok()) return 1;
        printf("%s %.4f\n", argv[3], s);
    }
}
