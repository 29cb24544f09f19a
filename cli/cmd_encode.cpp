#include <cctype>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>

#include "app.h"
#include "commands.h"
#include "progress.h"
#include "wvol/scene.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::cli {

int cmd_encode(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{"Compress a volume (NRRD, MetaImage, NIfTI, a DICOM series directory, or raw) into a .wvol file.",
                 tool};
    std::string input, output, series;
    double keep = 7.0;
    bool lossless = false, force = false, quiet = false, verbose = false, json = false, no_progress = false;
    int threads = 0, level = 1;
    RawInputOptions raw_opts;
    uint64_t max_voxels = kDefaultMaxVoxels;
    app.add_option("INPUT", input,
                   "input volume: .nrrd, .nhdr, .mha, .mhd, .nii, .nii.gz, a directory of DICOM slices, "
                   "or raw with --dims and --type")
        ->required();
    app.add_option("-o,--output", output, "output .wvol file")->required();
    auto* keep_opt = app.add_option("--keep", keep, "percent of wavelet detail coefficients kept (default 7)")
                         ->check(CLI::Range(0.0, 100.0));
    app.add_flag("--lossless", lossless, "integer-reversible transform: bit-exact round trip")->excludes(keep_opt);
    app.add_option("-T,--threads", threads, "worker threads, 0 = all cores")->check(CLI::Range(0, 1024));
    app.add_flag("-f,--force", force, "overwrite an existing output");
    app.add_flag("-q,--quiet", quiet, "no summary line, no progress bar");
    app.add_flag("-v,--verbose", verbose, "print the effective parameters");
    app.add_flag("--json", json, "print one JSON object with the results on stdout");
    app.add_flag("--no-progress", no_progress, "never draw a progress bar");
    raw_opts.add(app, "input");
    app.add_option("--max-voxels", max_voxels, "refuse volumes with more voxels (default 2^34)");
    app.add_option("--series", series, "DICOM: the SeriesInstanceUID to read when the directory holds several");
    app.add_option("--zstd-level", level, "zstd level of the storage stage (default 1; 19 saves ~2%)")->check(CLI::Range(1, 19));
    std::vector<std::string> scene_args;
    std::string scene_name;
    bool scene_spend = false;
    app.add_option("--scene", scene_args,
                   "transfer function the file is for (preset skin|bone|muscle, or a ParaView JSON / Slicer XML "
                   "file), repeatable: blocks none of them can show keep only their averages");
    app.add_option("--scene-name", scene_name, "--scene files: the preset to pick in a file holding several");
    app.add_flag("--scene-spend", scene_spend, "spend the details hidden blocks give up on the visible ones");
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    if (keep <= 0 && !lossless) return report_error(tool, "", "--keep must be above 0"), kExitUsage;
    if (!scene_args.empty() && lossless)
        return report_error(tool, "", "a scene drops details, so it needs a lossy encode (--scene with --lossless)"),
               kExitUsage;
    if (scene_args.empty() && (scene_spend || !scene_name.empty()))
        return report_error(tool, "", "--scene-spend and --scene-name need --scene"), kExitUsage;
    std::vector<render::TransferFunction> scene_tfs;
    for (const std::string& a : scene_args) {
        auto tf = render::resolve_transfer_function(a, scene_name);
        if (!tf.ok()) return report_error(tool, a, tf.status());
        scene_tfs.push_back(std::move(tf).value());
    }
    std::string scene_label;  // "skin, bone"
    for (const auto& tf : scene_tfs) scene_label += (scene_label.empty() ? "" : ", ") + tf.name;

    std::optional<io::RawLayout> raw;
    if (raw_opts.given()) {
        raw = raw_opts.layout();
        if (!raw) {
            report_error(tool, "", RawInputOptions::kIncomplete);
            return kExitUsage;
        }
        std::string lower = input;
        for (auto& ch : lower) ch = char(std::tolower(static_cast<unsigned char>(ch)));
        for (const char* ext : {".nrrd", ".nhdr", ".mha", ".mhd", ".nii", ".nii.gz"}) {
            const std::string e = ext;
            if (lower.size() >= e.size() && lower.compare(lower.size() - e.size(), e.size(), e) == 0) {
                report_error(tool, input, "--dims and --type apply to raw input only; " + e + " headers carry their own");
                return kExitUsage;
            }
        }
    }
    if (!force && path_exists(output)) return report_error(tool, output, "already exists (use -f to overwrite)");
    install_signal_handlers();

    auto t_read = std::chrono::steady_clock::now();
    const bool dicom = is_directory(input);
    if (!series.empty() && !dicom) {
        report_error(tool, input, "--series applies to a directory of DICOM slices only");
        return kExitUsage;
    }
    io::DicomReport dicom_report;
    auto vol = dicom ? io::read_dicom_series(input, io::DicomOptions{series}, io::ReadLimits{max_voxels}, &dicom_report)
                     : io::read_volume(input, raw, io::ReadLimits{max_voxels});
    if (!vol.ok()) return report_error(tool, input, vol.status());
    // Gaps and uneven slice spacing do not stop the encode, but the user must see them.
    for (const std::string& w : dicom_report.warnings)
        std::fprintf(stderr, "%s: %s: warning: %s\n", tool.c_str(), input.c_str(), w.c_str());
    if (dicom && verbose)
        std::fprintf(stderr, "%s: %s: DICOM series %s, %zu slices, gaps %g to %g mm\n", tool.c_str(), input.c_str(),
                     dicom_report.series_uid.c_str(), dicom_report.slices, dicom_report.min_gap, dicom_report.max_gap);
    double read_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_read).count();

    EncodeOptions opt;
    opt.keep_percent = keep;
    opt.lossless = lossless;
    opt.threads = threads;
    opt.zstd_level = level;
    opt.max_voxels = max_voxels;
    if (!scene_tfs.empty()) {
        opt.scene = make_scene(scene_tfs);
        opt.spend_on_visible = scene_spend;
    }
    ProgressBar bar("encoding", !quiet && !no_progress && stderr_is_tty());
    opt.progress = [&](double f) { bar.update(f); };
    if (verbose)
        std::fprintf(stderr, "%s: input %s (%ux%ux%u %s, spacing %g %g %g), mode %s, keep %g%%, threads %d, zstd level %d\n",
                     tool.c_str(), input.c_str(), vol->dims.x, vol->dims.y, vol->dims.z, voxel_type_name(vol->type),
                     vol->spacing[0], vol->spacing[1], vol->spacing[2], lossless ? "lossless" : "lossy",
                     lossless ? 100.0 : keep, threads, level);
    if (verbose && !scene_tfs.empty()) {
        std::string iv;
        for (const ValueInterval& v : opt.scene.visible) {
            char b[80];
            std::snprintf(b, sizeof b, "%s[%g, %g]", iv.empty() ? "" : " ", v.lo, v.hi);
            iv += b;
        }
        std::fprintf(stderr, "%s: scene %s: visible values %s%s\n", tool.c_str(), scene_label.c_str(), iv.c_str(),
                     scene_spend ? ", details spent on visible blocks" : "");
    }
    auto enc = encode(vol->view(), opt);
    bar.finish();
    if (!enc.ok()) return report_error(tool, input, enc.status());

    io::AtomicFile out;
    Status s = out.open(output, io::WriteOptions{force});
    if (!s.ok()) return report_error(tool, output, s);
    register_temp_file(out.temp_path());
    s = out.write(enc->bytes.data(), enc->bytes.size());
    if (s.ok()) s = out.commit();
    register_temp_file("");
    if (!s.ok()) return report_error(tool, output, s);

    const EncodeStats& st = enc->stats;
    double ratio = double(st.original_bytes) / double(st.file_bytes);
    double bpv = 8.0 * double(st.file_bytes) / double(vol->dims.count());
    if (!quiet) {
        char quality[64] = "lossless";
        if (!lossless) std::snprintf(quality, sizeof quality, "PSNR %.2f dB", st.error.psnr_db);
        std::string scene_part;
        if (!scene_tfs.empty())
            scene_part = ", scene " + scene_label + ": " + std::to_string(st.hidden_blocks) + " hidden blocks, " +
                         std::to_string(st.dropped_details) + " details dropped" + (scene_spend ? " and spent" : "");
        std::fprintf(stderr, "%s: %s -> %s: %s -> %s (%.2f:1, %.3f bits/voxel), %s%s, %.2f s\n", tool.c_str(),
                     input.c_str(), output.c_str(), human_bytes(double(st.original_bytes)).c_str(),
                     human_bytes(double(st.file_bytes)).c_str(), ratio, bpv, quality, scene_part.c_str(), st.seconds);
    }
    if (json) {
        nlohmann::json j;
        j["input"] = input;
        j["output"] = output;
        j["dims"] = {vol->dims.x, vol->dims.y, vol->dims.z};
        j["type"] = voxel_type_name(vol->type);
        j["spacing"] = {vol->spacing[0], vol->spacing[1], vol->spacing[2]};
        j["origin"] = {vol->origin[0], vol->origin[1], vol->origin[2]};
        j["direction"] = std::vector<double>(vol->direction, vol->direction + 9);
        if (dicom) {
            j["dicom"] = {{"series_uid", dicom_report.series_uid}, {"slices", dicom_report.slices},
                          {"min_gap", dicom_report.min_gap}, {"max_gap", dicom_report.max_gap},
                          {"warnings", dicom_report.warnings}};
        }
        j["lossless"] = lossless;
        j["keep_percent"] = lossless ? nlohmann::json(nullptr) : nlohmann::json(keep);
        j["original_bytes"] = st.original_bytes;
        j["file_bytes"] = st.file_bytes;
        j["ratio"] = ratio;
        j["bits_per_voxel"] = bpv;
        j["encode_seconds"] = st.seconds;
        j["read_seconds"] = read_seconds;
        j["threads"] = threads;
        j["psnr_db"] = json_number(st.error.psnr_db);
        j["snr_db"] = json_number(st.error.snr_db);
        j["rmse"] = json_number(st.error.rmse);
        j["max_abs_error"] = json_number(st.error.max_abs_error);
        j["kept_details"] = st.kept_details;
        j["exact_blocks"] = st.exact_blocks;
        j["stored_blocks"] = st.stored_blocks;
        j["detail_slots"] = st.detail_slots;
        j["threshold"] = st.threshold;
        j["hidden_blocks"] = st.hidden_blocks;
        j["dropped_details"] = st.dropped_details;
        if (scene_tfs.empty()) {
            j["scene"] = nullptr;
        } else {
            nlohmann::json names = nlohmann::json::array(), visible = nlohmann::json::array();
            for (const auto& tf : scene_tfs) names.push_back(tf.name);
            for (const ValueInterval& v : opt.scene.visible) visible.push_back({json_number(v.lo), json_number(v.hi)});
            j["scene"] = {{"transfer_functions", names}, {"visible", visible}, {"spend_on_visible", scene_spend}};
        }
        std::cout << j.dump() << std::endl;
    }
    return kExitOk;
}

}  // namespace wvol::cli
