// Running gnuplot from the tools (charts are optional: without gnuplot they are skipped).
#pragma once

#include <string>

namespace wvol::cli {

// The full path of an executable found on PATH, or "".
std::string find_in_path(const std::string& program);

// A gnuplot string literal: single quotes, a quote written twice.
std::string gnuplot_quote(const std::string& s);

// Runs `gnuplot -e VARS SCRIPT` with its stdout sent to stderr (stdout may carry JSON).
// Returns gnuplot's exit status, or -1 when it could not be started.
int run_gnuplot_script(const std::string& gnuplot, const std::string& script, const std::string& vars);

// A benchmark's charts: `script` run with `vars` into `charts_dir` (created). Without gnuplot
// on PATH it says so on stderr and returns true (charts are optional); false with a message
// on stderr, naming the script, when gnuplot fails.
bool draw_charts(const std::string& tool, const std::string& script, const std::string& charts_dir,
                 const std::string& vars);

}  // namespace wvol::cli
