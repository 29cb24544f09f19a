#include <chrono>
#include <cstdio>
#include <new>

#include "app.h"
#include "commands.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::cli {

int cmd_decode(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{"Decompress a .wvol file into a volume (.nrrd, .nhdr or .raw by extension).", tool};
    std::string input, output;
    bool force = false, quiet = false;
    int threads = 0;
    uint64_t max_voxels = kDefaultMaxVoxels;
    app.add_option("INPUT", input, "input .wvol file")->required();
    app.add_option("-o,--output", output, "output volume: .nrrd, .nhdr (+ .raw) or .raw")->required();
    app.add_option("-T,--threads", threads, "worker threads, 0 = all cores")->check(CLI::Range(0, 1024));
    app.add_flag("-f,--force", force, "overwrite an existing output");
    app.add_flag("-q,--quiet", quiet, "no summary line");
    app.add_option("--max-voxels", max_voxels, "refuse volumes with more voxels (default 2^34)");
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    if (!force && path_exists(output)) return report_error(tool, output, "already exists (use -f to overwrite)");
    install_signal_handlers();

    auto t0 = std::chrono::steady_clock::now();
    OpenOptions oo;
    oo.threads = threads;
    oo.max_voxels = max_voxels;
    auto vol = CompressedVolume::open(input, oo);
    if (!vol.ok()) return report_error(tool, input, vol.status());
    const VolumeInfo& info = vol->info();
    io::Volume out;
    out.type = info.type;
    out.dims = info.dims;
    for (int i = 0; i < 3; ++i) out.spacing[i] = info.spacing[i];
    try {
        out.data.resize(info.original_bytes);
    } catch (const std::bad_alloc&) {
        return report_error(tool, input, "not enough memory for the decoded volume (" + human_bytes(double(info.original_bytes)) + ")");
    }
    Status s = vol->decode(out.data.data(), out.data.size(), threads);
    if (!s.ok()) return report_error(tool, input, s);
    double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    s = io::write_volume(output, out.view(), io::WriteOptions{force});
    if (!s.ok()) return report_error(tool, output, s);
    if (!quiet)
        std::fprintf(stderr, "%s: %s -> %s: %ux%ux%u %s, %s, %.2f s\n", tool.c_str(), input.c_str(), output.c_str(),
                     info.dims.x, info.dims.y, info.dims.z, voxel_type_name(info.type),
                     human_bytes(double(info.original_bytes)).c_str(), seconds);
    return kExitOk;
}

}  // namespace wvol::cli
