// wvol eval: the level-of-detail benchmark (`wvol bench lod`), the third principle (model
// no more than a scene needs) measured side by side in one run: per transfer function and
// image size, render time and image PSNR of levels 0, 1, 2 and auto from one .wvol, against
// the full-resolution reference (level 0 of the original volume), against level 0, and
// against the original rendered larger and box-filtered down, with the decode work.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "wvol/eval/log.h"
#include "wvol/render.h"
#include "wvol/volume_io.h"

namespace wvol::eval {

// A transfer function under the name it was asked for ("skin", "presets.xml", ...).
using NamedTransferFunction = std::pair<std::string, render::TransferFunction>;

struct ImageSize {
    std::string text;  // as asked for: "512x1024"
    uint32_t width = 0, height = 0;
};

struct LodBenchOptions {
    double keep = 7;  // of the .wvol rendered
    std::vector<NamedTransferFunction> tfs;
    std::vector<ImageSize> sizes;
    double lod_error = 1;  // budget of --lod auto, pixels
    int frames = 5;        // frames per contender after the first; medians
    int threads = 2;
    Log log;  // progress lines
    Log out;  // the Markdown table, a header and then a row at a time, as measured
};

// The CSV for bench/lod.gp (lod_csv_header() and a line per row); errors name `input`.
Result<std::string> run_lod_bench(const io::Volume& volume, const std::string& input,
                                  const LodBenchOptions& options);

}  // namespace wvol::eval
