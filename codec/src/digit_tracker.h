// Streaming encode (encode_stream.cpp): the low bits of the threshold's likely first digits,
// gathered during pass 1 so that pass 2 rarely has to read the input again.
//
// After each layer, the first-digit histogram so far, scaled to the whole volume, points at
// the digit the threshold will likely have; that digit and kReach on either side start being
// tracked: from then on, every magnitude with a tracked first digit adds its other 20 bits
// to that digit's histogram (the one pass 2 would build). When pass 1 ends, a threshold whose
// digit was tracked from the first layer needs no pass 2; one tracked from a later layer
// needs pass 2 over the layers before it only. On volumes whose statistics settle in the first
// layers (the estimate moves little), pass 2 disappears.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "parallel.h"
#include "threshold.h"
#include "wvol/block_grid.h"

namespace wvol::detail {

class DigitTracker {
public:
    static constexpr int kReach = 3;           // digits tracked on either side of the estimate
    static constexpr size_t kMaxTracked = 10;
    // Each digit's low bits are kept as a list until it holds 2^19 of them (2 MB), then
    // counted in their histogram (2^20 counts, 8 MB). What the lists and histograms may
    // take in all is `budget` bytes: when a digit would outgrow it, the digits farthest from
    // the estimate are dropped (left to pass 2) to make room. budget_for() gives 2 slabs'
    // bytes, 32 to 80 MB.
    static uint64_t budget_for(uint64_t slab_bytes) {
        return std::clamp<uint64_t>(2 * slab_bytes, uint64_t(32) << 20, uint64_t(80) << 20);
    }
    explicit DigitTracker(uint64_t budget = 0) : budget_(budget) {}

    // After layer `layer` (its coefficients in `coefs`, `nblocks` blocks): `first_digit` the
    // histogram of the layers so far, which hold `share` of the volume's details, of which
    // n_keep are to be kept in all.
    void add_layer(uint32_t layer, const float* coefs, uint64_t nblocks, const std::vector<uint64_t>& first_digit,
                   double share, uint64_t n_keep, int threads) {
        const uint64_t n_here = uint64_t(std::llround(double(n_keep) * share));
        if (n_here > 0) {
            const ThresholdStart est = threshold_from_first_digit(first_digit.data(), n_here);
            if (!est.final) estimate_ = est.first, start_near(est.first, layer);
        }
        if (tracked_.empty()) return;
        std::vector<int8_t> slot_of(kBuckets, -1);
        for (size_t i = 0; i < tracked_.size(); ++i) slot_of[tracked_[i].first] = int8_t(i);
        const int workers = parallel_workers(nblocks, threads, 16);
        std::vector<std::vector<uint32_t>> found(static_cast<size_t>(workers));
        parallel_for(nblocks, workers, 16, [&](uint64_t b, int w) {
            for_each_weighted_bits(coefs + b * kBlockVoxels, [&](uint32_t bits) {
                const int8_t s = bits ? slot_of[bits >> kDigits[0].shift] : int8_t(-1);
                if (s >= 0) found[size_t(w)].push_back(uint32_t(s) << kDigits[0].shift | (bits & (kLowBuckets - 1)));
            });
        });
        for (const auto& f : found)
            for (const uint32_t v : f) add(tracked_[v >> kDigits[0].shift], v & (kLowBuckets - 1));
    }

    // The low bits gathered for first digit `first`, and the first layer they cover; false
    // when it was not tracked.
    bool take(uint32_t first, std::vector<uint64_t>& low, uint32_t& from_layer) {
        for (Tracked& t : tracked_)
            if (t.first == first && !t.dropped) {
                if (t.counts.empty()) {  // counted now, for pass 2's histogram (held by the caller)
                    t.counts.assign(kLowBuckets, 0);
                    for (const uint32_t v : t.values) ++t.counts[v];
                }
                low = std::move(t.counts);
                from_layer = t.from_layer;
                return true;
            }
        return false;
    }

private:
    struct Tracked {
        uint32_t first = 0, from_layer = 0;
        bool dropped = false;
        std::vector<uint32_t> values;  // until counted
        std::vector<uint64_t> counts;  // kLowBuckets, once counted
    };
    static constexpr uint64_t kCountsBytes = kLowBuckets * sizeof(uint64_t);

    void add(Tracked& t, uint32_t low) {
        if (t.dropped) return;
        if (!t.counts.empty()) {
            ++t.counts[low];
            return;
        }
        if (t.values.size() == t.values.capacity()) {  // the list grows, or is counted
            const uint64_t grown = std::max<uint64_t>(64, 2 * t.values.capacity()) * sizeof(uint32_t);
            const bool to_counts = t.values.size() >= kLowBuckets / 2;
            const uint64_t need = to_counts ? kCountsBytes : grown;
            if (!make_room(need, t)) return;
            used_ += need;
            if (to_counts) {
                t.counts.assign(kLowBuckets, 0);
                for (const uint32_t v : t.values) ++t.counts[v];
                used_ -= t.values.capacity() * sizeof(uint32_t);
                std::vector<uint32_t>().swap(t.values);
                ++t.counts[low];
                return;
            }
            used_ -= t.values.capacity() * sizeof(uint32_t);
            t.values.reserve(grown / sizeof(uint32_t));
        }
        t.values.push_back(low);
    }

    void start_near(uint32_t estimate, uint32_t layer) {
        const int lo = std::max(0, int(estimate) - kReach), hi = std::min(int(kBuckets) - 1, int(estimate) + kReach);
        for (int d = lo; d <= hi && tracked_.size() < kMaxTracked; ++d) {
            const bool known = std::any_of(tracked_.begin(), tracked_.end(),
                                           [&](const Tracked& t) { return t.first == uint32_t(d); });
            if (!known) tracked_.push_back({uint32_t(d), layer, false, {}, {}});
        }
    }

    uint64_t held(const Tracked& t) const {
        return t.counts.empty() ? t.values.capacity() * sizeof(uint32_t) : kCountsBytes;
    }
    uint32_t distance(const Tracked& t) const {
        return t.first > estimate_ ? t.first - estimate_ : estimate_ - t.first;
    }
    void drop(Tracked& t) {
        used_ -= held(t);
        t.dropped = true;
        std::vector<uint32_t>().swap(t.values);
        std::vector<uint64_t>().swap(t.counts);
    }
    // Drops the digits at least as far from the estimate as `wanting`, farthest first,
    // until `need` more bytes fit; false when `wanting` itself was dropped.
    bool make_room(uint64_t need, Tracked& wanting) {
        while (used_ + need > budget_) {
            Tracked* far = &wanting;
            for (Tracked& t : tracked_)
                if (!t.dropped && &t != &wanting && held(t) > 0 && distance(t) > distance(*far)) far = &t;
            drop(*far);
            if (far == &wanting) return false;
        }
        return true;
    }

    uint64_t budget_ = 0, used_ = 0;
    uint32_t estimate_ = 0;
    std::vector<Tracked> tracked_;
};

}  // namespace wvol::detail
