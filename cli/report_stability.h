// `wvol report --stability`: every adversarial volume of stability.h through wvol (several
// keeps and lossless), zfp and zstd, with what each method did that a user must know.
#pragma once

#include <string>

namespace wvol::cli {

// Prints the table (or JSON with `json`); with a nonempty out_dir also writes
// stability.md, stability.csv and stability.json there (refusing to overwrite without
// `force`). Returns the process exit code.
int report_stability(const std::string& tool, const std::string& out_dir, bool json, bool force);

}  // namespace wvol::cli
