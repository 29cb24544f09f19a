// `wvol phantom`: the head phantom and the adversarial volumes of the evaluation library.
#include <cctype>
#include <cstdio>
#include <stdexcept>

#include "app.h"
#include "commands.h"
#include "wvol/eval/phantom.h"
#include "wvol/eval/stability.h"
#include "wvol/volume_io.h"

namespace wvol::cli {
namespace {

// "N" (a cube) or "XxYxZ", each 1..16384.
bool parse_phantom_size(const std::string& text, eval::PhantomOptions& po) {
    uint32_t v[3];
    int n = 0;
    size_t at = 0;
    while (n < 3) {
        size_t used = 0;
        unsigned long x = 0;
        try {
            x = std::stoul(text.substr(at), &used);
        } catch (const std::exception&) {
            return false;
        }
        if (used == 0 || x < 1 || x > 16384 || !std::isdigit(static_cast<unsigned char>(text[at]))) return false;
        v[n++] = uint32_t(x);
        at += used;
        if (at == text.size()) break;
        if (text[at] != 'x') return false;
        ++at;
    }
    if (at != text.size()) return false;
    if (n == 1) {
        po.size = v[0];
        return true;
    }
    if (n != 3) return false;
    po.dims = Dims{v[0], v[1], v[2]};
    return true;
}

}  // namespace

int cmd_phantom(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{
        "Write a built-in volume: the procedural CT head phantom (int16 HU), or one of the\n"
        "adversarial volumes of the stability suite (--kind list names them).",
        tool};
    std::string output, kind = "head", size_text = "256";
    uint64_t seed = 1;
    bool force = false, quiet = false;
    app.add_option("-o,--output", output, "output volume: .nrrd, .nhdr or .raw");
    app.add_option("--kind", kind, "head (default), a stability case, or 'list'");
    app.add_option("--size", size_text,
                   "head: N (a cube, default 256) or XxYxZ, 1..16384 each; written slab by slab, so a "
                   "volume larger than memory can be (.raw, .nrrd, .nhdr, .mha, .mhd)");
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
    eval::PhantomOptions po;
    po.seed = seed;
    if (!parse_phantom_size(size_text, po))
        return report_error(tool, "--size", "takes N or XxYxZ, each 1..16384 (got \"" + size_text + "\")"),
               kExitUsage;
    eval::StabilityCase c;
    if (kind != "head") {
        c = eval::make_stability_case(kind);
        if (c.name.empty())
            return report_error(tool, kind, "no such phantom kind (wvol phantom --kind list)");
    }
    if (!force && path_exists(output))
        return report_error(tool, output, "already exists (use -f to overwrite)");
    install_signal_handlers();
    io::Volume vol;
    Status s;
    if (kind == "head") {
        vol.type = VoxelType::kI16;
        vol.dims = eval::phantom_dims(po);
        s = io::write_volume_slices(
            output, vol.view(),
            [&](uint32_t z0, uint32_t nz, void* out) {
                eval::head_phantom_slices(po, z0, z0 + nz, static_cast<int16_t*>(out));
                return Status::Ok();
            },
            io::WriteOptions{force});
        if (s.code() == ErrorCode::kUnsupported) {  // NIfTI: written whole
            vol = eval::make_head_phantom(po);
            s = io::write_volume(output, vol.view(), io::WriteOptions{force});
        }
    } else {
        vol = std::move(c.volume);
        s = io::write_volume(output, vol.view(), io::WriteOptions{force});
    }
    if (!s.ok()) return report_error(tool, output, s);
    if (!quiet)
        std::fprintf(stderr, "%s: wrote %s: %ux%ux%u %s %s\n", tool.c_str(), output.c_str(), vol.dims.x,
                     vol.dims.y, vol.dims.z, voxel_type_name(vol.type),
                     kind == "head" ? "CT head phantom" : c.what.c_str());
    return kExitOk;
}

}  // namespace wvol::cli
