// wvol eval: the scene-aware encoding benchmark (`wvol bench scene`): a normal, a scene-aware
// and a scene-aware-and-spent encode at one keep, their sizes, and each file's image PSNR
// against the reference render of the original for every transfer function asked for.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "wvol/eval/bench_lod.h"
#include "wvol/eval/log.h"
#include "wvol/render.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::eval {

struct SceneBenchOptions {
    double keep = 7;                         // of all three files
    Scene scene;                             // what the scene-aware files are encoded for
    std::string scene_label;                 // the scene's transfer functions, as asked for ("skin,bone")
    std::vector<std::string> scene_names;    // ... one by one, to mark the rows rendered with one
    std::vector<NamedTransferFunction> tfs;  // rendered with
    render::RenderOptions render;            // image size and threads
    // Whether a file encoded for a scene shows a transfer function's values of blocks the
    // scene dropped (the tools' scene_warning): the "warning" column.
    std::function<bool(const CompressedVolume&, const render::TransferFunction&)> warns;
    Log out;  // the summary and the Markdown table, as measured
};

// Errors name `input`.
Status run_scene_bench(const io::Volume& volume, const std::string& input, const SceneBenchOptions& options);

}  // namespace wvol::eval
