// wvol eval: charts through gnuplot. Charts are optional: without gnuplot they are skipped.
#pragma once

#include <string>

#include "wvol/eval/log.h"

namespace wvol::eval {

// The full path of an executable found on PATH, or "".
std::string find_in_path(const std::string& program);

// A gnuplot string literal: single quotes, a quote written twice.
std::string gnuplot_quote(const std::string& s);

// Runs `gnuplot -e VARS SCRIPT` with its stdout sent to stderr (stdout may carry JSON).
// Returns gnuplot's exit status, or -1 when it could not be started.
int run_gnuplot_script(const std::string& gnuplot, const std::string& script, const std::string& vars);

// A benchmark's charts: `script` run with `vars` into `charts_dir` (created). Without gnuplot
// on PATH it says so through `log` and succeeds (charts are optional); when gnuplot fails,
// an error naming the script.
Status draw_charts(const std::string& script, const std::string& charts_dir, const std::string& vars,
                   const Log& log);

}  // namespace wvol::eval
