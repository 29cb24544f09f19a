// What `wvol render` prints once the image is written: --json, or --stats as text.
#pragma once

#include <string>
#include <vector>

#include "wvol/render.h"

namespace wvol::cli {

struct RenderReport {
    std::string input, output, method, lod, replicate;
    const render::Image* image = nullptr;
    render::RenderOptions options;
    double open_s = 0, first_frame_s = 0, frame_median_s = 0, replicate_s = 0;
    int frames = 0;             // --frames: more frames rendered after the first
    render::RenderStats stats;  // of the first frame, counters summed over the ranks
    // This process's tiles of the last frame (free of the first frame's allocations).
    std::vector<render::RenderStats::TileTime> last_tile_times;
    int ranks = 1;                                               // > 1 under mpirun
    std::vector<double> rank_tiles, rank_render_s, rank_comm_s;  // per rank, last frame
    bool lazy = false;  // --cache: the file opened lazily, with this cache
    CacheStats cache;
};

void print_render_json(const RenderReport& r);
void print_render_stats(const RenderReport& r);

}  // namespace wvol::cli
