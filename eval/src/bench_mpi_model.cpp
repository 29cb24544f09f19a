#include "wvol/eval/bench_mpi_model.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <queue>

#include "wvol/eval/format.h"
#include "wvol/render.h"
#include "wvol/volume_io.h"

namespace wvol::eval {

std::vector<Network> default_networks() {
    return {{"gige", 50e-6, 117e6}, {"hpc", 1.5e-6, 12e9}};
}

PoolOutcome simulate_tile_pool(const TileRun& run, const Network& net, int ranks) {
    const uint64_t n = run.seconds.size();
    double serial = 0;
    for (double s : run.seconds) serial += s;
    const double take_cost = 4 * net.latency_s;
    using Slot = std::pair<double, int>;  // (free at, rank): earliest first, then lowest rank
    std::priority_queue<Slot, std::vector<Slot>, std::greater<>> free;
    for (int r = 0; r < ranks; ++r) free.push({0.0, r});
    std::vector<uint64_t> tiles(size_t(ranks), 0), full(size_t(ranks), 0);
    std::vector<double> busy(size_t(ranks), 0), comm(size_t(ranks), 0), done(size_t(ranks), 0);
    const uint32_t tiles_x = (run.width + run.tile - 1) / run.tile,
                   tiles_y = (run.height + run.tile - 1) / run.tile;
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
        const uint64_t count =
            std::min<uint64_t>(n - next, render::tile_run_length(n - next, tiles_x, uint64_t(ranks)));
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
    PoolOutcome o{};
    o.time_s = end + gather;
    o.speedup = serial / o.time_s;
    o.efficiency = o.speedup / ranks;
    double c = 0, b = 0;
    for (int r = 0; r < ranks; ++r) c += comm[size_t(r)], b += busy[size_t(r)];
    o.comm_ratio = b > 0 ? c / b : 0;
    o.min_tiles = *std::min_element(tiles.begin(), tiles.end());
    o.max_tiles = *std::max_element(tiles.begin(), tiles.end());
    o.broadcast_s =
        std::ceil(std::log2(double(ranks))) * (net.latency_s + double(run.file_bytes) / net.bytes_per_s);
    o.tiles_per_rank = std::move(tiles);
    return o;
}

Result<TileRun> load_tile_run(const std::string& path) {
    auto bytes = io::read_file(path, uint64_t(1) << 28);
    if (!bytes.ok()) return bytes.status();
    nlohmann::json j = nlohmann::json::parse(bytes->begin(), bytes->end(), nullptr, false);
    if (j.is_discarded() || !j.is_object()) return Status(ErrorCode::kCorrupt, "not a JSON object");
    if (!j.contains("tile") || !j.contains("width") || !j.contains("height") || !j.contains("tile_seconds"))
        return Status(ErrorCode::kCorrupt,
                      "not the output of `wvol render --json` (tile, width, height, tile_seconds)");
    if (j.contains("ranks"))
        return Status(ErrorCode::kInvalidArgument, "comes from an MPI run: give a one-process run");
    TileRun run;
    run.path = path;
    run.tile = j["tile"].get<uint32_t>();
    run.width = j["width"].get<uint32_t>();
    run.height = j["height"].get<uint32_t>();
    if (run.tile == 0 || run.width == 0 || run.height == 0)
        return Status(ErrorCode::kCorrupt, "zero tile or image size");
    const uint64_t ntiles =
        uint64_t((run.width + run.tile - 1) / run.tile) * ((run.height + run.tile - 1) / run.tile);
    run.seconds.assign(ntiles, -1);
    run.empty.assign(ntiles, 0);
    for (const auto& e : j["tile_seconds"]) {
        if (!e.is_array() || e.size() < 2 || e.size() > 3 || !e[0].is_number_unsigned() ||
            !e[1].is_number() || (e.size() == 3 && !e[2].is_boolean()))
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

MpiModel model_tile_pool(const std::vector<TileRun>& runs, const std::vector<Network>& nets,
                         const std::vector<int>& ranks, int tiles_at) {
    MpiModel m;
    m.csv =
        "network,tile,ranks,time_s,speedup,efficiency,comm_ratio,min_tiles,max_tiles,broadcast_s,serial_s\n";
    m.tiles_csv = "network,tile,ranks,rank,tiles\n";
    for (const TileRun& run : runs) {
        double serial = 0;
        for (double s : run.seconds) serial += s;
        for (const Network& net : nets)
            for (int nr : ranks) {
                const PoolOutcome o = simulate_tile_pool(run, net, nr);
                m.csv +=
                    strf("%s,%u,%d,%.6g,%.4f,%.4f,%.3e,%llu,%llu,%.4g,%.6g\n", net.name.c_str(), run.tile, nr,
                         o.time_s, o.speedup, o.efficiency, o.comm_ratio, (unsigned long long)o.min_tiles,
                         (unsigned long long)o.max_tiles, o.broadcast_s, serial);
                m.json.push_back({{"network", net.name},
                                  {"tile", run.tile},
                                  {"ranks", nr},
                                  {"time_s", o.time_s},
                                  {"speedup", o.speedup},
                                  {"efficiency", o.efficiency},
                                  {"comm_ratio", o.comm_ratio},
                                  {"min_tiles", o.min_tiles},
                                  {"max_tiles", o.max_tiles},
                                  {"broadcast_s", o.broadcast_s}});
                if (nr == tiles_at)
                    for (int r = 0; r < nr; ++r)
                        m.tiles_csv += net.name + "," + std::to_string(run.tile) + "," + std::to_string(nr) +
                                       "," + std::to_string(r) + "," +
                                       std::to_string(o.tiles_per_rank[size_t(r)]) + "\n";
            }
    }
    return m;
}

}  // namespace wvol::eval
