// `wvol report ORIGINAL FILE.wvol`: the error of a .wvol file against its original
// (figures, error histogram, worst block, slice images). `wvol report ORIGINAL --sweep`:
// wvol at many keeps beside zfp and zstd on the same volume, written as CSV and JSON and
// drawn by the embedded bench/charts.gp. `wvol report --stability`: the stability suite.
// Each mode is an engine of the evaluation library (report.h, sweep.h, stability_suite.h).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>

#include "app.h"
#include "commands.h"
#include "decode_against.h"
#include "wvol/eval/report.h"
#include "wvol/eval/stability_suite.h"
#include "wvol/eval/sweep.h"
#include "wvol/eval/timing.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::cli {
namespace {

struct CommonArgs {
    std::string tool, original;
    std::optional<io::RawLayout> raw;
    uint64_t max_voxels = kDefaultMaxVoxels;
    int threads = 0;
    bool force = false, json = false, quiet = false;
};

int usage_error(const std::string& tool, const std::string& message) {
    return report_error(tool, "", message), kExitUsage;
}

// The slice images of `report` (refusing existing ones without -f, checked up front).
int write_slices(const CommonArgs& a, const std::string& dir, const VolumeView& orig, const VolumeView& dec,
                 eval::FileReport& r) {
    Status s = eval::make_directory(dir);
    if (!s.ok()) return report_error(a.tool, dir, s);
    for (int p = 0; p < eval::kSlicePlanes; ++p) {
        const std::string path = eval::slice_path(dir, p);
        auto out =
            eval::write_slice(path, p, orig, dec, r.quality.original_min, r.quality.original_max, a.force);
        if (!out.ok()) return report_error(a.tool, path, out.status());
        r.slices.push_back(*out);
    }
    return kExitOk;
}

int run_file_report(const CommonArgs& a, const std::string& file, const std::string& slices_dir) {
    const std::string& tool = a.tool;
    for (int p = 0; p < eval::kSlicePlanes && !slices_dir.empty(); ++p)
        if (!a.force && path_exists(eval::slice_path(slices_dir, p)))
            return report_error(tool, eval::slice_path(slices_dir, p),
                                "already exists (use -f to overwrite)");
    auto orig = io::read_volume(a.original, a.raw, io::ReadLimits{a.max_voxels});
    if (!orig.ok()) return report_error(tool, a.original, orig.status());
    auto cv = CompressedVolume::open(file, open_options(a.max_voxels, a.threads));
    if (!cv.ok()) return report_error(tool, file, cv.status());
    const VolumeInfo& info = cv->info();
    std::vector<uint8_t> decoded;
    if (int rc = decode_against(tool, file, *cv, *orig, a.original, a.threads, decoded); rc != kExitOk) return rc;
    VolumeView dv = orig->view();
    dv.data = decoded.data();
    eval::FileReport r;
    r.original = a.original;
    r.file = file;
    r.dims = info.dims;
    r.type = info.type;
    std::copy(orig->spacing, orig->spacing + 3, r.spacing);
    r.lossless = info.lossless;
    r.keep_percent = info.keep_percent;
    r.original_bytes = orig->data.size();
    r.file_bytes = info.file_bytes;
    r.quality = eval::measure_quality(orig->view(), dv);
    if (!slices_dir.empty())
        if (int rc = write_slices(a, slices_dir, orig->view(), dv, r); rc != kExitOk) return rc;
    // A recorded bound is confirmed against the original, or the report fails.
    const bool bounded = info.max_error > 0;
    const bool holds = !bounded || r.quality.max_abs_error <= info.max_error;
    if (a.json) {
        nlohmann::json j = eval::file_report_json(r);
        j["max_error_bound"] = bounded ? nlohmann::json(info.max_error) : nlohmann::json(nullptr);
        j["bound_holds"] = bounded ? nlohmann::json(holds) : nlohmann::json(nullptr);
        std::cout << j.dump(2) << std::endl;
    } else {
        std::fputs(eval::file_report_text(r).c_str(), stdout);
        if (bounded)
            std::printf("bound:       every voxel within %s: %s (max error %s)\n",
                        eval::format_number(info.max_error, "%.6g").c_str(), holds ? "holds" : "VIOLATED",
                        eval::format_number(r.quality.max_abs_error, "%.6g").c_str());
    }
    if (!holds)
        return report_error(tool, file, "a voxel is " + eval::format_number(r.quality.max_abs_error, "%.6g") +
                                            " off, above the recorded bound of " +
                                            eval::format_number(info.max_error, "%.6g"));
    return kExitOk;
}

// --sweep, --tolerances and --name into the sweep's options; -1 when they are good.
int sweep_settings(const CommonArgs& a, const std::string& sweep, const std::string& tolerances,
                   eval::SweepOptions& o) {
    auto keeps = parse_number_list(sweep);
    if (!keeps || keeps->empty())
        return usage_error(a.tool, "--sweep takes keep percentages separated by commas");
    for (double k : *keeps)
        if (!(k > 0 && k <= 100)) return usage_error(a.tool, "--sweep keeps must be in (0, 100]");
    std::sort(keeps->begin(), keeps->end());
    keeps->erase(std::unique(keeps->begin(), keeps->end()), keeps->end());
    o.keeps = *keeps;
    if (!tolerances.empty()) {
        auto t = parse_number_list(tolerances);
        if (!t) return usage_error(a.tool, "--tolerances takes numbers separated by commas");
        for (double x : *t)
            if (!(x > 0) || !std::isfinite(x)) return usage_error(a.tool, "--tolerances must be above 0");
        o.tolerances = *t;
    }
    if (o.name.empty()) o.name = eval::dataset_name(a.original);
    if (!eval::valid_dataset_name(o.name))
        return usage_error(
            a.tool, "dataset name '" + o.name + "' needs letters, digits, '_', '-' or '.' (use --name)");
    return -1;
}

// Refuses existing outputs before minutes of work; says whether the charts script is to be
// written (it is not when DIR holds this build's copy).
int check_sweep_outputs(const CommonArgs& a, const eval::SweepFiles& f, bool charts, bool& write_script) {
    std::vector<std::string> outputs = {f.csv, f.json};
    if (charts) outputs.insert(outputs.end(), f.charts.begin(), f.charts.end());
    if (!a.force)
        for (const auto& p : outputs)
            if (path_exists(p)) return report_error(a.tool, p, "already exists (use -f to overwrite)");
    write_script = charts;
    if (charts && path_exists(f.script)) {
        auto old = io::read_file(f.script, 1 << 24);
        if (old.ok() && std::string(old->begin(), old->end()) == eval::sweep_charts_script())
            write_script = false;
        else if (!a.force)
            return report_error(a.tool, f.script,
                                "already exists and differs from this build's charts.gp (use -f)");
    }
    return -1;
}

int run_sweep(const CommonArgs& a, const std::string& sweep, const std::string& out_dir, int repeat,
              const std::string& tolerances, const std::string& name, bool charts) {
    eval::SweepOptions o;
    o.name = name;
    if (int rc = sweep_settings(a, sweep, tolerances, o); rc >= 0) return rc;
    const eval::SweepFiles f = eval::sweep_files(out_dir, o.name);
    bool write_script = false;
    if (int rc = check_sweep_outputs(a, f, charts, write_script); rc >= 0) return rc;
    Status s = eval::make_directory(out_dir);
    if (!s.ok()) return report_error(a.tool, out_dir, s);

    auto vol = io::read_volume(a.original, a.raw, io::ReadLimits{a.max_voxels});
    if (!vol.ok()) return report_error(a.tool, a.original, vol.status());
    o.input = a.original;
    o.repeat = repeat;
    o.threads_all = eval::resolve_threads(a.threads);
    o.max_voxels = a.max_voxels;
    o.log = stderr_log(a.tool, a.quiet);
    auto result = eval::run_sweep(*vol, o);
    if (!result.ok()) return report_error(a.tool, a.original, result.status());
    const std::string csv = eval::sweep_csv(*result), js = eval::sweep_json(*result).dump(2) + "\n";
    s = io::write_file_atomic(f.csv, csv.data(), csv.size(), io::WriteOptions{a.force});
    if (!s.ok()) return report_error(a.tool, f.csv, s);
    s = io::write_file_atomic(f.json, js.data(), js.size(), io::WriteOptions{a.force});
    if (!s.ok()) return report_error(a.tool, f.json, s);
    if (a.json)
        std::cout << js << std::flush;
    else
        std::fputs(eval::sweep_tables(*result).c_str(), stdout);

    std::string drawn;
    if (charts) {
        auto files = eval::draw_sweep_charts(f, out_dir, o.name, write_script, stderr_log(a.tool));
        if (!files.ok()) return report_error(a.tool, "", files.status());
        for (const std::string& c : *files) drawn += " " + c;
    }
    if (a.json) return kExitOk;
    std::printf("\nwrote %s %s%s%s\n", f.csv.c_str(), f.json.c_str(), drawn.empty() ? "" : ";",
                drawn.c_str());
    for (const auto& n : result->notes) std::printf("note: %s\n", n.c_str());
    return kExitOk;
}

// Prints the table (or JSON); with a nonempty out_dir also writes stability.md, .csv and
// .json there (refusing to overwrite without `force`).
int run_stability(const std::string& tool, const std::string& out_dir, bool json, bool force) {
    const char* names[] = {"stability.md", "stability.csv", "stability.json"};
    if (!out_dir.empty()) {
        std::error_code ec;
        std::filesystem::create_directories(out_dir, ec);
        if (ec) return report_error(tool, out_dir, "cannot create the folder: " + ec.message());
        for (const char* n : names) {
            const std::string p = out_dir + "/" + n;
            if (!force && path_exists(p))
                return report_error(tool, p, "already exists (use -f to overwrite)");
        }
    }
    const std::vector<eval::StabilityRow> rows = eval::run_stability_suite();
    const std::string md = eval::stability_markdown(rows), table_csv = eval::stability_csv(rows),
                      js = eval::stability_json(rows).dump(1) + "\n";
    std::fputs((json ? js : md).c_str(), stdout);
    if (out_dir.empty()) return kExitOk;
    const std::string* bodies[] = {&md, &table_csv, &js};
    for (int i = 0; i < 3; ++i) {
        const std::string p = out_dir + "/" + names[i];
        Status s = io::write_file_atomic(p, bodies[i]->data(), bodies[i]->size(), io::WriteOptions{true});
        if (!s.ok()) return report_error(tool, p, s);
    }
    return kExitOk;
}

}  // namespace

int cmd_report(int argc, char** argv) {
    CommonArgs a;
    a.tool = argv[0];
    CLI::App app{
        "Compare a .wvol file with its original (quality figures, error histogram, worst block, slice "
        "images); with --sweep, measure wvol at many keeps beside zfp and zstd; with --stability, run\n"
        "every adversarial volume (wvol phantom --kind list) through wvol, zfp and zstd.",
        a.tool};
    std::string file, slices, sweep, out_dir, tolerances, name;
    int repeat = 3;
    bool no_charts = false, stability = false;
    RawInputOptions raw_opts;
    // Not required by the parser: a mode without ORIGINAL (--stability) may come.
    app.add_option(
        "ORIGINAL", a.original,
        "original volume: .nrrd, .nhdr, .mha, .mhd, .nii, .nii.gz, a directory of DICOM slices, or raw "
        "with --dims and --type");
    app.add_option("FILE", file, ".wvol file to compare with ORIGINAL (not with --sweep)");
    app.add_flag("--json", a.json, "print one JSON object on stdout instead of text");
    app.add_option("--slices", slices,
                   "write axial.png, coronal.png, sagittal.png (middle slices) into this directory");
    app.add_flag("-f,--force", a.force, "overwrite existing outputs");
    app.add_option("--sweep", sweep, "keep percentages to sweep, e.g. 1,2,3,5,7,10,15,20 (needs --out)");
    app.add_option("--out", out_dir, "sweep: directory for results-NAME.csv/json, charts.gp and the charts");
    app.add_option("--repeat", repeat, "sweep: runs per contender; speeds are medians (default 3)")
        ->check(CLI::Range(1, 100));
    app.add_option("--tolerances", tolerances,
                   "sweep: zfp tolerances (default: powers of two around wvol's RMSE)");
    app.add_option("--name", name, "sweep: dataset name (default: ORIGINAL's base name without extension)");
    app.add_flag("--no-charts", no_charts, "sweep: write the CSV and JSON only, do not run gnuplot");
    app.add_option("-T,--threads", a.threads,
                   "threads of the decode, and of the sweep's \"all threads\" runs; 0 = all cores")
        ->check(CLI::Range(0, 1024));
    app.add_flag("-q,--quiet", a.quiet, "sweep: no progress lines on stderr");
    app.add_flag(
        "--stability", stability,
        "the stability table: every adversarial case, for wvol, zfp and zstd (--out DIR also writes it)");
    raw_opts.add(app, "ORIGINAL");
    add_max_voxels_option(app, a.max_voxels);
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;

    if (raw_opts.given()) {
        a.raw = raw_opts.layout();
        if (!a.raw) return usage_error(a.tool, RawInputOptions::kIncomplete);
    }
    const bool sweeping = !sweep.empty();
    if (stability) {
        if (!a.original.empty() || sweeping || !slices.empty())
            return usage_error(a.tool,
                               "--stability makes its own volumes: give no ORIGINAL, --sweep or --slices");
        return run_stability(a.tool, out_dir, a.json, a.force);
    }
    const char* kNeedOriginal = "give ORIGINAL and FILE.wvol, or ORIGINAL --sweep KEEPS --out DIR";
    if (a.original.empty()) return usage_error(a.tool, kNeedOriginal);
    if (sweeping) {
        if (!file.empty()) return usage_error(a.tool, "--sweep compresses ORIGINAL itself: give no FILE");
        if (out_dir.empty()) return usage_error(a.tool, "--sweep needs --out DIR");
        if (!slices.empty()) return usage_error(a.tool, "--slices applies to a FILE report, not to --sweep");
        return run_sweep(a, sweep, out_dir, repeat, tolerances, name, !no_charts);
    }
    if (file.empty()) return usage_error(a.tool, kNeedOriginal);
    if (!out_dir.empty() || !tolerances.empty() || !name.empty() || no_charts || app.count("--repeat"))
        return usage_error(a.tool,
                           "--out, --repeat, --tolerances, --name and --no-charts apply to --sweep only");
    return run_file_report(a, file, slices);
}

}  // namespace wvol::cli
