// `wvol bench mpi-model RUN.json...`: the tile-pool model of wvol/eval/bench_mpi_model.h,
// its CSVs and charts. Each RUN.json is `wvol render --json` of one process (one thread
// gives single-core tile times).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "app.h"
#include "commands.h"
#include "wvol/eval/bench_mpi_model.h"
#include "wvol/eval/gnuplot.h"

namespace wvol::cli {

int cmd_bench_mpi_model(int argc, char** argv) {
    const std::string tool = std::string(argv[0]);
    CLI::App app{
        "Simulates the dynamic tile pool on many ranks from per-tile times of `wvol render --json`\n"
        "(one process), on Gigabit Ethernet and an HPC interconnect (or --latency-us/--bandwidth-mbps).",
        tool};
    std::vector<std::string> inputs;
    std::string ranks_arg = "1,2,4,8,16,32,64,128,256,512,1024", out_dir = "bench/results",
                charts_dir = "bench/charts", script = "bench/mpi_model.gp";
    double latency_us = -1, bandwidth_mbps = -1;
    int tiles_at = 64;
    bool json = false, force = false;
    app.add_option("RUN", inputs,
                   "`wvol render --json` outputs of one process (e.g. one with --tile 16, one with 32)")
        ->required();
    app.add_option("--ranks", ranks_arg, "rank counts (default 1,2,4,...,1024)");
    app.add_option("--latency-us", latency_us, "one-way latency in microseconds (with --bandwidth-mbps)");
    app.add_option("--bandwidth-mbps", bandwidth_mbps, "bandwidth in MB/s");
    CLI::Option* tiles_opt = app.add_option(
        "--tiles-at", tiles_at,
        "rank count, one of --ranks, whose tiles per rank are listed (default 64, or the largest of "
        "--ranks)");
    app.add_option("--out", out_dir,
                   "folder for mpi-model.csv and mpi-model-tiles.csv (default bench/results)");
    app.add_option("--charts", charts_dir, "folder for the charts (default bench/charts; '' for none)");
    app.add_option("--script", script, "gnuplot script (default bench/mpi_model.gp)");
    app.add_flag("--json", json, "print the table as JSON");
    app.add_flag("-f,--force", force, "overwrite existing outputs");
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;

    auto rank_list = parse_number_list(ranks_arg);
    if (!rank_list || rank_list->empty())
        return report_error(tool, "", "--ranks takes counts separated by commas"), kExitUsage;
    std::vector<int> ranks;
    for (double r : *rank_list) {
        if (!(r >= 1 && r <= 1 << 20 && r == std::floor(r)))
            return report_error(tool, "", "--ranks: counts must be whole numbers from 1 to 2^20"), kExitUsage;
        ranks.push_back(int(r));
    }
    // The tiles chart draws the listed count: one the model has not run draws nothing.
    if (std::find(ranks.begin(), ranks.end(), tiles_at) == ranks.end()) {
        if (tiles_opt->count() > 0)
            return report_error(tool, "", "--tiles-at must be one of the --ranks counts"), kExitUsage;
        tiles_at = *std::max_element(ranks.begin(), ranks.end());
    }
    std::vector<eval::Network> nets = eval::default_networks();
    if (latency_us >= 0 || bandwidth_mbps > 0) {
        if (!(latency_us >= 0) || !(bandwidth_mbps > 0))
            return report_error(tool, "", "--latency-us and --bandwidth-mbps go together"), kExitUsage;
        nets = {{"custom", latency_us * 1e-6, bandwidth_mbps * 1e6}};
    }
    std::vector<eval::TileRun> runs;
    for (const std::string& in : inputs) {
        auto r = eval::load_tile_run(in);
        if (!r.ok()) return report_error(tool, in, r.status());
        runs.push_back(std::move(r).value());
    }

    const eval::MpiModel m = eval::model_tile_pool(runs, nets, ranks, tiles_at);
    std::error_code ec;
    std::filesystem::create_directories(out_dir, ec);
    const std::string csv_path = out_dir + "/mpi-model.csv", tiles_path = out_dir + "/mpi-model-tiles.csv";
    for (const auto& [path, text] : {std::pair{csv_path, &m.csv}, std::pair{tiles_path, &m.tiles_csv}}) {
        Status s = io::write_file_atomic(path, text->data(), text->size(), io::WriteOptions{force});
        if (!s.ok()) return report_error(tool, path, s);
    }
    if (json)
        std::printf("%s\n", m.json.dump(1).c_str());
    else
        std::fputs(m.csv.c_str(), stdout);
    if (charts_dir.empty()) return kExitOk;
    const std::string vars =
        "csv=" + eval::gnuplot_quote(csv_path) + "; tiles=" + eval::gnuplot_quote(tiles_path) +
        "; outdir=" + eval::gnuplot_quote(charts_dir) + "; tiles_at=" + std::to_string(tiles_at);
    Status cs = eval::draw_charts(script, charts_dir, vars, stderr_log(tool));
    return cs.ok() ? kExitOk : report_error(tool, "", cs);
}

}  // namespace wvol::cli
