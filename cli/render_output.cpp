#include "render_output.h"

#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "common.h"

namespace wvol::cli {
namespace {

// Each entry: [tile, seconds, empty], empty when all its pixels are 0 (such tiles cross
// the network as an index alone), for `wvol bench mpi-model`.
nlohmann::json tile_seconds(const RenderReport& r) {
    const render::Image& img = *r.image;
    const uint32_t tile = r.options.tile;
    nlohmann::json tt = nlohmann::json::array();
    const uint32_t ntx = (img.width + tile - 1) / tile;
    for (const auto& t : r.last_tile_times) {
        const uint32_t x0 = uint32_t(t.tile % ntx) * tile, y0 = uint32_t(t.tile / ntx) * tile;
        bool empty = true;
        for (uint32_t y = y0; y < std::min(y0 + tile, img.height) && empty; ++y)
            for (uint32_t x = x0; x < std::min(x0 + tile, img.width) && empty; ++x)
                for (int c = 0; c < 4; ++c)
                    empty = empty && img.rgba[(size_t(y) * img.width + x) * 4 + c] == 0;
        tt.push_back({t.tile, t.seconds, empty});
    }
    return tt;
}

void add_ranks(const RenderReport& r, nlohmann::json& j) {
    j["ranks"] = r.ranks;
    j["replicate"] = r.replicate;
    j["seconds"]["replicate"] = r.replicate_s;
    j["rank_tiles"] = r.rank_tiles;
    j["rank_render_s"] = r.rank_render_s;
    j["rank_comm_s"] = r.rank_comm_s;
    std::vector<double> ratio;
    for (size_t k = 0; k < r.rank_comm_s.size(); ++k)
        ratio.push_back(r.rank_render_s[k] > 0 ? r.rank_comm_s[k] / r.rank_render_s[k] : 0.0);
    j["rank_comm_ratio"] = ratio;
}

}  // namespace

void print_render_json(const RenderReport& r) {
    const render::RenderStats& st = r.stats;
    nlohmann::json j;
    j["input"] = r.input;
    j["output"] = r.output;
    j["width"] = r.image->width;
    j["height"] = r.image->height;
    j["method"] = r.method;
    j["tile"] = r.options.tile;
    j["seconds"] = {{"open", r.open_s}, {"octree", st.seconds_octree}, {"render", st.seconds_render}};
    j["seconds"]["first_frame"] = r.first_frame_s;
    if (r.frames > 0) j["seconds"]["frame_median"] = r.frame_median_s, j["frames"] = r.frames;
    j["tiles"] = st.tiles;
    j["tiles_per_thread"] = st.tiles_per_thread;
    j["blocks_listed"] = st.blocks_listed;
    j["blocks_skipped_tf"] = st.blocks_skipped_tf;
    j["blocks_skipped_opaque"] = st.blocks_skipped_opaque;
    j["blocks_decoded"] = st.blocks_decoded;
    j["cells_decoded"] = st.cells_decoded;
    j["lod"] = r.lod;
    j["lod_error_px"] = r.options.lod != 0 ? st.lod_error_px : r.options.lod_error;
    if (r.options.budget_ms > 0) j["budget_ms"] = r.options.budget_ms;
    j["cells_at_level"] = {st.cells_at_level[0], st.cells_at_level[1], st.cells_at_level[2]};
    j["blocks_at_level"] = {st.blocks_at_level[0], st.blocks_at_level[1], st.blocks_at_level[2]};
    j["lod_footprint_px"] = st.lod_footprint_px;
    j["coefficients_decoded"] = st.coefficients_decoded;
    j["samples"] = st.samples;
    j["samples_shaded"] = st.samples_shaded;
    j["kernel"] = st.simd ? "avx2" : "scalar";
    j["samples_at_level"] = {st.samples_at_level[0], st.samples_at_level[1], st.samples_at_level[2]};
    j["rays_terminated"] = st.rays_terminated;
    j["tiles_stopped_opaque"] = st.tiles_stopped_opaque;
    j["tile_seconds"] = tile_seconds(r);
    if (r.ranks > 1) add_ranks(r, j);
    if (r.lazy)
        j["cache"] = {{"capacity_bytes", r.cache.capacity}, {"expansions", r.cache.expansions},
                      {"evictions", r.cache.evictions}, {"peak_bytes", r.cache.peak_bytes}};
    if (const uint64_t rss = peak_rss_bytes()) j["peak_rss_bytes"] = rss;
    std::printf("%s\n", j.dump(1).c_str());
}

void print_render_stats(const RenderReport& r) {
    const render::RenderStats& st = r.stats;
    std::string per;
    for (uint64_t t : st.tiles_per_thread) per += (per.empty() ? "" : " ") + std::to_string(t);
    std::printf("image:        %ux%u -> %s\n", r.image->width, r.image->height, r.output.c_str());
    std::printf("time:         open %.3f s, octree %.3f s, render %.3f s\n", r.open_s, st.seconds_octree,
                st.seconds_render);
    if (r.frames > 0)
        std::printf("frames:       %d more, median %.4f s per frame\n", r.frames, r.frame_median_s);
    std::printf("tiles:        %llu (per thread: %s)\n", (unsigned long long)st.tiles, per.c_str());
    std::printf("blocks:       %llu listed, %llu skipped by the TF, %llu skipped as opaque, %llu decoded\n",
                (unsigned long long)st.blocks_listed, (unsigned long long)st.blocks_skipped_tf,
                (unsigned long long)st.blocks_skipped_opaque, (unsigned long long)st.blocks_decoded);
    std::printf("cells:        %llu decoded (%llu coefficients)\n", (unsigned long long)st.cells_decoded,
                (unsigned long long)st.coefficients_decoded);
    if (r.options.lod != 0)
        std::printf(
            "lod:          %s: blocks at levels 0/1/2: %llu/%llu/%llu, cells %llu/%llu/%llu, samples "
            "%llu/%llu/%llu; largest averaged voxel %.2f px (budget %.2f px)\n",
            r.lod.c_str(), (unsigned long long)st.blocks_at_level[0],
            (unsigned long long)st.blocks_at_level[1], (unsigned long long)st.blocks_at_level[2],
            (unsigned long long)st.cells_at_level[0], (unsigned long long)st.cells_at_level[1],
            (unsigned long long)st.cells_at_level[2], (unsigned long long)st.samples_at_level[0],
            (unsigned long long)st.samples_at_level[1], (unsigned long long)st.samples_at_level[2],
            st.lod_footprint_px, st.lod_error_px);
    std::printf("samples:      %llu, %llu rays terminated early, %llu tiles stopped opaque\n",
                (unsigned long long)st.samples, (unsigned long long)st.rays_terminated,
                (unsigned long long)st.tiles_stopped_opaque);
    if (r.ranks <= 1) return;
    std::printf("ranks:        %d, replicate %s %.3f s\n", r.ranks, r.replicate.c_str(), r.replicate_s);
    for (size_t k = 0; k < r.rank_tiles.size(); ++k)
        std::printf("rank %-3zu      %.0f tiles, render %.4f s, communication %.6f s (%.2e of render)\n", k,
                    r.rank_tiles[k], r.rank_render_s[k], r.rank_comm_s[k],
                    r.rank_render_s[k] > 0 ? r.rank_comm_s[k] / r.rank_render_s[k] : 0.0);
}

}  // namespace wvol::cli
