// wvol eval: the render benchmark (`wvol bench render`), side by side in one run: wvol
// from .wvol at several keeps, wvol's object-order renderer on the raw volume, the
// ray-order reference on the raw volume, a brute-force ray caster, and VTK's
// vtkFixedPointVolumeRayCastMapper (bench/vtk_render.py) with the same camera, transfer
// function preset, image size, sample distance and shading.
#pragma once

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "wvol/eval/log.h"
#include "wvol/render.h"
#include "wvol/volume_io.h"

namespace wvol::eval {

struct RenderBenchOptions {
    std::string input;             // the volume's path (VTK reads it; names the CSV)
    std::vector<double> keeps;     // .wvol files rendered, one per keep
    std::vector<std::string> tfs;  // transfer function presets
    render::RenderOptions render;  // image size, tile and threads of every contender
    int frames = 5;                // frames per contender after the first; medians
    std::string out_dir;           // images, scratch .wvol files and render-NAME.csv (exists)
    std::string vtk_script;        // bench/vtk_render.py; empty: leave VTK out
    Log log;                       // progress and non-fatal problems
};

struct RenderBenchEntry {
    RenderBenchEntry(std::string n, std::string t, double k = 0, uint64_t b = 0)
        : name(std::move(n)), tf(std::move(t)), keep(k), bytes(b) {}
    std::string name;  // "wvol keep 7", "wvol object order, raw", "reference (ray order, raw)", ...
    std::string tf;
    double keep = 0;
    uint64_t bytes = 0;
    std::vector<double> frames;  // render seconds
    double first_s = 0;          // open (or set-up) to first image
    double psnr = NAN;           // against the reference image
    render::RenderStats stats;
    std::string image;
};

// Also writes OUT_DIR/render-NAME.csv: render time against image PSNR per keep, as
// `render` rows of the sweep's CSV schema for bench/charts.gp (decode_mbps_1t carries the
// median frame time in ms there).
Result<std::vector<RenderBenchEntry>> run_render_bench(const io::Volume& volume,
                                                       const RenderBenchOptions& options);

nlohmann::json render_bench_json(const std::vector<RenderBenchEntry>& entries);
std::string render_bench_table(const std::vector<RenderBenchEntry>& entries);

}  // namespace wvol::eval
