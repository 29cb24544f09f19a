#include "common.h"

#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <mutex>

namespace wvol::cli {

int report_error(const std::string& tool, const std::string& file, const std::string& message) {
    std::string line = tool + ": ";
    if (!file.empty()) line += file + ": ";
    line += message;
    // Keep it to one line whatever the message holds.
    for (char& c : line)
        if (c == '\n' || c == '\r') c = ' ';
    std::fprintf(stderr, "%s\n", line.c_str());
    return kExitData;
}

int report_error(const std::string& tool, const std::string& file, const Status& status) {
    return report_error(tool, file, status.message());
}

nlohmann::json json_number(double v) {
    if (std::isnan(v)) return "nan";
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    return v;
}

std::string human_bytes(double bytes) {
    const char* units[] = {"B", "KB", "MB", "GB", "TB"};
    int u = 0;
    while (bytes >= 1000 && u < 4) {
        bytes /= 1000;
        ++u;
    }
    char buf[32];
    std::snprintf(buf, sizeof buf, u ? "%.2f %s" : "%.0f %s", bytes, units[u]);
    return buf;
}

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

bool path_exists(const std::string& path) {
    struct stat st;
    return ::stat(path.c_str(), &st) == 0;
}

bool is_directory(const std::string& path) {
    struct stat st;
    return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

bool stderr_is_tty() { return isatty(STDERR_FILENO) == 1; }

}  // namespace wvol::cli
