// Shared pieces of the command-line tools: error reporting, exit codes, JSON numbers.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "wvol/status.h"

namespace wvol::cli {

// Exit codes (zstd's convention): 0 ok, 1 data or I/O error, 2 usage.
inline constexpr int kExitOk = 0;
inline constexpr int kExitData = 1;
inline constexpr int kExitUsage = 2;

// Prints "tool: file: message" as one line on stderr and returns kExitData.
int report_error(const std::string& tool, const std::string& file, const Status& status);
int report_error(const std::string& tool, const std::string& file, const std::string& message);

// JSON has no infinity: non-finite numbers become the strings "inf", "-inf", "nan".
nlohmann::json json_number(double v);

// "128.45 MB" style sizes (decimal units, as zstd prints).
std::string human_bytes(double bytes);

// Ignores SIGXFSZ (so a file-size limit is an error, not a kill) and removes the
// registered temporary file on SIGINT/SIGTERM/SIGHUP before exiting.
void install_signal_handlers();
void register_temp_file(const std::string& path);  // "" to clear

bool path_exists(const std::string& path);
bool is_directory(const std::string& path);

// Whether stderr is a terminal (for progress bars).
bool stderr_is_tty();

}  // namespace wvol::cli
