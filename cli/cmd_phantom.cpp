#include <cstdio>

#include "app.h"
#include "commands.h"
#include "phantom.h"
#include "wvol/volume_io.h"

namespace wvol::cli {

int cmd_phantom(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{"Write the built-in procedural CT head phantom (int16 Hounsfield units).", tool};
    std::string output;
    uint32_t size = 256;
    uint64_t seed = 1;
    bool force = false, quiet = false;
    app.add_option("-o,--output", output, "output volume: .nrrd, .nhdr or .raw")->required();
    app.add_option("--size", size, "voxels along each axis (default 256)")->check(CLI::Range(1u, 2048u));
    app.add_option("--seed", seed, "noise seed (default 1)");
    app.add_flag("-f,--force", force, "overwrite an existing output");
    app.add_flag("-q,--quiet", quiet, "no summary line");
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    if (!force && path_exists(output)) return report_error(tool, output, "already exists (use -f to overwrite)");
    install_signal_handlers();
    io::Volume vol = make_head_phantom(PhantomOptions{size, seed});
    Status s = io::write_volume(output, vol.view(), io::WriteOptions{force});
    if (!s.ok()) return report_error(tool, output, s);
    if (!quiet)
        std::fprintf(stderr, "%s: wrote %s: %ux%ux%u i16 CT head phantom\n", tool.c_str(), output.c_str(), size, size, size);
    return kExitOk;
}

}  // namespace wvol::cli
