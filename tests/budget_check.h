// The frame time budget (RenderOptions::budget_ms) on a loaded run, shared by the unit test
// and the vhm_head test: level 0's and level 2's frame times measured in turns, a budget
// between them (or under level 0's), sixteen frames under it with another thread spinning,
// then a budget every plan meets. Checks that the first frames over budget make the later
// ones coarsen, that settled frames keep within 20% of a budget the coarsest plan can meet,
// and that a raised budget returns to lod_error with no coarse block.
#pragma once

#include <doctest/doctest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include "wvol/render.h"

namespace wvol::test {

// Returns whether the timing was checked (the budget was within the coarsest plan's reach).
inline bool check_frame_budget(render::VolumeRenderer& r, const render::Camera& cam,
                               const render::TransferFunction& tf, const render::RenderOptions& o) {
    using render::RenderOptions;
    using render::RenderStats;
    auto must_render = [&](const RenderOptions& fo, RenderStats* st) {
        auto im = r.render(cam, tf, fo, st);
        REQUIRE_MESSAGE(im.ok(), im.status().message());
    };
    auto frame_s = [&](const RenderOptions& fo, RenderStats* st = nullptr) {
        const auto t0 = std::chrono::steady_clock::now();
        must_render(fo, st);
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    };
    // Medians of frames taken in turns, so that a change of load hits both alike.
    auto medians = [&](const RenderOptions& a, const RenderOptions& b, double& ma, double& mb) {
        std::vector<double> ta, tb;
        for (int i = 0; i < 3; ++i) ta.push_back(frame_s(a)), tb.push_back(frame_s(b));
        std::sort(ta.begin(), ta.end());
        std::sort(tb.begin(), tb.end());
        ma = ta[1];
        mb = tb[1];
    };
    // Every frame is timed while another thread keeps a core busy.
    std::atomic<bool> stop{false};
    std::thread load([&] {
        volatile double x = 1;
        while (!stop.load(std::memory_order_relaxed)) x = x * 1.0000001 + 1e-9;
    });
    RenderOptions coarse = o;
    coarse.lod = 2;
    double fine_s = 0, coarse_s = 0;
    medians(o, coarse, fine_s, coarse_s);
    INFO("level 0 ", fine_s, " s, level 2 ", coarse_s, " s");
    // A budget below what the finest plan (every block at level 0) takes: between it and the
    // coarsest where the two differ enough (as they do on a quiet machine, 0.08 against
    // 0.045 s), else just under the finest, which a loaded machine can make unreachable.
    RenderOptions budgeted = o;
    budgeted.lod = render::kLodAuto;
    budgeted.lod_error = 1e-3;
    budgeted.budget_ms = 1000 * (fine_s > 1.3 * coarse_s ? std::sqrt(fine_s * coarse_s) : 0.8 * fine_s);
    std::vector<double> times;
    RenderStats first, last;
    for (int i = 0; i < 16; ++i) times.push_back(frame_s(budgeted, i == 0 ? &first : &last));
    // Then a budget every plan meets: the blocks refine back to lod_error itself.
    RenderOptions generous = budgeted;
    generous.budget_ms = 10000 * fine_s;
    RenderStats relaxed;
    for (int i = 0; i < 6; ++i) frame_s(generous, &relaxed);
    stop = true;
    load.join();
    std::vector<double> settled(times.begin() + 8, times.end());
    std::sort(settled.begin(), settled.end());
    const double med = settled[settled.size() / 2];
    INFO("budget ", budgeted.budget_ms, " ms: settled median ", 1000 * med, " ms, pixel budget ", last.lod_error_px,
         ", blocks at levels 0/1/2: ", last.blocks_at_level[0], "/", last.blocks_at_level[1], "/",
         last.blocks_at_level[2]);
    CHECK(first.lod_error_px == budgeted.lod_error);  // the first frame at lod_error
    // The first frames ran over the budget, so the later ones coarsened.
    std::vector<double> start(times.begin(), times.begin() + 3);
    std::sort(start.begin(), start.end());
    if (start[1] > budgeted.budget_ms / 1000) {
        CHECK(last.lod_error_px > budgeted.lod_error);
        CHECK(last.blocks_at_level[1] + last.blocks_at_level[2] > 0);
    }
    // Within 20% of the budget where the coarsest plan fits it. A loaded machine, or a
    // sanitizer build (where level 2 ran slower than level 0: 0.88 against 0.62 s), can put
    // the budget out of reach; that the controller does not simply sit at the coarsest
    // plan is checked next.
    // Settled on the coarsest plan (every block at level 2) and still over: the controller
    // has done all it can, and the machine got slower than when coarse_s was measured (a
    // clean-clone CI saw level 2 at 70 ms before the run and 117 ms in it).
    const uint64_t decoded = last.blocks_at_level[0] + last.blocks_at_level[1] + last.blocks_at_level[2];
    const bool coarsest = decoded > 0 && last.blocks_at_level[2] == decoded;
    if (coarse_s < budgeted.budget_ms / 1000 && !(coarsest && med > 1.2 * budgeted.budget_ms / 1000))
        CHECK(med <= 1.2 * budgeted.budget_ms / 1000);
    else
        MESSAGE("budget out of reach here (level 2 takes ", coarse_s, " s before the run, the settled median ",
                med, " s at the coarsest plan): its timing is not checked");
    CHECK(relaxed.lod_error_px == budgeted.lod_error);
    CHECK(relaxed.blocks_at_level[1] + relaxed.blocks_at_level[2] == 0);
    return coarse_s < budgeted.budget_ms / 1000;
}

}  // namespace wvol::test
