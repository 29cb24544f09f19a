// wvol eval: the benchmarks' clock, medians, and thread counts.
#pragma once

#include <chrono>
#include <vector>

namespace wvol::eval {

using Clock = std::chrono::steady_clock;

inline Clock::time_point now() {
    return Clock::now();
}

inline double seconds_between(Clock::time_point t0, Clock::time_point t1) {
    return std::chrono::duration<double>(t1 - t0).count();
}

inline double seconds_since(Clock::time_point t0) {
    return seconds_between(t0, now());
}

// The median (the mean of the middle two for an even count); 0 for none.
double median(std::vector<double> v);

// Threads: N > 0 is N; 0 (or less) is every core the system reports, at least 1. (The
// codec keeps the same rule privately, in codec/src/parallel.h: it depends on nothing.)
int resolve_threads(int threads);

}  // namespace wvol::eval
