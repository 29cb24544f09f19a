// wvol view under load: 50 clients at once, each with its own tab, for
// WVOL_STRESS_SECONDS (default 60): frames still and moving, slices, facts, and malformed
// requests mixed in. Every answer must be the right one, nothing may crash, and the
// process may grow by at most 256 MiB after its first fifth (its renderers, one per tab,
// are made early; a leak keeps growing).
#include <doctest/doctest.h>

#include <atomic>
#include <cstdio>
#include <random>
#include <thread>
#include <vector>

#include "viewer_fixture.h"

using namespace wvol;
using namespace wvol::test;

namespace {

double resident_mib() {
    long pages = 0, resident = 0;
    if (FILE* f = std::fopen("/proc/self/statm", "r")) {
        if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
        std::fclose(f);
    }
    return double(resident) * double(sysconf(_SC_PAGESIZE)) / (1 << 20);
}

double stress_seconds() {
    const char* s = std::getenv("WVOL_STRESS_SECONDS");
    return s ? std::atof(s) : 60;
}

struct Tally {
    std::atomic<uint64_t> ok{0}, wrong{0}, superseded{0}, busy{0};
};

// One request of a random kind; false when the answer is wrong.
bool one_request(const ViewerFixture& f, std::mt19937& rng, int client, uint64_t& seq, Tally& tally,
                 std::string& why) {
    const std::string tab = "c" + std::to_string(client);
    switch (rng() % 6) {
        case 0:
        case 1: {  // frames: a moving one, then often a still one superseding it
            const std::string q = rng() % 2 ? "moving" : "still";
            const std::string patch = "\"camera\":{\"eye\":[" + std::to_string(int(rng() % 200) - 100) +
                                      ",-150,26],\"at\":[23.5,19.5,26.25],\"up\":[0,0,1]}";
            const RawResponse r = raw_request(f.port, f.post("/api/frame", ViewerFixture::frame_body(patch, q, ++seq, tab)));
            if (r.status == 409) return ++tally.superseded, true;
            if (r.status == 503) return ++tally.busy, true;
            const bool png = r.body.compare(0, 4, "\x89PNG") == 0, jpeg = r.body.compare(0, 3, "\xff\xd8\xff") == 0;
            why = "frame " + std::to_string(r.status);
            return r.status == 200 && (q == "still" ? png : jpeg);
        }
        case 2: {
            const char* axes[] = {"axial", "coronal", "sagittal"};
            const int axis = int(rng() % 3);
            const uint32_t count[] = {36, 40, 48};
            const RawResponse r = raw_request(f.port, f.get("/api/slice?v=0&axis=" + std::string(axes[axis]) +
                                                            "&i=" + std::to_string(rng() % count[axis])));
            why = "slice " + std::to_string(r.status);
            return r.status == 200 && !r.body.empty() && r.body.size() % 2 == 0;
        }
        case 3: {
            const RawResponse r = raw_request(f.port, f.get("/api/volumes"));
            why = "volumes " + std::to_string(r.status);
            return r.status == 200 && r.body.find("\"dims\":[48,40,36]") != std::string::npos;
        }
        case 4: {
            const RawResponse r = raw_request(f.port, "GET /api/volumes HTTP/1.1\r\nHost: " + f.host + "\r\n\r\n");
            why = "no token " + std::to_string(r.status);
            return r.status == 403;
        }
        default: {
            const RawResponse r = raw_request(f.port, f.post("/api/frame", "{\"volume\":0,\"width\":1e308}"));
            why = "bad json " + std::to_string(r.status);
            return r.status == 400;
        }
    }
}

}  // namespace

TEST_SUITE("viewer-stress") {

TEST_CASE("viewer: 50 clients at once get right answers, without a crash or a leak") {
    ViewerFixture f;
    const double seconds = stress_seconds();
    Tally tally;
    std::atomic<bool> stop{false};
    std::mutex mutex;
    std::string first_wrong;
    std::vector<std::thread> clients;
    for (int c = 0; c < 50; ++c) {
        clients.emplace_back([&, c] {
            std::mt19937 rng(uint32_t(c) * 7919u + 1);
            uint64_t seq = 0;
            std::string why;
            while (!stop) {
                if (one_request(f, rng, c, seq, tally, why)) {
                    ++tally.ok;
                } else {
                    ++tally.wrong;
                    std::lock_guard lock(mutex);
                    if (first_wrong.empty()) first_wrong = why;
                }
            }
        });
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds / 5));
    const double early = resident_mib();
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds * 4 / 5));
    const double late = resident_mib();
    stop = true;
    for (auto& t : clients) t.join();
    MESSAGE("50 clients, " << seconds << " s: " << tally.ok.load() << " right (" << tally.superseded.load()
                           << " superseded, " << tally.busy.load() << " busy), " << tally.wrong.load()
                           << " wrong; resident " << early << " -> " << late << " MiB");
    CHECK_MESSAGE(tally.wrong.load() == 0, first_wrong);
    CHECK(tally.ok.load() > 50);
    CHECK(late - early < 256);
    // Still serving afterwards.
    CHECK(raw_request(f.port, f.get("/api/volumes")).status == 200);
}

}  // TEST_SUITE
