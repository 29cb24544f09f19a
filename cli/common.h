// What every command shares: exit codes and the one-line error report. The formatting,
// file and signal helpers are the evaluation library's (one definition each), named here
// for the commands.
#pragma once

#include <cstdint>
#include <string>

#include "wvol/eval/files.h"
#include "wvol/eval/format.h"
#include "wvol/signals.h"
#include "wvol/status.h"

namespace wvol::cli {

// Exit codes (zstd's convention): 0 ok, 1 data or I/O error, 2 usage.
inline constexpr int kExitOk = 0;
inline constexpr int kExitData = 1;
inline constexpr int kExitUsage = 2;

// Prints "tool: file: message" as one line on stderr and returns kExitData.
int report_error(const std::string& tool, const std::string& file, const Status& status);
int report_error(const std::string& tool, const std::string& file, const std::string& message);

using eval::human_bytes;
using io::install_signal_handlers;
using eval::is_directory;
using eval::json_number;
using eval::path_exists;
using io::register_temp_file;

// Whether stderr is a terminal (for progress bars).
bool stderr_is_tty();

// The process's peak resident size so far, in bytes (the JSON's peak_rss_bytes); 0 if unknown.
uint64_t peak_rss_bytes();

// For commands that render frame after frame: glibc serves and returns blocks above its
// mmap threshold (at most 32 MiB by default) from fresh pages, so every frame's image
// (8 MiB at 512x1024, 64 MiB at 2048^2) was faulted in and zeroed by the kernel again: a
// few percent of a frame. Up to 256 MiB, freed memory is kept for the next frame instead.
void reuse_freed_frames();

}  // namespace wvol::cli
