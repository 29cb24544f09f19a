// `wvol SUBCOMMAND ...`; also answers to the names wvol-encode and wvol-decode.
#include <cstdio>
#include <cstring>
#include <string>

#include "commands.h"
#include "common.h"

namespace {

void usage(FILE* f) {
    std::fprintf(
        f,
        "wvol: wavelet compression of 3D volumes with fast random access\n"
        "usage: wvol COMMAND [options]   (wvol COMMAND --help for details)\n"
        "commands:\n"
        "  encode    compress a volume into .wvol (also: wvol-encode)\n"
        "  decode    decompress a .wvol file (also: wvol-decode)\n"
        "  info      describe a .wvol file\n"
        "  check     validate .wvol files completely\n"
        "  phantom   write the built-in CT head phantom, or an adversarial volume (--kind list)\n"
        "  render    ray-cast a .wvol (or an original volume) into a PNG or EXR image\n"
        "  bench     measure ratio, quality and speed (wvol bench codec|access|render|mpi-model|lod|scene)\n"
        "  report    compare a .wvol with its original; --sweep: beside zfp and zstd; --stability\n"
        "  view      explore .wvol files in the browser (a local server, rendered as you drag)\n");
}

std::string basename_of(const char* path) {
    const char* slash = std::strrchr(path, '/');
    return slash ? slash + 1 : path;
}

}  // namespace

int main(int argc, char** argv) {
    using namespace wvol::cli;
    // Messages name the tool as the user typed it, without its directory.
    std::string self = basename_of(argv[0]);
    argv[0] = self.data();
    if (self == "wvol-encode") return cmd_encode(argc, argv);
    if (self == "wvol-decode") return cmd_decode(argc, argv);
    if (argc < 2) {
        usage(stderr);
        return kExitUsage;
    }
    std::string sub = argv[1];
    if (sub == "-h" || sub == "--help") {
        usage(stdout);
        return kExitOk;
    }
    // The subcommand's own parser sees "wvol SUB" as its program name.
    std::string name = "wvol " + sub;
    argv[1] = name.data();
    int sargc = argc - 1;
    char** sargv = argv + 1;
    if (sub == "encode") return cmd_encode(sargc, sargv);
    if (sub == "decode") return cmd_decode(sargc, sargv);
    if (sub == "info") return cmd_info(sargc, sargv);
    if (sub == "check") return cmd_check(sargc, sargv);
    if (sub == "phantom") return cmd_phantom(sargc, sargv);
    if (sub == "bench") return cmd_bench(sargc, sargv);
    if (sub == "render") return cmd_render(sargc, sargv);
    if (sub == "report") return cmd_report(sargc, sargv);
    if (sub == "view") return cmd_view(sargc, sargv);
    std::fprintf(stderr, "wvol: unknown command '%s'\n", sub.c_str());
    usage(stderr);
    return kExitUsage;
}
