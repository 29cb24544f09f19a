// wvol eval: the distributed-rendering model (`wvol bench mpi-model`): the paper's dynamic
// tile pool on 1 to 1024 ranks, simulated from per-tile render times measured by
// `wvol render --json` in one process, for networks this machine does not have.
//
// The model, event by event: a free rank takes the next run of tiles from the counter on
// rank 0 (the renderer's runs in render::tile_order, render::tile_run_length), paying two
// one-sided round trips (read, then fetch-and-add: 4 latencies; nothing on rank 0, which
// holds the counter); it renders them for their measured times; when the counter is
// exhausted (one more round trip) it is done. Then rank 0 receives every other rank's
// pixels (16 bytes each, float RGBA; empty tiles as their 8-byte index alone) one message
// after another through its own link: latency + bytes / bandwidth each. Replication (a
// binomial broadcast of the .wvol: ceil(log2 ranks) steps of latency + size / bandwidth)
// is reported apart, as in the paper. Not modelled: cache effects (a rank's tiles are less
// contiguous than one process's, so it decodes a little more), contention for the
// counter, and overlap of gathering with rendering.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "wvol/status.h"

namespace wvol::eval {

// One process's render: its tiles' times.
struct TileRun {
    std::string path;
    uint32_t tile = 0, width = 0, height = 0;
    std::vector<double> seconds;  // per tile index
    std::vector<uint8_t> empty;   // per tile index: all pixels 0 (sent as an index alone)
    uint64_t file_bytes = 0;      // the .wvol's size, for the broadcast
};

// Reads `wvol render --json` of one process (kCorrupt or kInvalidArgument when it is not).
Result<TileRun> load_tile_run(const std::string& path);

struct Network {
    std::string name;
    double latency_s, bytes_per_s;
};

// Gigabit Ethernet with TCP (~50 us, ~117 MB/s) and HDR InfiniBand (~1.5 us, ~12 GB/s).
std::vector<Network> default_networks();

struct PoolOutcome {
    double time_s, speedup, efficiency, comm_ratio, broadcast_s;
    uint64_t min_tiles, max_tiles;
    std::vector<uint64_t> tiles_per_rank;
};

PoolOutcome simulate_tile_pool(const TileRun& run, const Network& net, int ranks);

// Every run on every network at every rank count: mpi-model.csv, mpi-model-tiles.csv (the
// tiles per rank at `tiles_at` ranks) and the JSON table.
struct MpiModel {
    std::string csv, tiles_csv;
    nlohmann::json json = nlohmann::json::array();
};
MpiModel model_tile_pool(const std::vector<TileRun>& runs, const std::vector<Network>& nets,
                         const std::vector<int>& ranks, int tiles_at);

}  // namespace wvol::eval
