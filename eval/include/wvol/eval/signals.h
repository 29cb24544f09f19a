// wvol eval: the tools' signal handling around atomic outputs (io::AtomicFile). It lives
// here, beside the engines, because the tests that check it link this library and no
// tool library; it belongs with AtomicFile in formats/io.
#pragma once

#include <string>

namespace wvol::eval {

// Ignores SIGXFSZ (so a file-size limit is an error, not a kill) and removes the
// registered temporary file on SIGINT/SIGTERM/SIGHUP before dying of the signal.
void install_signal_handlers();
void register_temp_file(const std::string& path);  // "" to clear

}  // namespace wvol::eval
