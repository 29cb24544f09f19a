// wvol eval: adversarial volumes, the cases where compression methods fail. Shared by
// `wvol phantom --kind`, `wvol report --stability` and the stability tests.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "wvol/volume_io.h"

namespace wvol::eval {

struct StabilityCase {
    std::string name;      // "noise_i16", "checker1_i16", "size_17x1x300", ...
    std::string what;      // one line for tables and --help
    io::Volume volume;
};

// Names of every case, in table order.
std::vector<std::string> stability_case_names();

// The case called `name`, or an empty name when there is no such case. Deterministic:
// the same name gives the same bytes on every machine.
StabilityCase make_stability_case(const std::string& name);

}  // namespace wvol::eval
