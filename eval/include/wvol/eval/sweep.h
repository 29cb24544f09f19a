// wvol eval: the sweep (`wvol report ORIGINAL --sweep`): wvol at many keeps and lossless
// beside zfp and zstd on one volume, every contender measured by quality.h, speeds as
// medians over repeated runs at 1 thread and at all threads.
//
// zfp is compared three ways: a tolerance sweep over powers of two (`zfp`), zfp at each
// wvol keep's RMSE, measured (`zfp_matched`: tolerance 2^k / s with s in [1, 2) found by
// regula falsi, RMSE within 0.5%), and its size log-log interpolated between the
// bracketing powers of two (`zfp_interp`, a cross-check of the matched size).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "wvol/eval/log.h"
#include "wvol/status.h"
#include "wvol/volume_io.h"

namespace wvol::eval {

struct SweepOptions {
    std::string name;                // dataset name: rows and file names (valid_dataset_name)
    std::string input;               // the original's path, as the tool was given it
    std::vector<double> keeps;       // keep percentages in (0, 100], sorted, no repeats
    std::vector<double> tolerances;  // zfp tolerances; empty: powers of two around wvol's RMSE
    int repeat = 3;                  // runs per contender; speeds are medians
    int threads_all = 1;             // threads of the "all threads" runs (resolved, >= 1)
    uint64_t max_voxels = uint64_t(1) << 34;
    Log log;  // progress lines and notes as they come; may be empty
};

// One contender at one setting; nullopt where a figure was not measured.
struct SweepRow {
    std::string method, setting;  // "wvol" "keep=7", "zstd" "level=3", "zfp" "tol=0.5", ...
    std::optional<double> tolerance;
    uint64_t bytes = 0;
    double ratio = 0, bits_per_voxel = 0, rmse = 0, psnr_db = 0, snr_db = 0;
    std::optional<double> max_abs_error;
    std::optional<double> encode_mbps_1t, encode_mbps_all, decode_mbps_1t, decode_mbps_all;
    nlohmann::json extra = nlohmann::json::object();  // method-specific details for the JSON
};

struct SweepResult {
    SweepOptions options;  // as run (log dropped)
    Dims dims;
    VoxelType type = VoxelType::kI16;
    double spacing[3] = {1, 1, 1};
    uint64_t original_bytes = 0;
    std::vector<SweepRow> rows;
    std::vector<std::string> notes;  // what a reader of the results must know

    const SweepRow* find(const std::string& method, const std::string& setting) const;
};

// wvol is the subject: a wvol failure is the error returned. zfp's and zstd's failures
// become notes and leave their rows out.
Result<SweepResult> run_sweep(const io::Volume& volume, const SweepOptions& options);

// The results as CSV (one header line, one line per row), JSON, and the Markdown tables
// the tool prints (every row; zfp at wvol's RMSE; the paper's Table 1).
std::string sweep_csv(const SweepResult& result);
nlohmann::json sweep_json(const SweepResult& result);
std::string sweep_tables(const SweepResult& result);

// "../shared/data/vhm_head.nhdr" -> "vhm_head"; and whether a name is safe in file names
// (letters, digits, '_', '-', '.'; not starting with '.'; at most 100 characters).
std::string dataset_name(const std::string& path);
bool valid_dataset_name(const std::string& name);

// Where a sweep's outputs go in `dir`: results-NAME.csv and .json, the charts script, and
// the charts it draws (rd-, speed- and maxerr-NAME.png and .svg).
struct SweepFiles {
    std::string csv, json, script;
    std::vector<std::string> charts;
};
SweepFiles sweep_files(const std::string& dir, const std::string& name);

// bench/charts.gp as built into the library (a placeholder that draws nothing when it did
// not exist at build time).
std::string sweep_charts_script();

// The charts, by gnuplot from PATH into `dir`, writing files.script first when
// `write_script`. Without gnuplot (charts are optional) it says so through `log` and draws
// nothing. Returns the chart files that exist afterwards; an error names the script.
Result<std::vector<std::string>> draw_sweep_charts(const SweepFiles& files, const std::string& dir,
                                                   const std::string& name, bool write_script,
                                                   const Log& log);

}  // namespace wvol::eval
