#include "wvol/eval/gnuplot.h"

#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

extern char** environ;

namespace wvol::eval {

std::string find_in_path(const std::string& program) {
    const char* path = std::getenv("PATH");
    if (!path) return "";
    std::string all = path;
    size_t start = 0;
    while (start <= all.size()) {
        size_t end = all.find(':', start);
        if (end == std::string::npos) end = all.size();
        // Appended piece by piece: GCC 12 warns (-Wrestrict, falsely) on a + "/" + b here.
        std::string candidate = end > start ? all.substr(start, end - start) : std::string(".");
        candidate += '/';
        candidate += program;
        struct stat st {};
        if (::stat(candidate.c_str(), &st) == 0 && S_ISREG(st.st_mode) &&
            ::access(candidate.c_str(), X_OK) == 0)
            return candidate;
        start = end + 1;
    }
    return "";
}

// gnuplot strings in single quotes: a quote is written twice.
std::string gnuplot_quote(const std::string& s) {
    std::string out = "'";
    for (char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
    return out + "'";
}

int run_gnuplot_script(const std::string& gnuplot, const std::string& script, const std::string& vars) {
    std::vector<std::string> args = {gnuplot, "-e", vars, script};
    std::vector<char*> argv;
    for (auto& s : args) argv.push_back(s.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, STDERR_FILENO, STDOUT_FILENO);
    pid_t pid = 0;
    std::fflush(stdout);
    const int rc = posix_spawn(&pid, gnuplot.c_str(), &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) return -1;
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0)
        if (errno != EINTR) return -1;
    if (WIFEXITED(status)) return WEXITSTATUS(status);
    return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

Status draw_charts(const std::string& script, const std::string& charts_dir, const std::string& vars,
                   const Log& log) {
    const std::string gnuplot = find_in_path("gnuplot");
    if (gnuplot.empty()) {
        log("gnuplot not found: no charts (scripts/install-deps.sh bench)");
        return Status::Ok();
    }
    std::error_code ec;
    std::filesystem::create_directories(charts_dir, ec);
    const int rc = run_gnuplot_script(gnuplot, script, vars);
    if (rc == 0) return Status::Ok();
    return Status(ErrorCode::kIo,
                  script + ": gnuplot failed (" +
                      (rc < 0 ? std::string("cannot start it") : "exit " + std::to_string(rc)) + ")");
}

}  // namespace wvol::eval
