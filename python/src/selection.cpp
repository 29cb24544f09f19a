// Selections as runs of cells (selection.h).
#include "selection.h"

#include <algorithm>
#include <atomic>
#include <cstring>
#include <mutex>
#include <thread>

namespace wvol::python {
namespace {

struct Pick {
    uint32_t out;  // position along the output axis
    uint32_t at;   // index into the volume at the level
};

// [lo, hi) along one axis, and the picks inside it, ascending by index.
struct Run {
    uint32_t lo = 0, hi = 0;
    std::vector<Pick> picks;
    bool dense = false;  // picks are lo, lo + 1, ... hi - 1 at consecutive output positions
};

// The axis's picks in runs of consecutive cells (`cell` values each), cut where an index
// crosses a multiple of `piece` (0: never), so a piece spans at most one block.
std::vector<Run> runs_of(const AxisSelection& axis, uint32_t cell, uint32_t piece) {
    std::vector<Pick> picks(axis.index.size());
    for (size_t i = 0; i < picks.size(); ++i) picks[i] = {uint32_t(i), axis.index[i]};
    std::stable_sort(picks.begin(), picks.end(), [](const Pick& a, const Pick& b) { return a.at < b.at; });
    std::vector<Run> runs;
    for (const Pick& p : picks) {
        const bool joins = !runs.empty() && p.at / cell <= (runs.back().hi - 1) / cell + 1 &&
                           (piece == 0 || p.at / piece == runs.back().lo / piece);
        if (!joins) runs.push_back({p.at, p.at, {}, false});
        runs.back().hi = p.at + 1;
        runs.back().picks.push_back(p);
    }
    for (Run& r : runs) {
        r.dense = r.picks.size() == size_t(r.hi - r.lo);
        for (size_t t = 0; r.dense && t < r.picks.size(); ++t)
            r.dense = r.picks[t].at == r.lo + t && r.picks[t].out == r.picks[0].out + t;
    }
    return runs;
}

// Copies the picks of one decoded piece (`tmp`, the box of runs z, y, x) into `out`.
template <class T>
void scatter(const T* tmp, const Run& z, const Run& y, const Run& x, uint64_t out_ny, uint64_t out_nx, T* out) {
    const uint64_t bx = x.hi - x.lo, by = y.hi - y.lo;
    for (const Pick& pz : z.picks)
        for (const Pick& py : y.picks) {
            const T* src = tmp + (uint64_t(pz.at - z.lo) * by + (py.at - y.lo)) * bx;
            T* dst = out + (uint64_t(pz.out) * out_ny + py.out) * out_nx;
            if (x.dense) {
                std::memcpy(dst + x.picks[0].out, src, x.picks.size() * sizeof(T));
            } else {
                for (const Pick& px : x.picks) dst[px.out] = src[px.at - x.lo];
            }
        }
}

}  // namespace

int resolve_threads(int threads) {
    if (threads > 0) return threads;
    const unsigned n = std::thread::hardware_concurrency();
    return n ? int(n) : 1;
}

bool Selection::is_box() const {
    for (const AxisSelection& a : axis) {
        if (a.index.empty()) return false;
        for (size_t i = 1; i < a.index.size(); ++i)
            if (a.index[i] != a.index[0] + i) return false;
    }
    return true;
}

int Selection::array_result_axis() const {
    int place = 0, first = 3, last = -1;
    for (int a = 0; a < 3; ++a) {
        if (a == array_axis || axis[a].drop) first = std::min(first, a), last = std::max(last, a);
        if (a < array_axis && !axis[a].drop) ++place;
    }
    for (int a = first; a <= last; ++a)
        if (a != array_axis && !axis[a].drop) return 0;  // a slice between: numpy moves it first
    return place;
}

Status read_selection(const CompressedVolume& volume, int level, const Selection& sel, void* out, int threads) {
    const size_t vsize = voxel_size(volume.info().type);
    if (sel.count() == 0) return Status::Ok();
    if (sel.is_box()) {
        const auto& z = sel.axis[0].index;
        const auto& y = sel.axis[1].index;
        const auto& x = sel.axis[2].index;
        const Box box{x.front(), y.front(), z.front(), x.back() + 1, y.back() + 1, z.back() + 1};
        return volume.region(box, out, sel.count() * vsize, level, resolve_threads(threads));
    }
    const uint32_t cell = 4u >> level, block = 16u >> level;
    const std::vector<Run> rz = runs_of(sel.axis[0], cell, block), ry = runs_of(sel.axis[1], cell, block),
                           rx = runs_of(sel.axis[2], cell, 0);
    const uint64_t jobs = uint64_t(rz.size()) * ry.size() * rx.size();
    const uint64_t out_ny = sel.axis[1].index.size(), out_nx = sel.axis[2].index.size();
    std::atomic<uint64_t> next{0};
    std::mutex failed_mutex;
    Status failed;
    auto work = [&] {
        std::vector<uint8_t> tmp;
        for (uint64_t j; (j = next.fetch_add(1, std::memory_order_relaxed)) < jobs;) {
            const Run& x = rx[j % rx.size()];
            const Run& y = ry[(j / rx.size()) % ry.size()];
            const Run& z = rz[j / (rx.size() * ry.size())];
            const Box box{x.lo, y.lo, z.lo, x.hi, y.hi, z.hi};
            const uint64_t n = uint64_t(x.hi - x.lo) * (y.hi - y.lo) * (z.hi - z.lo);
            tmp.resize(n * vsize);
            Status s = volume.region(box, tmp.data(), tmp.size(), level, 1);
            if (!s.ok()) {
                std::lock_guard<std::mutex> lock(failed_mutex);
                if (failed.ok()) failed = s;
                next = jobs;
                return;
            }
            switch (vsize) {
                case 1: scatter(tmp.data(), z, y, x, out_ny, out_nx, static_cast<uint8_t*>(out)); break;
                case 2:
                    scatter(reinterpret_cast<const uint16_t*>(tmp.data()), z, y, x, out_ny, out_nx,
                            static_cast<uint16_t*>(out));
                    break;
                default:
                    scatter(reinterpret_cast<const uint32_t*>(tmp.data()), z, y, x, out_ny, out_nx,
                            static_cast<uint32_t*>(out));
            }
        }
    };
    const int workers = int(std::min<uint64_t>(uint64_t(resolve_threads(threads)), jobs));
    std::vector<std::thread> pool;
    for (int t = 1; t < workers; ++t) {
        try {
            pool.emplace_back(work);
        } catch (const std::system_error&) {
            break;  // the threads already running do the rest
        }
    }
    work();
    for (auto& t : pool) t.join();
    return failed;
}

}  // namespace wvol::python
