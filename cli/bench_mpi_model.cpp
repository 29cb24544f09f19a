// `wvol bench mpi-model RUN.json...`: the paper's dynamic tile pool on 1 to 1024 ranks,
// simulated from per-tile render times measured here, for networks this machine does not
// have. Each RUN.json is `wvol render --json` of one process (one thread gives single-core
// tile times); its tile size and per-tile seconds drive the model.
//
// The model, event by event: a free rank takes the next run of tiles from the counter on
// rank 0 (the renderer's runs in render::tile_order, render::tile_run_length), paying two
// one-sided round trips (read, then fetch-and-add: 4 latencies; nothing on rank 0, which
// holds the counter); it renders them for their measured
// times; when the counter is exhausted (one more round trip) it is done. Then rank 0
// receives every other rank's pixels (16 bytes each, float RGBA; empty tiles as their
// 8-byte index alone) one message after
// another through its own link: latency + bytes / bandwidth each. Replication (a binomial
// broadcast of the .wvol: ceil(log2 ranks) steps of latency + size / bandwidth) is reported
// apart, as in the paper. Not modelled: cache effects (a rank's tiles are less contiguous
// than one process's, so it decodes a little more), contention for the counter, and
// overlap of gathering with rendering.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <queue>
#include <sstream>
#include <string>
#include <vector>

#include "app.h"
#include "bench_util.h"
#include "common.h"
#include "gnuplot.h"
#include "wvol/render.h"
#include "wvol/volume_io.h"

namespace wvol::cli {
namespace {

struct Run {
    std::string path;
    uint32_t tile = 0, width = 0, height = 0;
    std::vector<double> seconds;  // per tile index
    std::vector<uint8_t> empty;   // per tile index: all pixels 0 (sent as an index alone)
    uint64_t file_bytes = 0;      // the .wvol's size, for the broadcast
};

struct Network {
    std::string name;
    double latency_s, bytes_per_s;
};

struct Outcome {
    double time_s, speedup, efficiency, comm_ratio, broadcast_s;
    uint64_t min_tiles, max_tiles;
    std::vector<uint64_t> tiles_per_rank;
};

Outcome simulate(const Run& run, const Network& net, int ranks) {
    const uint64_t n = run.seconds.size();
    double serial = 0;
    for (double s : run.seconds) serial += s;
    const double take_cost = 4 * net.latency_s;
    using Slot = std::pair<double, int>;  // (free at, rank): earliest first, then lowest rank
    std::priority_queue<Slot, std::vector<Slot>, std::greater<>> free;
    for (int r = 0; r < ranks; ++r) free.push({0.0, r});
    std::vector<uint64_t> tiles(size_t(ranks), 0), full(size_t(ranks), 0);
    std::vector<double> busy(size_t(ranks), 0), comm(size_t(ranks), 0), done(size_t(ranks), 0);
    const uint32_t tiles_x = (run.width + run.tile - 1) / run.tile, tiles_y = (run.height + run.tile - 1) / run.tile;
    const std::vector<uint32_t> order = render::tile_order(tiles_x, tiles_y);  // the pool's order
    uint64_t next = 0;
    while (!free.empty()) {
        auto [t, r] = free.top();
        free.pop();
        const double cost = r == 0 ? 0.0 : take_cost;  // the counter lives in rank 0's memory
        comm[size_t(r)] += cost;
        if (next >= n) {  // the take that finds the pool empty
            done[size_t(r)] = t + cost;
            continue;
        }
        const uint64_t count = std::min<uint64_t>(n - next, render::tile_run_length(n - next, tiles_x, uint64_t(ranks)));
        double work = 0;
        for (uint64_t i = next; i < next + count; ++i) {
            work += run.seconds[order[i]];
            full[size_t(r)] += run.empty[order[i]] ? 0 : 1;
        }
        next += count;
        tiles[size_t(r)] += count;
        busy[size_t(r)] += work;
        free.push({t + cost + work, r});
    }
    double end = 0;
    for (double d : done) end = std::max(end, d);
    // Rank 0 takes the other ranks' tiles one message after another.
    double gather = 0;
    const double tile_bytes = double(run.tile) * run.tile * 16;
    for (int r = 1; r < ranks; ++r) {
        const double bytes = double(full[size_t(r)]) * tile_bytes + double(tiles[size_t(r)]) * 8;
        const double g = net.latency_s + bytes / net.bytes_per_s;
        gather += g;
        comm[size_t(r)] += g;
    }
    comm[0] += gather;
    Outcome o{};
    o.time_s = end + gather;
    o.speedup = serial / o.time_s;
    o.efficiency = o.speedup / ranks;
    double c = 0, b = 0;
    for (int r = 0; r < ranks; ++r) c += comm[size_t(r)], b += busy[size_t(r)];
    o.comm_ratio = b > 0 ? c / b : 0;
    o.min_tiles = *std::min_element(tiles.begin(), tiles.end());
    o.max_tiles = *std::max_element(tiles.begin(), tiles.end());
    o.broadcast_s = std::ceil(std::log2(double(ranks))) * (net.latency_s + double(run.file_bytes) / net.bytes_per_s);
    o.tiles_per_rank = std::move(tiles);
    return o;
}

Result<Run> load_run(const std::string& path) {
    auto bytes = io::read_file(path, uint64_t(1) << 28);
    if (!bytes.ok()) return bytes.status();
    nlohmann::json j = nlohmann::json::parse(bytes->begin(), bytes->end(), nullptr, false);
    if (j.is_discarded() || !j.is_object()) return Status(ErrorCode::kCorrupt, "not a JSON object");
    if (!j.contains("tile") || !j.contains("width") || !j.contains("height") || !j.contains("tile_seconds"))
        return Status(ErrorCode::kCorrupt, "not the output of `wvol render --json` (tile, width, height, tile_seconds)");
    if (j.contains("ranks")) return Status(ErrorCode::kInvalidArgument, "comes from an MPI run: give a one-process run");
    Run run;
    run.path = path;
    run.tile = j["tile"].get<uint32_t>();
    run.width = j["width"].get<uint32_t>();
    run.height = j["height"].get<uint32_t>();
    if (run.tile == 0 || run.width == 0 || run.height == 0) return Status(ErrorCode::kCorrupt, "zero tile or image size");
    const uint64_t ntiles = uint64_t((run.width + run.tile - 1) / run.tile) * ((run.height + run.tile - 1) / run.tile);
    run.seconds.assign(ntiles, -1);
    run.empty.assign(ntiles, 0);
    for (const auto& e : j["tile_seconds"]) {
        if (!e.is_array() || e.size() < 2 || e.size() > 3 || !e[0].is_number_unsigned() || !e[1].is_number() ||
            (e.size() == 3 && !e[2].is_boolean()))
            return Status(ErrorCode::kCorrupt, "tile_seconds entries are [tile, seconds, empty]");
        const uint64_t t = e[0].get<uint64_t>();
        const double s = e[1].get<double>();
        if (t >= ntiles || !(s >= 0)) return Status(ErrorCode::kCorrupt, "tile index or time out of range");
        run.seconds[t] = s;
        run.empty[t] = e.size() == 3 && e[2].get<bool>();
    }
    for (double s : run.seconds)
        if (s < 0) return Status(ErrorCode::kCorrupt, "tile_seconds misses tiles: give a one-process run");
    if (j.contains("input")) {
        std::error_code ec;
        const auto size = std::filesystem::file_size(j["input"].get<std::string>(), ec);
        if (!ec) run.file_bytes = size;
    }
    return run;
}

}  // namespace

int bench_mpi_model(int argc, char** argv) {
    const std::string tool = std::string(argv[0]);
    CLI::App app{"Simulates the dynamic tile pool on many ranks from per-tile times of `wvol render --json`\n"
                 "(one process), on Gigabit Ethernet and an HPC interconnect (or --latency-us/--bandwidth-mbps).",
                 tool};
    std::vector<std::string> inputs;
    std::string ranks_arg = "1,2,4,8,16,32,64,128,256,512,1024", out_dir = "bench/results", charts_dir = "bench/charts",
                script = "bench/mpi_model.gp";
    double latency_us = -1, bandwidth_mbps = -1;
    int tiles_at = 64;
    bool json = false, force = false;
    app.add_option("RUN", inputs, "`wvol render --json` outputs of one process (e.g. one with --tile 16, one with 32)")
        ->required();
    app.add_option("--ranks", ranks_arg, "rank counts (default 1,2,4,...,1024)");
    app.add_option("--latency-us", latency_us, "one-way latency in microseconds (with --bandwidth-mbps)");
    app.add_option("--bandwidth-mbps", bandwidth_mbps, "bandwidth in MB/s");
    app.add_option("--tiles-at", tiles_at, "rank count whose tiles per rank are listed (default 64)");
    app.add_option("--out", out_dir, "folder for mpi-model.csv and mpi-model-tiles.csv (default bench/results)");
    app.add_option("--charts", charts_dir, "folder for the charts (default bench/charts; '' for none)");
    app.add_option("--script", script, "gnuplot script (default bench/mpi_model.gp)");
    app.add_flag("--json", json, "print the table as JSON");
    app.add_flag("-f,--force", force, "overwrite existing outputs");
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;

    auto ranks = parse_number_list(ranks_arg);
    if (!ranks || ranks->empty()) return report_error(tool, "", "--ranks takes counts separated by commas"), kExitUsage;
    for (double r : *ranks)
        if (!(r >= 1 && r <= 1 << 20 && r == std::floor(r)))
            return report_error(tool, "", "--ranks: counts must be whole numbers from 1 to 2^20"), kExitUsage;
    std::vector<Network> nets;
    if (latency_us >= 0 || bandwidth_mbps > 0) {
        if (!(latency_us >= 0) || !(bandwidth_mbps > 0))
            return report_error(tool, "", "--latency-us and --bandwidth-mbps go together"), kExitUsage;
        nets.push_back({"custom", latency_us * 1e-6, bandwidth_mbps * 1e6});
    } else {
        // Gigabit Ethernet with TCP: ~50 us, ~117 MB/s. HDR InfiniBand: ~1.5 us, ~12 GB/s.
        nets.push_back({"gige", 50e-6, 117e6});
        nets.push_back({"hpc", 1.5e-6, 12e9});
    }
    std::vector<Run> runs;
    for (const std::string& in : inputs) {
        auto r = load_run(in);
        if (!r.ok()) return report_error(tool, in, r.status());
        runs.push_back(std::move(r).value());
    }

    std::string csv = "network,tile,ranks,time_s,speedup,efficiency,comm_ratio,min_tiles,max_tiles,broadcast_s,serial_s\n";
    std::string tiles_csv = "network,tile,ranks,rank,tiles\n";
    nlohmann::json out = nlohmann::json::array();
    for (const Run& run : runs) {
        double serial = 0;
        for (double s : run.seconds) serial += s;
        for (const Network& net : nets) {
            for (double rd : *ranks) {
                const int nr = int(rd);
                const Outcome o = simulate(run, net, nr);
                char line[256];
                std::snprintf(line, sizeof line, "%s,%u,%d,%.6g,%.4f,%.4f,%.3e,%llu,%llu,%.4g,%.6g\n", net.name.c_str(),
                              run.tile, nr, o.time_s, o.speedup, o.efficiency, o.comm_ratio,
                              (unsigned long long)o.min_tiles, (unsigned long long)o.max_tiles, o.broadcast_s, serial);
                csv += line;
                out.push_back({{"network", net.name}, {"tile", run.tile}, {"ranks", nr}, {"time_s", o.time_s},
                               {"speedup", o.speedup}, {"efficiency", o.efficiency}, {"comm_ratio", o.comm_ratio},
                               {"min_tiles", o.min_tiles}, {"max_tiles", o.max_tiles}, {"broadcast_s", o.broadcast_s}});
                if (nr == tiles_at)
                    for (int r = 0; r < nr; ++r)
                        tiles_csv += net.name + "," + std::to_string(run.tile) + "," + std::to_string(nr) + "," +
                                     std::to_string(r) + "," + std::to_string(o.tiles_per_rank[size_t(r)]) + "\n";
            }
        }
    }
    std::error_code ec;
    std::filesystem::create_directories(out_dir, ec);
    const std::string csv_path = out_dir + "/mpi-model.csv", tiles_path = out_dir + "/mpi-model-tiles.csv";
    for (const auto& [path, text] : {std::pair{csv_path, &csv}, std::pair{tiles_path, &tiles_csv}}) {
        Status s = io::write_file_atomic(path, text->data(), text->size(), io::WriteOptions{force});
        if (!s.ok()) return report_error(tool, path, s);
    }
    if (json)
        std::printf("%s\n", out.dump(1).c_str());
    else
        std::fputs(csv.c_str(), stdout);
    if (!charts_dir.empty() &&
        !draw_charts(tool, script, charts_dir,
                     "csv=" + gnuplot_quote(csv_path) + "; tiles=" + gnuplot_quote(tiles_path) +
                         "; outdir=" + gnuplot_quote(charts_dir) + "; tiles_at=" + std::to_string(tiles_at)))
        return kExitData;
    return kExitOk;
}

}  // namespace wvol::cli
