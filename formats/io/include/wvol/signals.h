// The tools' signal handling around atomic outputs (io::AtomicFile, volume_io.h): a tool
// killed by a signal leaves no temporary behind.
#pragma once

#include <string>

namespace wvol::io {

// Ignores SIGXFSZ (so a file-size limit is an error, not a kill) and removes the
// registered temporary file on SIGINT/SIGTERM/SIGHUP before dying of the signal.
void install_signal_handlers();
void register_temp_file(const std::string& path);  // "" to clear

}  // namespace wvol::io
