// Times wvol::encode on one volume, 5 runs: for A/B builds of the codec (bench/ab/README.md).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include "wvol/wvol.h"
#include "wvol/volume_io.h"
int main(int argc, char** argv) {
    auto v = wvol::io::read_volume(argv[1], std::nullopt);
    if (!v.ok()) return 1;
    int threads = atoi(argv[2]); double keep = atof(argv[3]);
    for (int r = 0; r < 5; ++r) {
        wvol::EncodeOptions o; o.keep_percent = keep; o.threads = threads;
        auto t0 = std::chrono::steady_clock::now();
        auto e = wvol::encode(v->view(), o);
        double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        printf("%s %.4f s %zu bytes\n", argv[4], s, e->bytes.size());
    }
}
