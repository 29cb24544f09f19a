// `wvol check FILES...`: every file validated completely; one line per broken file. With
// --against ORIGINAL, each file is also decoded and compared with it voxel by voxel, so a
// recorded error bound (wvol-encode --max-error) is verified, not trusted.
#include <cstdio>
#include "app.h"
#include "commands.h"
#include "decode_against.h"
#include "wvol/eval/format.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::cli {
namespace {

// File f (open in cv) against the original: its shape, then every voxel within the
// recorded bound. Prints one line when it holds and !quiet; returns the exit code.
int check_against(const std::string& tool, const std::string& f, const CompressedVolume& cv,
                  const io::Volume& original, const std::string& original_path, bool quiet) {
    const VolumeInfo& info = cv.info();
    std::vector<uint8_t> decoded;
    if (int rc = decode_against(tool, f, cv, original, original_path, 0, decoded); rc != kExitOk) return rc;
    VolumeView dv = original.view();
    dv.data = decoded.data();
    const ErrorStats e = compare_volumes(original.view(), dv);
    const double bound = info.lossless ? 0.0 : info.max_error;
    if ((info.lossless || bound > 0) && !(e.max_abs_error <= bound))
        return report_error(tool, f,
                            "a voxel is " + eval::format_number(e.max_abs_error, "%.6g") + " off " + original_path +
                                (info.lossless ? ", yet the file is lossless"
                                               : ", above the recorded bound of " + eval::format_number(bound, "%.6g")));
    if (quiet) return kExitOk;
    if (info.lossless)
        std::printf("%s: ok, identical to %s\n", f.c_str(), original_path.c_str());
    else if (bound > 0)
        std::printf("%s: ok, every voxel within %s of %s (max error %s, RMSE %s)\n", f.c_str(),
                    eval::format_number(bound, "%.6g").c_str(), original_path.c_str(),
                    eval::format_number(e.max_abs_error, "%.6g").c_str(), eval::format_number(e.rmse, "%.4g").c_str());
    else
        std::printf("%s: ok, no bound recorded; against %s max error %s, RMSE %s\n", f.c_str(),
                    original_path.c_str(), eval::format_number(e.max_abs_error, "%.6g").c_str(),
                    eval::format_number(e.rmse, "%.4g").c_str());
    return kExitOk;
}

}  // namespace

int cmd_check(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{"Validate .wvol files completely: checksums, offsets and every block record; with --against, "
                 "also compare every voxel with the original and verify the file's recorded error bound.",
                 tool};
    std::vector<std::string> files;
    std::string against;
    bool quiet = false;
    uint64_t max_voxels = kDefaultMaxVoxels;
    RawInputOptions raw_opts;
    app.add_option("FILES", files, ".wvol files")->required();
    app.add_option("--against", against,
                   "the original volume (.nrrd, .nhdr, .mha, .mhd, .nii, .nii.gz, or raw with --dims and --type)");
    app.add_flag("-q,--quiet", quiet, "print nothing for valid files");
    raw_opts.add(app, "original");
    add_max_voxels_option(app, max_voxels);
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    std::optional<io::RawLayout> raw;
    if (raw_opts.given()) {
        if (against.empty()) return report_error(tool, "", "--dims and --type describe a raw --against original"), kExitUsage;
        raw = raw_opts.layout();
        if (!raw) return report_error(tool, "", RawInputOptions::kIncomplete), kExitUsage;
    }
    std::optional<io::Volume> original;
    if (!against.empty()) {
        auto v = io::read_volume(against, raw, io::ReadLimits{max_voxels});
        if (!v.ok()) return report_error(tool, against, v.status());
        original = std::move(v).value();
    }
    int rc = kExitOk;
    for (const auto& f : files) {
        auto vol = CompressedVolume::open(f, open_options(max_voxels));
        Status s = vol.ok() ? vol->verify_headers() : vol.status();
        if (!s.ok()) {
            rc = report_error(tool, f, s);
            continue;
        }
        if (original) {
            if (int r = check_against(tool, f, *vol, *original, against, quiet); r != kExitOk) rc = r;
            continue;
        }
        if (!quiet) std::printf("%s: ok\n", f.c_str());
    }
    return rc;
}

}  // namespace wvol::cli
