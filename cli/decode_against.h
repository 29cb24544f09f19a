// A .wvol file decoded beside its original, for the commands that compare the two (check
// --against, report): one place says what "the same volume" means and how a failed decode
// is reported.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::cli {

// Checks that `cv` (opened from `file`) holds the original's shape and type, then decodes it
// into `decoded` (resized to the original's bytes). Returns kExitOk, or reports the problem
// as one line naming `file` and returns kExitData.
int decode_against(const std::string& tool, const std::string& file, const CompressedVolume& cv,
                   const io::Volume& original, const std::string& original_path, int threads,
                   std::vector<uint8_t>& decoded);

}  // namespace wvol::cli
