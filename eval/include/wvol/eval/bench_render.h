// wvol eval: the render benchmark (`wvol bench render`), side by side in one run: wvol
// from .wvol at several keeps, wvol's object-order renderer on the raw volume, the
// ray-order reference on the raw volume, a brute-force ray caster, and VTK's
// vtkFixedPointVolumeRayCastMapper (bench/vtk_render.py) with the same camera, transfer
// function preset, image size, sample distance and shading; for every image size, view
// and preset asked for.
#pragma once

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "wvol/eval/log.h"
#include "wvol/render.h"
#include "wvol/volume_io.h"

namespace wvol::eval {

// A view of the benchmark: "front", or "oblique" (the front view orbited 35 degrees about
// +z and raised 25 degrees).
Result<render::Camera> bench_camera(const render::VolumeGeometry& geometry, const std::string& view);

struct RenderBenchSize {
    uint32_t width, height;
};

struct RenderBenchOptions {
    std::string input;             // the volume's path (VTK reads it; names the CSV)
    std::vector<double> keeps;     // .wvol files rendered, one per keep
    std::vector<std::string> tfs;  // transfer function presets
    std::vector<std::string> views = {"front"};          // bench_camera() names
    std::vector<RenderBenchSize> sizes = {{512, 1024}};  // image sizes
    render::RenderOptions render;  // tile and threads of every contender (the size is sizes')
    int frames = 5;                // frames per contender after the first; medians
    std::string out_dir;           // images, scratch .wvol files and render-NAME.csv (exists)
    std::string vtk_script;        // bench/vtk_render.py; empty: leave VTK out
    // A VTK unpacked beside the system's (scripts/install-vtk91.sh: VTK 9.1, which
    // python3-paraview's 9.2 conflicts with as a package); empty or absent: the system's.
    std::string vtk_prefix;
    Log log;                       // progress and non-fatal problems
};

struct RenderBenchEntry {
    RenderBenchEntry(std::string n, std::string t, double k = 0, uint64_t b = 0)
        : name(std::move(n)), tf(std::move(t)), keep(k), bytes(b) {}
    std::string name;  // "wvol keep 7", "wvol object order, raw", "reference (ray order, raw)", ...
    std::string tf;
    std::string view, size;  // "front", "512x1024"
    int threads = 1;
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
// median frame time in ms there), one dataset NAME-TF-VIEW-SIZE per preset, view and size.
Result<std::vector<RenderBenchEntry>> run_render_bench(const io::Volume& volume,
                                                       const RenderBenchOptions& options);

nlohmann::json render_bench_json(const std::vector<RenderBenchEntry>& entries);
std::string render_bench_table(const std::vector<RenderBenchEntry>& entries);

}  // namespace wvol::eval
