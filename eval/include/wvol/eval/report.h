// wvol eval: one .wvol file against its original (`wvol report ORIGINAL FILE.wvol`): the
// figures of quality.h, the error histogram, the worst block and the slice images, as
// text and as JSON.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "wvol/eval/quality.h"
#include "wvol/eval/slices.h"

namespace wvol::eval {

struct FileReport {
    std::string original, file;  // paths, as given
    Dims dims;
    VoxelType type = VoxelType::kI16;
    double spacing[3] = {1, 1, 1};
    bool lossless = false;
    double keep_percent = 0;
    uint64_t original_bytes = 0, file_bytes = 0;
    Quality quality;
    std::vector<Slice> slices;  // written, when asked for
};

std::string file_report_text(const FileReport& report);
nlohmann::json file_report_json(const FileReport& report);

}  // namespace wvol::eval
