// wvol eval: the stability suite (`wvol report --stability`): every adversarial volume of
// stability.h through wvol (several keeps and lossless), zfp and zstd, with what each
// method did that a user must know.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "wvol/eval/quality.h"

namespace wvol::eval {

struct StabilityRow {
    std::string case_name, method, setting;
    bool ok = false;
    std::string refusal;  // why the method declined, when !ok
    uint64_t raw_bytes = 0, bytes = 0;
    Quality q;
    std::vector<std::string> flags;  // what a user must know, worst first
};

// Every case at keeps 1, 5, 20, 100 and lossless, zfp at two relative tolerances (when
// built in) and zstd level 3, one thread each, in table order, flagged.
std::vector<StabilityRow> run_stability_suite();

// The table as Markdown (what the tool prints), CSV and JSON.
std::string stability_markdown(const std::vector<StabilityRow>& rows);
std::string stability_csv(const std::vector<StabilityRow>& rows);
nlohmann::json stability_json(const std::vector<StabilityRow>& rows);

}  // namespace wvol::eval
