// wvol eval: the level-of-detail benchmark (`wvol bench lod`), the third principle (model
// no more than a scene needs) measured side by side in one run: per transfer function and
// image size, render time and image PSNR of levels 0, 1, 2 and auto (at each pixel budget)
// from one .wvol, against
// the full-resolution reference (level 0 of the original volume), against level 0, and
// against the original rendered larger and box-filtered down, with the decode work.
#pragma once

#include <cstdint>
#include <memory>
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
    std::vector<double> lod_errors = {1, 2};  // pixel budgets of --lod auto, a row each
    int frames = 5;        // frames per contender after the first, in turns; medians
    int threads = 2;
    Log log;  // a progress line per transfer function and size
    Log out;  // the Markdown table's rows, as measured
};

// The tool runs every transfer function at every size it was asked for, in its order.
class LodBench {
public:
    // `volume` encoded at `keep` and framed from the front; errors name `input`. The
    // volume must outlive the bench.
    static Result<LodBench> open(const io::Volume& volume, const std::string& input, double keep);
    LodBench(LodBench&&) noexcept;
    ~LodBench();

    static const char* table_header();  // the Markdown table's header and rule
    static const char* csv_header();    // the CSV's first line, for bench/lod.gp

    // Levels 0, 1, 2 and auto (per budget) at one transfer function and size: a CSV line each appended
    // to `csv`, a table row each to options.out. Errors name the input.
    Status run(const NamedTransferFunction& tf, const ImageSize& size, const LodBenchOptions& options,
               std::string& csv);

private:
    struct State;
    explicit LodBench(std::unique_ptr<State> state);
    std::unique_ptr<State> state_;
};

}  // namespace wvol::eval
