// `wvol encode IN -o OUT.wvol` (also `wvol-encode`): any volume file, a DICOM series or raw
// voxels into a .wvol, lossy or lossless, optionally for a scene.
#include <fcntl.h>
#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <iostream>
#include <optional>

#include "app.h"
#include "commands.h"
#include "encode_streaming.h"
#include "progress.h"
#include "wvol/eval/quality.h"
#include "wvol/distributed.h"
#include "wvol/eval/timing.h"
#include "wvol/scene.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::cli {
namespace {

struct EncodeArgs {
    std::string tool, input, output, series;
    double keep = 7.0;
    double rmse = 0, psnr = 0;  // quality targets, 0: none
    uint64_t size = 0;          // size targets, 0: none
    double ratio = 0;
    double max_error = 0;       // a guaranteed bound, 0: none
    bool keep_given = false;
    bool lossless = false, force = false, quiet = false, verbose = false, json = false, no_progress = false;
    int threads = 0, level = 1;
    RawInputOptions raw_opts;
    uint64_t max_voxels = kDefaultMaxVoxels;
    std::vector<std::string> scene_args;
    std::string scene_name;
    bool scene_spend = false;
    std::string entropy = "model";
    bool stream = false;
    uint64_t memory = 0;  // --memory, 0: no cap
};

// What --memory counts for the program itself (its code, libraries and heap at start:
// about 22 MB resident here) on top of the codec's bounds.
constexpr uint64_t kProgramBytes = uint64_t(32) << 20;

// Options a streaming encode takes: a keep or lossless, no target.
bool streamable(const EncodeArgs& a) {
    return a.rmse == 0 && a.psnr == 0 && a.size == 0 && a.ratio == 0 && !(a.max_error > 0 && !a.keep_given);
}

void add_flags(CLI::App& app, EncodeArgs& a) {
    app.add_option("INPUT", a.input,
                   "input volume: .nrrd, .nhdr, .mha, .mhd, .nii, .nii.gz, a directory of DICOM slices, "
                   "or raw with --dims and --type")
        ->required();
    app.add_option("-o,--output", a.output, "output .wvol file")->required();
    auto* keep_opt =
        app.add_option("--keep", a.keep, "percent of wavelet detail coefficients kept (default 7)")
            ->check(CLI::Range(0.0, 100.0));
    auto* lossless_opt = app.add_flag("--lossless", a.lossless, "integer-reversible transform: bit-exact round trip")
                             ->excludes(keep_opt);
    auto* rmse_opt = app.add_option("--rmse", a.rmse,
                                    "lossy, quality target: the keep whose RMSE is E (within 1%, at or below "
                                    "where the keep's granularity allows)")
                         ->check(CLI::PositiveNumber)
                         ->excludes(keep_opt)
                         ->excludes(lossless_opt);
    app.add_option("--psnr", a.psnr,
                   "lossy, quality target: the keep whose PSNR (range of the input over RMSE) is D dB (within 0.05)")
        ->check(CLI::PositiveNumber)
        ->excludes(keep_opt)
        ->excludes(lossless_opt)
        ->excludes(rmse_opt);
    auto* size_opt = app.add_option("--size", a.size,
                                    "lossy, size target: the largest keep whose file is at most BYTES (suffixes "
                                    "k, M, G = 1000^n, Ki, Mi, Gi = 1024^n), within 1% where the keep allows")
                         ->transform(CLI::AsSizeValue(true))
                         ->excludes(keep_opt)
                         ->excludes(lossless_opt)
                         ->excludes(rmse_opt)
                         ->excludes("--psnr");
    app.add_option("--ratio", a.ratio, "lossy, size target: a file of at most the input's bytes / R")
        ->check(CLI::PositiveNumber)
        ->excludes(keep_opt)
        ->excludes(lossless_opt)
        ->excludes(rmse_opt)
        ->excludes("--psnr")
        ->excludes(size_opt);
    app.add_option("--max-error", a.max_error,
                   "lossy, a guarantee: every decoded voxel within E of the input (the file records it); "
                   "alone it picks the keep giving the smallest file, with --keep or a target it bounds that")
        ->check(CLI::PositiveNumber)
        ->excludes(lossless_opt);
    app.add_option("-T,--threads", a.threads, "worker threads, 0 = all cores")->check(CLI::Range(0, 1024));
    app.add_flag("-f,--force", a.force, "overwrite an existing output");
    app.add_flag("-q,--quiet", a.quiet, "no summary line, no progress bar");
    app.add_flag("-v,--verbose", a.verbose, "print the effective parameters");
    app.add_flag("--json", a.json, "print one JSON object with the results on stdout");
    app.add_flag("--no-progress", a.no_progress, "never draw a progress bar");
    a.raw_opts.add(app, "input");
    add_max_voxels_option(app, a.max_voxels);
    app.add_option("--series", a.series,
                   "DICOM: the SeriesInstanceUID to read when the directory holds several");
    app.add_option("--entropy", a.entropy,
                   "storage stage: model (context-modelled records, format 3.0; default) or zstd (what "
                   "2.x readers read)")
        ->check(CLI::IsMember({"model", "zstd"}));
    app.add_option("--zstd-level", a.level, "zstd level of the storage stage (default 1; 19 saves ~2%)")
        ->check(CLI::Range(1, 19));
    app.add_option(
        "--scene", a.scene_args,
        "transfer function the file is for (preset skin|bone|muscle, or a ParaView JSON / Slicer XML "
        "file), repeatable: blocks none of them can show keep only their averages");
    app.add_option("--scene-name", a.scene_name,
                   "--scene files: the preset to pick in a file holding several");
    app.add_flag("--scene-spend", a.scene_spend,
                 "spend the details hidden blocks give up on the visible ones");
    app.add_flag("--stream", a.stream,
                 "read the input 16 slices at a time and write the file as it goes, for volumes larger "
                 "than memory (raw, NRRD or MetaImage input; --lossless or --keep, with --max-error or not): the same "
                 "file, the input read three times when lossy");
    app.add_option("--memory", a.memory,
                   "cap on the encoder's memory (suffixes k, M, G, Ki, Mi, Gi): encode in memory when that "
                   "fits, else --stream when the input and options allow, else refuse (by the encoder's upper "
                   "bounds, plus 32 MiB for the program); the JSON reports the bound and the peak resident size")
        ->transform(CLI::AsSizeValue(true));
}

// The checks that need no input; -1 when they pass, else the exit code.
int check_args(const EncodeArgs& a, std::vector<render::TransferFunction>& scene_tfs,
               std::optional<io::RawLayout>& raw) {
    const std::string& tool = a.tool;
    if (a.keep <= 0 && !a.lossless) return report_error(tool, "", "--keep must be above 0"), kExitUsage;
    if (!a.scene_args.empty() && a.lossless)
        return report_error(tool, "",
                            "a scene drops details, so it needs a lossy encode (--scene with --lossless)"),
               kExitUsage;
    if (a.scene_args.empty() && (a.scene_spend || !a.scene_name.empty()))
        return report_error(tool, "", "--scene-spend and --scene-name need --scene"), kExitUsage;
    for (const std::string& s : a.scene_args) {
        auto tf = render::resolve_transfer_function(s, a.scene_name);
        if (!tf.ok()) return report_error(tool, s, tf.status());
        scene_tfs.push_back(std::move(tf).value());
    }
    if (a.stream && !streamable(a))
        return report_error(tool, "",
                            "--stream encodes at a --keep or --lossless: quality and size targets and a bound "
                            "without a keep need the whole volume"),
               kExitUsage;
    if (!a.raw_opts.given()) return -1;
    raw = a.raw_opts.layout();
    if (!raw) return report_error(tool, "", RawInputOptions::kIncomplete), kExitUsage;
    std::string lower = a.input;
    for (auto& ch : lower) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    for (const std::string e : {".nrrd", ".nhdr", ".mha", ".mhd", ".nii", ".nii.gz"})
        if (lower.size() >= e.size() && lower.compare(lower.size() - e.size(), e.size(), e) == 0)
            return report_error(
                       tool, a.input,
                       "--dims and --type apply to raw input only; " + e + " headers carry their own"),
                   kExitUsage;
    return -1;
}

void print_verbose(const EncodeArgs& a, const io::Volume& vol, const EncodeOptions& opt,
                   const std::string& label) {
    std::fprintf(
        stderr,
        "%s: input %s (%ux%ux%u %s, spacing %g %g %g), mode %s, keep %g%%, threads %d, zstd level %d\n",
        a.tool.c_str(), a.input.c_str(), vol.dims.x, vol.dims.y, vol.dims.z, voxel_type_name(vol.type),
        vol.spacing[0], vol.spacing[1], vol.spacing[2], a.lossless ? "lossless" : "lossy",
        a.lossless ? 100.0 : a.keep, a.threads, a.level);
    if (!a.scene_args.empty())
        std::fprintf(stderr, "%s: scene %s: visible values %s%s\n", a.tool.c_str(), label.c_str(),
                     format_intervals(opt.scene.visible).c_str(),
                     a.scene_spend ? ", details spent on visible blocks" : "");
}

// The file appears whole or not at all; an interrupt removes the temporary.
Status write_output(const EncodeArgs& a, const std::vector<uint8_t>& bytes) {
    io::AtomicFile out;
    Status s = out.open(a.output, io::WriteOptions{a.force});
    if (!s.ok()) return s;
    register_temp_file(out.temp_path());
    s = out.write(bytes.data(), bytes.size());
    if (s.ok()) s = out.commit();
    register_temp_file("");
    return s;
}

nlohmann::json encode_json(const EncodeArgs& a, const io::Volume& vol, const io::DicomReport* dicom,
                           const EncodeStats& st, const EncodeOptions& opt,
                           const std::vector<render::TransferFunction>& scene_tfs, double read_seconds) {
    nlohmann::json j;
    j["input"] = a.input;
    j["output"] = a.output;
    j["dims"] = {vol.dims.x, vol.dims.y, vol.dims.z};
    j["type"] = voxel_type_name(vol.type);
    j["spacing"] = {vol.spacing[0], vol.spacing[1], vol.spacing[2]};
    j["origin"] = {vol.origin[0], vol.origin[1], vol.origin[2]};
    j["direction"] = std::vector<double>(vol.direction, vol.direction + 9);
    if (dicom)
        j["dicom"] = {{"series_uid", dicom->series_uid},
                      {"slices", dicom->slices},
                      {"min_gap", dicom->min_gap},
                      {"max_gap", dicom->max_gap},
                      {"warnings", dicom->warnings}};
    j["lossless"] = a.lossless;
    j["keep_percent"] = a.lossless ? nlohmann::json(nullptr) : nlohmann::json(st.keep_percent);
    if (a.rmse > 0) j["target_rmse"] = a.rmse;
    if (a.psnr > 0) j["target_psnr_db"] = a.psnr;
    if (opt.target_bytes > 0) j["target_bytes"] = opt.target_bytes;
    if (a.max_error > 0) j["max_error_bound"] = a.max_error;
    j["limited_cells"] = st.limited_cells;
    j["limited_blocks"] = st.limited_blocks;
    j["original_bytes"] = st.original_bytes;
    j["file_bytes"] = st.file_bytes;
    j["ratio"] = eval::compression_ratio(double(st.original_bytes), double(st.file_bytes));
    j["bits_per_voxel"] = eval::bits_per_voxel(double(st.file_bytes), vol.dims.count());
    j["encode_seconds"] = st.seconds;
    j["read_seconds"] = read_seconds;
    if (a.memory > 0) j["memory_limit"] = a.memory;
    if (const uint64_t rss = peak_rss_bytes()) j["peak_rss_bytes"] = rss;
    j["threads"] = a.threads;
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
        for (const ValueInterval& v : opt.scene.visible)
            visible.push_back({json_number(v.lo), json_number(v.hi)});
        j["scene"] = {
            {"transfer_functions", names}, {"visible", visible}, {"spend_on_visible", a.scene_spend}};
    }
    return j;
}

void print_summary(const EncodeArgs& a, const io::Volume& vol, const EncodeStats& st,
                   const std::string& label) {
    std::string quality =
        a.lossless ? "lossless" : "PSNR " + eval::format_number(st.error.psnr_db, "%.2f") + " dB";
    if (a.max_error > 0)
        quality += ", max error " + eval::format_number(st.error.max_abs_error, "%.4g") + " (bound " +
                   eval::format_number(a.max_error, "%.4g") + ")";
    if (a.rmse > 0 || a.psnr > 0 || a.size > 0 || a.ratio > 0 || (a.max_error > 0 && !a.keep_given))
        quality += ", RMSE " + eval::format_number(st.error.rmse, "%.4g") + " at keep " +
                   eval::format_number(st.keep_percent, "%.3g") + "%";
    std::string scene_part;
    if (!a.scene_args.empty())
        scene_part = ", scene " + label + ": " + std::to_string(st.hidden_blocks) + " hidden blocks, " +
                     std::to_string(st.dropped_details) + " details dropped" +
                     (a.scene_spend ? " and spent" : "");
    std::fprintf(stderr, "%s: %s -> %s: %s -> %s (%.2f:1, %.3f bits/voxel), %s%s, %.2f s\n", a.tool.c_str(),
                 a.input.c_str(), a.output.c_str(), human_bytes(double(st.original_bytes)).c_str(),
                 human_bytes(double(st.file_bytes)).c_str(),
                 eval::compression_ratio(double(st.original_bytes), double(st.file_bytes)),
                 eval::bits_per_voxel(double(st.file_bytes), vol.dims.count()), quality.c_str(),
                 scene_part.c_str(), st.seconds);
}

EncodeOptions encode_options(const EncodeArgs& a, const io::Volume& vol,
                             const std::vector<render::TransferFunction>& scene_tfs) {
    EncodeOptions opt;
    opt.keep_percent = a.keep;
    opt.target_rmse = a.rmse;
    opt.target_psnr_db = a.psnr;
    opt.target_bytes = a.ratio > 0 ? uint64_t(double(vol.view().bytes()) / a.ratio) : a.size;
    opt.max_error = a.max_error;
    // The bound alone chooses the keep.
    if (a.max_error > 0 && !a.keep_given) opt.keep_percent = 0;
    opt.lossless = a.lossless;
    opt.threads = a.threads;
    opt.zstd_level = a.level;
    opt.entropy = a.entropy == "zstd" ? EntropyStage::kZstd : EntropyStage::kModel;
    opt.max_voxels = a.max_voxels;
    if (!scene_tfs.empty()) {
        opt.scene = render::make_scene(scene_tfs);
        opt.spend_on_visible = a.scene_spend;
    }
    return opt;
}

// --stream: the input read slab by slab, the file written as it goes (encode_streaming.h).
// Under MPI, ranks other than 0 keep stderr quiet while every rank checks the same
// arguments; speak() gives it back for the encode, whose failures are each rank's own.
class RankVoice {
public:
    explicit RankVoice(const render::Distributed& dist) {
        if (!dist.active() || dist.rank() == 0) return;
        saved_ = ::dup(STDERR_FILENO);
        const int null = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
        if (null >= 0) ::dup2(null, STDERR_FILENO), ::close(null);
    }
    ~RankVoice() { speak(); }
    void speak() {
        if (saved_ < 0) return;
        ::dup2(saved_, STDERR_FILENO);
        ::close(saved_);
        saved_ = -1;
    }

private:
    int saved_ = -1;
};

// Gaps and uneven slice spacing do not stop the encode, but the user must see them.
void print_dicom_report(const EncodeArgs& a, const io::DicomReport& r) {
    for (const std::string& w : r.warnings)
        std::fprintf(stderr, "%s: %s: warning: %s\n", a.tool.c_str(), a.input.c_str(), w.c_str());
    if (a.verbose)
        std::fprintf(stderr, "%s: %s: DICOM series %s, %zu slices, gaps %g to %g mm\n", a.tool.c_str(),
                     a.input.c_str(), r.series_uid.c_str(), r.slices, r.min_gap, r.max_gap);
}

// The scene's transfer functions, and their names for the summary ("skin, bone").
struct SceneArgs {
    std::vector<render::TransferFunction> tfs;
    std::string label;
};

// `opened`: the input's stream when the caller has opened it already (--memory's probe).
int encode_streamed(const EncodeArgs& a, const SceneArgs& scene, const std::optional<io::RawLayout>& raw,
                    eval::Clock::time_point t_read, render::Distributed& dist, RankVoice& voice,
                    std::unique_ptr<io::VolumeStream> opened = nullptr) {
    auto stream = opened ? Result<std::unique_ptr<io::VolumeStream>>(std::move(opened))
                         : io::VolumeStream::open(a.input, raw, io::ReadLimits{a.max_voxels}, io::DicomOptions{a.series});
    if (!stream.ok()) return report_error(a.tool, a.input, stream.status());
    const io::Volume& shape = (*stream)->shape();
    if (const io::DicomReport* dicom = (*stream)->dicom_report()) print_dicom_report(a, *dicom);
    const double read_seconds = eval::seconds_since(t_read);  // the header only
    EncodeOptions opt = encode_options(a, shape, scene.tfs);
    const uint64_t memory_bound = kProgramBytes + encode_streaming_memory_bound(shape.view(), opt);
    if (a.memory > 0 && memory_bound > a.memory)
        return report_error(a.tool, a.input,
                            "needs about " + human_bytes(double(memory_bound)) + " streamed, above --memory " +
                                human_bytes(double(a.memory)));
    ProgressBar bar("encoding", !a.quiet && !a.no_progress && stderr_is_tty());
    opt.progress = [&](double f) { bar.update(f); };
    if (a.verbose) print_verbose(a, shape, opt, scene.label);
    bool output_failed = false;
    voice.speak();
    auto st = encode_streaming_to(**stream, a.output, a.force, opt, output_failed, dist, a.tool, a.input);
    bar.finish();
    if (!st.ok()) return report_error(a.tool, output_failed ? a.output : a.input, st.status());
    if (!a.quiet) print_summary(a, shape, *st, scene.label);
    if (a.json) {
        nlohmann::json j = encode_json(a, shape, (*stream)->dicom_report(), *st, opt, scene.tfs, read_seconds);
        j["stream"] = true;
        j["memory_bound"] = memory_bound;
        std::cout << j.dump() << std::endl;
    }
    return kExitOk;
}

}  // namespace

int cmd_encode(int argc, char** argv) {
    EncodeArgs a;
    a.tool = argv[0];
    CLI::App app{
        "Compress a volume (NRRD, MetaImage, NIfTI, a DICOM series directory, or raw) into a .wvol file.",
        a.tool};
    add_flags(app, a);
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    a.keep_given = app.count("--keep") > 0;
    // Under mpirun the ranks share one streaming encode; they check the same arguments, so
    // only rank 0 speaks until the encode (where a rank's own failure is its to report).
    render::Distributed dist;
    RankVoice voice(dist);
    if (dist.active()) {
        a.stream = true;
        if (dist.rank() != 0) a.quiet = true, a.json = false, a.no_progress = true;
    }
    SceneArgs scene;
    std::optional<io::RawLayout> raw;
    if (int rc = check_args(a, scene.tfs, raw); rc >= 0) return rc;
    const std::vector<render::TransferFunction>& scene_tfs = scene.tfs;
    const std::string& scene_label = scene.label;
    for (const auto& tf : scene_tfs) scene.label += (scene.label.empty() ? "" : ", ") + tf.name;
    if (!a.force && path_exists(a.output))
        return report_error(a.tool, a.output, "already exists (use -f to overwrite)");
    install_signal_handlers();

    const auto t_read = eval::now();
    const bool dicom = is_directory(a.input) || (!raw && io::is_dicom_file(a.input));
    if (!a.series.empty() && !dicom)
        return report_error(a.tool, a.input, "--series applies to a directory of DICOM slices only"),
               kExitUsage;
    if (a.stream) return encode_streamed(a, scene, raw, t_read, dist, voice);
    if (a.memory > 0) {
        // Streamable input tells its shape from its header: stream when memory is short.
        auto probe = io::VolumeStream::open(a.input, raw, io::ReadLimits{a.max_voxels}, io::DicomOptions{a.series});
        if (probe.ok()) {
            const VolumeView shape = (*probe)->shape().view();
            EncodeOptions o = encode_options(a, (*probe)->shape(), scene_tfs);
            const uint64_t in_memory = kProgramBytes + shape.bytes() + encode_memory_bound(shape, o);
            if (in_memory > a.memory) {
                const uint64_t streaming = kProgramBytes + encode_streaming_memory_bound(shape, o);
                if (!streamable(a) || streaming > a.memory)
                    return report_error(a.tool, a.input,
                                        "needs about " + human_bytes(double(in_memory)) + " to encode in memory" +
                                            (streamable(a) ? " and " + human_bytes(double(streaming)) + " streamed"
                                                           : " (these options need the whole volume)") +
                                            ", above --memory " + human_bytes(double(a.memory)));
                return encode_streamed(a, scene, raw, t_read, dist, voice, std::move(probe).value());
            }
        }
    }
    io::DicomReport dicom_report;
    auto vol = dicom ? io::read_dicom_series(a.input, io::DicomOptions{a.series},
                                             io::ReadLimits{a.max_voxels}, &dicom_report)
                     : io::read_volume(a.input, raw, io::ReadLimits{a.max_voxels});
    if (!vol.ok()) return report_error(a.tool, a.input, vol.status());
    if (dicom) print_dicom_report(a, dicom_report);
    const double read_seconds = eval::seconds_since(t_read);

    EncodeOptions opt = encode_options(a, *vol, scene_tfs);
    if (a.ratio > 0 && opt.target_bytes == 0) return report_error(a.tool, a.input, "--ratio leaves no bytes");
    const uint64_t memory_bound = kProgramBytes + vol->view().bytes() + encode_memory_bound(vol->view(), opt);
    if (a.memory > 0 && memory_bound > a.memory)
        return report_error(a.tool, a.input,
                            "needs about " + human_bytes(double(memory_bound)) + " to encode, above --memory " +
                                human_bytes(double(a.memory)) + " (and its format cannot be streamed)");
    ProgressBar bar("encoding", !a.quiet && !a.no_progress && stderr_is_tty());
    opt.progress = [&](double f) { bar.update(f); };
    if (a.verbose) print_verbose(a, *vol, opt, scene_label);
    auto enc = encode(vol->view(), opt);
    bar.finish();
    if (!enc.ok()) return report_error(a.tool, a.input, enc.status());
    Status s = write_output(a, enc->bytes);
    if (!s.ok()) return report_error(a.tool, a.output, s);
    if (!a.quiet) print_summary(a, *vol, enc->stats, scene_label);
    if (a.json) {
        nlohmann::json j = encode_json(a, *vol, dicom ? &dicom_report : nullptr, enc->stats, opt, scene_tfs,
                                       read_seconds);
        j["stream"] = false;
        j["memory_bound"] = memory_bound;
        std::cout << j.dump() << std::endl;
    }
    return kExitOk;
}

}  // namespace wvol::cli
