// A minimal dynamic parallel-for: workers pull indices from an atomic counter, so
// uneven items (empty versus dense blocks) balance themselves.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <new>
#include <system_error>
#include <thread>
#include <vector>

namespace wvol::detail {

inline int resolve_threads(int requested) {
    if (requested > 0) return requested;
    unsigned hw = std::thread::hardware_concurrency();
    return hw ? int(hw) : 1;
}

// How many workers parallel_for(n, threads, grain, ...) runs: never more than there are
// grains of work, so per-worker scratch can be sized by it.
inline int parallel_workers(uint64_t n, int threads, uint64_t grain) {
    const uint64_t grains = (n + grain - 1) / std::max<uint64_t>(grain, 1);
    return int(std::max<uint64_t>(1, std::min<uint64_t>(uint64_t(resolve_threads(threads)), grains)));
}

// Calls fn(i, worker) for i in [0, n), with `grain` consecutive indices per grab.
template <class Fn>
void parallel_for(uint64_t n, int threads, uint64_t grain, Fn&& fn) {
    threads = parallel_workers(n, threads, grain);
    if (threads <= 1) {
        for (uint64_t i = 0; i < n; ++i) fn(i, 0);
        return;
    }
    std::atomic<uint64_t> next{0};
    auto work = [&](int worker) {
        for (;;) {
            uint64_t begin = next.fetch_add(grain, std::memory_order_relaxed);
            if (begin >= n) break;
            uint64_t end = std::min(n, begin + grain);
            for (uint64_t i = begin; i < end; ++i) fn(i, worker);
        }
    };
    // Workers pull their work, so when the system refuses a thread (an address-space limit
    // leaves no room for its stack) the ones already running do the rest.
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) {
        try {
            pool.emplace_back(work, t);
        } catch (const std::system_error&) {
            break;
        } catch (const std::bad_alloc&) {
            break;
        }
    }
    work(0);
    for (auto& t : pool) t.join();
}

}  // namespace wvol::detail
