// `wvol bench SUB ...`: hands over to the benchmark's own command.
#include <cstdio>
#include <string>

#include "commands.h"
#include "common.h"

namespace wvol::cli {

int cmd_bench(int argc, char** argv) {
    if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
        std::fprintf(
            argc < 2 ? stderr : stdout,
            "usage: %s codec|access|render|mpi-model|lod|scene INPUT [options]   (%s codec --help)\n",
            argv[0], argv[0]);
        return argc < 2 ? kExitUsage : kExitOk;
    }
    std::string sub = argv[1];
    std::string name = std::string(argv[0]) + " " + sub;
    argv[1] = name.data();
    if (sub == "codec") return cmd_bench_codec(argc - 1, argv + 1);
    if (sub == "access") return cmd_bench_access(argc - 1, argv + 1);
    if (sub == "render") return cmd_bench_render(argc - 1, argv + 1);
    if (sub == "mpi-model") return cmd_bench_mpi_model(argc - 1, argv + 1);
    if (sub == "lod") return cmd_bench_lod(argc - 1, argv + 1);
    if (sub == "scene") return cmd_bench_scene(argc - 1, argv + 1);
    std::fprintf(stderr, "%s: unknown benchmark '%s' (have: codec, access, render, mpi-model, lod, scene)\n",
                 argv[0], sub.c_str());
    return kExitUsage;
}

}  // namespace wvol::cli
