// `wvol phantom`: the head phantom and the adversarial volumes of the evaluation library.
#include <cstdio>

#include "app.h"
#include "commands.h"
#include "wvol/eval/phantom.h"
#include "wvol/eval/stability.h"
#include "wvol/volume_io.h"

namespace wvol::cli {

int cmd_phantom(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{
        "Write a built-in volume: the procedural CT head phantom (int16 HU), or one of the\n"
        "adversarial volumes of the stability suite (--kind list names them).",
        tool};
    std::string output, kind = "head";
    uint32_t size = 256;
    uint64_t seed = 1;
    bool force = false, quiet = false;
    app.add_option("-o,--output", output, "output volume: .nrrd, .nhdr or .raw");
    app.add_option("--kind", kind, "head (default), a stability case, or 'list'");
    app.add_option("--size", size, "head: voxels along each axis (default 256)")
        ->check(CLI::Range(1u, 2048u));
    app.add_option("--seed", seed, "head: noise seed (default 1)");
    app.add_flag("-f,--force", force, "overwrite an existing output");
    app.add_flag("-q,--quiet", quiet, "no summary line");
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    if (kind == "list") {
        std::printf("%-16s %s\n", "head", "procedural CT head phantom, int16 Hounsfield units, --size^3");
        for (const std::string& n : eval::stability_case_names()) {
            eval::StabilityCase c = eval::make_stability_case(n);
            std::printf("%-16s %ux%ux%u %-4s %s\n", n.c_str(), c.volume.dims.x, c.volume.dims.y,
                        c.volume.dims.z, voxel_type_name(c.volume.type), c.what.c_str());
        }
        return kExitOk;
    }
    if (output.empty()) return report_error(tool, "--output", "is required");
    eval::StabilityCase c;
    if (kind != "head") {
        c = eval::make_stability_case(kind);
        if (c.name.empty())
            return report_error(tool, kind, "no such phantom kind (wvol phantom --kind list)");
    }
    if (!force && path_exists(output))
        return report_error(tool, output, "already exists (use -f to overwrite)");
    install_signal_handlers();
    io::Volume vol =
        kind == "head" ? eval::make_head_phantom(eval::PhantomOptions{size, seed}) : std::move(c.volume);
    Status s = io::write_volume(output, vol.view(), io::WriteOptions{force});
    if (!s.ok()) return report_error(tool, output, s);
    if (!quiet)
        std::fprintf(stderr, "%s: wrote %s: %ux%ux%u %s %s\n", tool.c_str(), output.c_str(), vol.dims.x,
                     vol.dims.y, vol.dims.z, voxel_type_name(vol.type),
                     kind == "head" ? "CT head phantom" : c.what.c_str());
    return kExitOk;
}

}  // namespace wvol::cli
