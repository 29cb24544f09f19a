#include "wvol/signals.h"

#include <signal.h>
#include <unistd.h>

#include <cstring>

namespace wvol::io {
namespace {

// A fixed buffer: the handler may only touch async-signal-safe state.
char g_temp_path[4096];
volatile sig_atomic_t g_have_temp = 0;

void on_fatal_signal(int sig) {
    if (g_have_temp) unlink(g_temp_path);
    signal(sig, SIG_DFL);
    raise(sig);
}

}  // namespace

void install_signal_handlers() {
    signal(SIGXFSZ, SIG_IGN);
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) signal(sig, on_fatal_signal);
}

void register_temp_file(const std::string& path) {
    g_have_temp = 0;
    if (path.empty() || path.size() >= sizeof g_temp_path) return;
    std::memcpy(g_temp_path, path.c_str(), path.size() + 1);
    g_have_temp = 1;
}

}  // namespace wvol::io
