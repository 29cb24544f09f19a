// `wvol view FILE.wvol...`: serves the browser viewer until interrupted.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <thread>

#include "app.h"
#include "commands.h"
#include "wvol/viewer.h"

extern char** environ;

namespace wvol::cli {
namespace {

// Hands the URL to the desktop's browser when there is a desktop; never waits for it.
void open_browser(const std::string& url) {
    if (!std::getenv("DISPLAY") && !std::getenv("WAYLAND_DISPLAY")) return;
    const char* argv[] = {"xdg-open", url.c_str(), nullptr};
    pid_t pid = 0;
    if (posix_spawnp(&pid, "xdg-open", nullptr, nullptr, const_cast<char**>(argv), environ) == 0)
        std::thread([pid] { waitpid(pid, nullptr, 0); }).detach();
}

}  // namespace

int cmd_view(int argc, char** argv) {
    reuse_freed_frames();
    CLI::App app{"Explore .wvol files in a browser: a local server renders frames from the compressed "
                 "data as you drag (3D view, transfer functions, axial/coronal/sagittal slices)."};
    viewer::ViewerOptions o;
    bool no_browser = false;
    app.add_option("FILES", o.files, ".wvol files to view")->required();
    app.add_option("--port", o.port, "TCP port (default 0: any free port)");
    app.add_option("--listen", o.listen, "address to bind (default 127.0.0.1; 0.0.0.0 opens it to the network)");
    app.add_option("-T,--threads", o.threads, "render threads per frame, 0 = all cores")->check(CLI::Range(0, 1024));
    app.add_flag("--no-browser", no_browser, "only print the URL");
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    const std::string tool = argv[0];

    // Signals go to one waiting thread, which stops the server; every other thread
    // (connections, render workers) inherits the blocked mask.
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);
    signal(SIGPIPE, SIG_IGN);  // a browser that closes mid-frame is a write error, not a death

    auto v = viewer::Viewer::open(o);
    if (!v.ok()) return report_error(tool, "", v.status());
    viewer::Viewer& server = **v;
    if (o.listen != "127.0.0.1" && o.listen != "::1" && o.listen.rfind("127.", 0) != 0)
        std::fprintf(stderr,
                     "%s: warning: listening on %s: anyone who can reach this machine can try the port "
                     "(the token is still required)\n",
                     tool.c_str(), o.listen.c_str());
    std::printf("wvol view: %s\n", server.url().c_str());
    std::fflush(stdout);
    if (!no_browser) open_browser(server.url());
    std::thread waiter([&] {
        int sig = 0;
        sigwait(&signals, &sig);
        server.stop();
    });
    server.serve();
    // serve() returns only after stop(): the waiter has run.
    waiter.join();
    return kExitOk;
}

}  // namespace wvol::cli
