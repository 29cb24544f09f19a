// `wvol info FILE`: what a .wvol file holds, as text or JSON.
#include <cstdio>
#include <iostream>

#include "app.h"
#include "commands.h"
#include "wvol/eval/quality.h"
#include "wvol/scene.h"
#include "wvol/wvol.h"

namespace wvol::cli {
namespace {

double kept_percent(const VolumeInfo& i) {
    return i.detail_slots ? 100.0 * double(i.kept_details) / double(i.detail_slots) : 0;
}

uint64_t count_hidden(const CompressedVolume& vol) {
    uint64_t hidden = 0;
    for (uint8_t h : render::hidden_blocks(vol)) hidden += h;
    return hidden;
}

nlohmann::json info_json(const std::string& input, const CompressedVolume& vol) {
    const VolumeInfo& i = vol.info();
    nlohmann::json j;
    j["file"] = input;
    j["version"] = std::to_string(i.version_major) + "." + std::to_string(i.version_minor);
    j["dims"] = {i.dims.x, i.dims.y, i.dims.z};
    j["type"] = voxel_type_name(i.type);
    j["spacing"] = {i.spacing[0], i.spacing[1], i.spacing[2]};
    j["origin"] = {i.origin[0], i.origin[1], i.origin[2]};
    j["direction"] = std::vector<double>(i.direction, i.direction + 9);
    j["lossless"] = i.lossless;
    j["keep_percent"] = i.lossless ? nlohmann::json(nullptr) : nlohmann::json(i.keep_percent);
    j["max_error_bound"] = i.max_error > 0 ? nlohmann::json(i.max_error) : nlohmann::json(nullptr);
    j["kept_details"] = i.kept_details;
    j["detail_slots"] = i.detail_slots;
    j["kept_fraction"] = kept_percent(i) / 100.0;
    j["block_grid"] = {i.block_grid.x, i.block_grid.y, i.block_grid.z};
    j["blocks"] = i.blocks;
    j["constant_blocks"] = i.constant_blocks;
    // Opened lazily (--lazy), the counts that need every chunk expanded are not known.
    const auto known = [&](uint64_t v) { return i.lazy ? nlohmann::json(nullptr) : nlohmann::json(v); };
    j["empty_blocks"] = known(i.empty_blocks);
    j["exact_blocks"] = known(i.exact_blocks);
    j["record_bytes"] = i.lazy ? nlohmann::json(nullptr)
                               : nlohmann::json{{"averages", i.record_bytes.averages},
                                                {"significance", i.record_bytes.significance},
                                                {"values", i.record_bytes.values},
                                                {"stored", i.record_bytes.stored}};
    j["chunks"] = i.chunks;
    j["file_bytes"] = i.file_bytes;
    j["memory_bytes"] = known(i.memory_bytes);
    j["original_bytes"] = i.original_bytes;
    j["ratio"] = eval::compression_ratio(double(i.original_bytes), double(i.file_bytes));
    j["bits_per_voxel"] = eval::bits_per_voxel(double(i.file_bytes), i.dims.count());
    if (i.scene_visible.empty()) {
        j["scene"] = nullptr;
    } else {
        nlohmann::json visible = nlohmann::json::array();
        for (const ValueInterval& v : i.scene_visible)
            visible.push_back({json_number(v.lo), json_number(v.hi)});
        j["scene"] = {{"transfer_functions", render::scene_names(i.scene_description)},
                      {"visible", visible},
                      {"hidden_blocks", count_hidden(vol)},
                      {"description", i.scene_description}};
    }
    return j;
}

// The lines between the placement and the sizes: mode, blocks, scene, kept details, records.
void print_contents(const CompressedVolume& vol) {
    const VolumeInfo& i = vol.info();
    if (i.lossless)
        std::printf("mode:        lossless\n");
    else
        std::printf(i.max_error > 0 ? "mode:        lossy, keep %g%%, every voxel within %g (recorded bound)\n"
                                    : "mode:        lossy, keep %g%%\n",
                    i.keep_percent, i.max_error);
    std::printf("blocks:      %llu (%u x %u x %u), %llu constant", (unsigned long long)i.blocks, i.block_grid.x,
                i.block_grid.y, i.block_grid.z, (unsigned long long)i.constant_blocks);
    if (i.lazy)
        std::printf(" (--lazy: chunks not read, so details, exact blocks and record sizes not counted)\n");
    else
        std::printf(", %llu without details\n", (unsigned long long)i.empty_blocks);
    if (i.exact_blocks)
        std::printf("exact:       %llu blocks coded exactly (NaN/Inf, or cheaper verbatim than lossy)\n",
                    (unsigned long long)i.exact_blocks);
    if (!i.scene_visible.empty()) {
        std::string names;
        for (const std::string& n : render::scene_names(i.scene_description))
            names += (names.empty() ? "" : ", ") + n;
        std::printf(
            "scene:       %s; visible values %s; %llu blocks hidden (recomputed from the block ranges)\n",
            names.empty() ? "(unnamed)" : names.c_str(), format_intervals(i.scene_visible).c_str(),
            (unsigned long long)count_hidden(vol));
    }
    std::printf("kept:        %llu of %llu detail coefficients (%.3f%%)\n",
                (unsigned long long)i.kept_details, (unsigned long long)i.detail_slots, kept_percent(i));
    if (i.lazy) return;
    const auto& rb = i.record_bytes;
    const double total = double(rb.averages + rb.significance + rb.values + rb.stored);
    auto pct = [&](uint64_t v) { return total > 0 ? 100.0 * double(v) / total : 0.0; };
    std::printf("records:     %s before zstd: averages %.1f%%, masks %.1f%%, values %.1f%%, stored %.1f%%\n",
                human_bytes(total).c_str(), pct(rb.averages), pct(rb.significance), pct(rb.values),
                pct(rb.stored));
}

void print_info(const std::string& input, const CompressedVolume& vol) {
    const VolumeInfo& i = vol.info();
    std::printf("file:        %s\n", input.c_str());
    std::printf("format:      wvol %d.%d\n", i.version_major, i.version_minor);
    std::printf("dims:        %u x %u x %u\n", i.dims.x, i.dims.y, i.dims.z);
    std::printf("type:        %s\n", voxel_type_name(i.type));
    std::printf("spacing:     %g %g %g\n", i.spacing[0], i.spacing[1], i.spacing[2]);
    if (!is_default_placement(i.origin, i.direction)) {
        const double* d = i.direction;
        std::printf("origin:      %g %g %g (LPS)\n", i.origin[0], i.origin[1], i.origin[2]);
        std::printf("direction:   (%g %g %g) (%g %g %g) (%g %g %g), axes x, y, z\n", d[0], d[3], d[6], d[1],
                    d[4], d[7], d[2], d[5], d[8]);
    }
    print_contents(vol);
    std::printf("file size:   %llu bytes (%s)\n", (unsigned long long)i.file_bytes,
                human_bytes(double(i.file_bytes)).c_str());
    if (!i.lazy)
        std::printf("in memory:   %llu bytes (%s)\n", (unsigned long long)i.memory_bytes,
                    human_bytes(double(i.memory_bytes)).c_str());
    std::printf("original:    %llu bytes (%s)\n", (unsigned long long)i.original_bytes,
                human_bytes(double(i.original_bytes)).c_str());
    std::printf("ratio:       %.2f:1\n",
                eval::compression_ratio(double(i.original_bytes), double(i.file_bytes)));
    std::printf("bits/voxel:  %.3f\n", eval::bits_per_voxel(double(i.file_bytes), i.dims.count()));
}

}  // namespace

int cmd_info(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{"Describe a .wvol file.", tool};
    std::string input;
    bool json = false, lazy = false;
    uint64_t max_voxels = kDefaultMaxVoxels;
    app.add_option("FILE", input, ".wvol file")->required();
    app.add_flag("--json", json, "print one JSON object on stdout");
    app.add_flag("--lazy", lazy,
                 "read the header and tables only (instant at any size; the counts that need every chunk "
                 "are left out)");
    add_max_voxels_option(app, max_voxels);
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    auto vol = CompressedVolume::open(input, open_options(max_voxels, 0, lazy ? 1 : 0));
    if (!vol.ok()) return report_error(tool, input, vol.status());
    if (json)
        std::cout << info_json(input, *vol).dump(2) << std::endl;
    else
        print_info(input, *vol);
    return kExitOk;
}

}  // namespace wvol::cli
