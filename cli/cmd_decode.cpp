// `wvol decode IN.wvol -o OUT` (also `wvol-decode`): a whole level, or a region of it, into
// a volume file with the geometry of what was decoded.
#include <cstdio>
#include <new>

#include "app.h"
#include "commands.h"
#include "wvol/eval/timing.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::cli {
namespace {

// --region x0:x1,y0:y1,z0:z1 at `level`; -1 when it is good, else the exit code.
int parse_region(const std::string& tool, const std::string& input, const std::string& text, int level,
                 const Dims& ld, Box& box) {
    box = {0, 0, 0, ld.x, ld.y, ld.z};
    if (text.empty()) return -1;
    unsigned v[6];
    char tail;
    if (std::sscanf(text.c_str(), "%u:%u,%u:%u,%u:%u%c", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5], &tail) !=
        6)
        return report_error(tool, "", "--region takes x0:x1,y0:y1,z0:z1"), kExitUsage;
    box = {v[0], v[2], v[4], v[1], v[3], v[5]};
    if (!(box.x0 < box.x1 && box.y0 < box.y1 && box.z0 < box.z1 && box.x1 <= ld.x && box.y1 <= ld.y &&
          box.z1 <= ld.z))
        return report_error(tool, input,
                            "region " + text + " is empty or outside the volume (" + std::to_string(ld.x) +
                                "x" + std::to_string(ld.y) + "x" + std::to_string(ld.z) + " at level " +
                                std::to_string(level) + ")"),
               kExitUsage;
    return -1;
}

// A level-l value stands for 2^l voxels per axis, centred between them; the region starts
// box-many of those in. The world position of output voxel (0,0,0) moves to match.
void place(const VolumeInfo& info, const Box& box, int level, io::Volume& out) {
    const double scale = double(1 << level);
    const double first[3] = {box.x0 * scale + (scale - 1) / 2, box.y0 * scale + (scale - 1) / 2,
                             box.z0 * scale + (scale - 1) / 2};
    for (int i = 0; i < 3; ++i) out.spacing[i] = info.spacing[i] * scale;
    for (int i = 0; i < 9; ++i) out.direction[i] = info.direction[i];
    for (int r = 0; r < 3; ++r) {
        out.origin[r] = info.origin[r];
        for (int c = 0; c < 3; ++c) out.origin[r] += info.direction[3 * r + c] * info.spacing[c] * first[c];
    }
}

}  // namespace

int cmd_decode(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{
        "Decompress a .wvol file into a volume (.nrrd, .nhdr, .mha, .mhd, .nii, .nii.gz or .raw by "
        "extension).",
        tool};
    std::string input, output;
    bool force = false, quiet = false;
    int threads = 0;
    uint64_t max_voxels = kDefaultMaxVoxels;
    uint64_t cache_bytes = 0;
    std::string region_text;
    int level = 0;
    app.add_option("INPUT", input, "input .wvol file")->required();
    app.add_option("--region", region_text,
                   "decode only x0:x1,y0:y1,z0:z1 (half-open, in level coordinates)");
    app.add_option("--level", level,
                   "level of detail: 0 voxels, 1 group averages (1/2 size), 2 cell averages (1/4)")
        ->check(CLI::Range(0, 2));
    app.add_option("-o,--output", output,
                   "output volume: .nrrd, .nhdr (+ .raw), .mha, .mhd (+ .raw), .nii, .nii.gz or .raw")
        ->required();
    app.add_option("-T,--threads", threads, "worker threads, 0 = all cores")->check(CLI::Range(0, 1024));
    app.add_flag("-f,--force", force, "overwrite an existing output");
    app.add_flag("-q,--quiet", quiet, "no summary line");
    add_max_voxels_option(app, max_voxels);
    add_cache_option(app, cache_bytes);
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    if (!force && path_exists(output))
        return report_error(tool, output, "already exists (use -f to overwrite)");
    install_signal_handlers();

    const auto t0 = eval::now();
    auto vol = CompressedVolume::open(input, open_options(max_voxels, threads, cache_bytes));
    if (!vol.ok()) return report_error(tool, input, vol.status());
    const VolumeInfo& info = vol->info();
    Box box;
    if (int rc = parse_region(tool, input, region_text, level, vol->dims_at_level(level), box); rc >= 0)
        return rc;
    io::Volume out;
    out.type = info.type;
    out.dims = {box.x1 - box.x0, box.y1 - box.y0, box.z1 - box.z0};
    place(info, box, level, out);
    const uint64_t out_bytes = out.dims.count() * voxel_size(info.type);
    // Slab by slab (16 slices of the output at a time), so the decoded volume is never
    // held whole; NIfTI is written whole.
    Status decode_status;  // a failed decode, told apart from a failed write
    Status s = io::write_volume_slices(
        output, out.view(),
        [&](uint32_t z0, uint32_t nz, void* slab) {
            Box b = box;
            b.z0 = box.z0 + z0;
            b.z1 = b.z0 + nz;
            decode_status = vol->region(b, slab, size_t(out.dims.x) * out.dims.y * nz * voxel_size(info.type),
                                        level, threads);
            return decode_status;
        },
        io::WriteOptions{force});
    if (s.code() == ErrorCode::kUnsupported) {
        try {
            out.data.resize(out_bytes);
        } catch (const std::bad_alloc&) {
            return report_error(tool, input,
                                "not enough memory for the decoded volume (" + human_bytes(double(out_bytes)) + ")");
        }
        decode_status = vol->region(box, out.data.data(), out.data.size(), level, threads);
        s = decode_status.ok() ? io::write_volume(output, out.view(), io::WriteOptions{force}) : decode_status;
    }
    if (!decode_status.ok()) return report_error(tool, input, decode_status);
    if (!s.ok()) return report_error(tool, output, s);
    const double seconds = eval::seconds_since(t0);
    if (!quiet)
        std::fprintf(stderr, "%s: %s -> %s: %ux%ux%u %s, %s, %.2f s\n", tool.c_str(), input.c_str(),
                     output.c_str(), out.dims.x, out.dims.y, out.dims.z, voxel_type_name(info.type),
                     human_bytes(double(out_bytes)).c_str(), seconds);
    return kExitOk;
}

}  // namespace wvol::cli
