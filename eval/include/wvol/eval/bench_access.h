// wvol eval: the random-access benchmark (`wvol bench access`, the paper's Table 2),
// measured side by side in one process: random voxel fetches, cell-wise decoding of all
// cells and of the cells that cross an iso value, and full decodes, for the raw array,
// wvol at each keep, and zfp's read-only compressed array at the same RMSE (when built in).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "wvol/volume_io.h"

namespace wvol::eval {

struct AccessBenchOptions {
    std::vector<double> keeps;   // wvol keeps, each with a zfp array at its RMSE
    int repeat = 5;              // runs; times are medians
    double iso = -500;           // the value "skin" cells cross
    uint64_t fetches = 1000000;  // random voxel fetches per run
};

struct AccessContender {
    std::string name;  // "wvol_7", "zfp_7"
    double keep = 0;
    uint64_t bytes = 0;
    double rmse = 0;       // wvol: the encoder's; zfp: compare_volumes' on float32
    double tolerance = 0;  // zfp's accuracy
    // Seconds per run; zfp has random_s and decode_1t_s only.
    std::vector<double> random_s, gather_s, cells_all_s, cells_skin_s, decode_1t_s, decode_all_s;
};

struct AccessBench {
    std::string input;
    Dims dims;
    VoxelType type = VoxelType::kI16;
    AccessBenchOptions options;
    uint64_t cells_all = 0, cells_skin = 0;
    std::vector<double> raw_random_s, raw_all_s, raw_skin_s;  // the uncompressed array
    std::vector<AccessContender> wvol, zfp;
};

Result<AccessBench> run_access_bench(const io::Volume& volume, const std::string& input,
                                     const AccessBenchOptions& options);

// The `--json` object, and the Markdown table with its notes.
nlohmann::json access_bench_json(const AccessBench& bench);
std::string access_bench_table(const AccessBench& bench);

}  // namespace wvol::eval
