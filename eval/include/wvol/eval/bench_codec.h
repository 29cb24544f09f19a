// wvol eval: the codec benchmark (`wvol bench codec`): ratio, quality and speed of each
// keep and of lossless, with medians over repetitions and the configurations interleaved
// so that drift on a noisy machine hits all of them alike. Quality is the encoder's own
// ErrorStats (wvol/wvol.h).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::eval {

struct CodecBenchOptions {
    std::vector<double> keeps;  // keep percentages, in this order; 0 is lossless
    std::vector<int> threads;   // one or two thread counts, each run for every keep
    int repeat = 5;             // runs; speeds are medians
    // Entropy stages, each run for every keep, one after the other (side by side).
    std::vector<EntropyStage> entropies = {EntropyStage::kModel};
};

struct CodecBenchRow {
    double keep = 0;    // 0: lossless
    EntropyStage entropy = EntropyStage::kModel;
    EncodeStats stats;  // of the first run at the first thread count
    // Median seconds per thread count (index as CodecBenchOptions::threads).
    std::vector<double> encode_s, open_s, decode_s;
};

struct CodecBench {
    std::string input;  // the volume's path, as given
    Dims dims;
    VoxelType type = VoxelType::kI16;
    uint64_t original_bytes = 0;
    CodecBenchOptions options;
    std::vector<CodecBenchRow> rows;
};

// Errors: the codec's, or kCorrupt when a lossless round trip differs.
Result<CodecBench> run_codec_bench(const io::Volume& volume, const std::string& input,
                                   const CodecBenchOptions& options);

// The `--json` object, and the Markdown table (speeds in MB/s of original voxels).
nlohmann::json codec_bench_json(const CodecBench& bench);
std::string codec_bench_table(const CodecBench& bench);

}  // namespace wvol::eval
