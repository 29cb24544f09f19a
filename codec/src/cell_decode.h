// Decoding one cell of the random-access form (volume_impl.h): the arithmetic of the two
// transforms, and the traversal they share. Every access (access.cpp, block_decode.h)
// ends here; the reader's parsing (open.cpp) never does.
#pragma once

#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

#include "kernels.h"
#include "volume_impl.h"

namespace wvol::detail {

// The two transforms differ only in arithmetic; the traversal of a cell is shared.
struct LossyArith {
    using A = float;
    float s2, s1;
    float lo = -INFINITY, hi = INFINITY;  // the file's output range (major 3), else none
    A average(const CellEntry& e) const { return e.avg_f; }
    A level2(int64_t q) const { return dequantize(q, s2); }
    A level1(int64_t q) const { return dequantize(q, s1); }
    static void inverse(A* v) { wht8(v); }
    static A inverse_at(const A* v, int p) { return wht8_at(v, p); }
    // lo and hi are narrowed to the type's range at open (range_within_type), so a range
    // costs nothing over to_voxel.
    template <class T>
    T out(A v) const {
        return to_voxel_in_range<T>(v, lo, hi);
    }
};

struct LosslessArith {
    using A = int64_t;
    A average(const CellEntry& e) const { return e.avg_i; }
    A level2(int64_t q) const { return q; }
    A level1(int64_t q) const { return q; }
    static void inverse(A* v) { lift_inverse8(v); }
    static A inverse_at(const A* v, int p) { return lift_inverse8_at(v, p); }
    template <class T>
    static T out(A v) {
        if constexpr (std::is_same_v<T, float>) {
            uint32_t bits = ordered_to_float_bits(v);
            float f;
            std::memcpy(&f, &bits, 4);
            return f;
        } else {
            // Clamped only for crafted files: an encoder's output is always in range.
            constexpr int64_t lo = std::numeric_limits<T>::min(), hi = std::numeric_limits<T>::max();
            return T(v < lo ? lo : (v > hi ? hi : v));
        }
    }
};

// wht8 of eight floats held as (lo, hi) = (v[0..3], v[4..7]), four lanes at once: the same
// butterflies in the same order, each with wht8's operands in wht8's order, so the same
// floats to the bit. (GCC's own vectorizing of wht8 over an array stalls on the stores.)
using F4x = float __attribute__((vector_size(16)));
[[gnu::always_inline]] inline void wht8_lanes(F4x& lo, F4x& hi) {
    auto pairs = [](F4x x, auto swap, auto pick) {
        const F4x y = swap(x), sum = x + y, diff = y - x;  // at each pair's first lane a + b, second a - b
        return pick(sum, diff);
    };
    auto swap1 = [](F4x x) { return __builtin_shufflevector(x, x, 1, 0, 3, 2); };
    auto pick1 = [](F4x s, F4x d) { return __builtin_shufflevector(s, d, 0, 5, 2, 7); };
    auto swap2 = [](F4x x) { return __builtin_shufflevector(x, x, 2, 3, 0, 1); };
    auto pick2 = [](F4x s, F4x d) { return __builtin_shufflevector(s, d, 0, 1, 6, 7); };
    lo = pairs(lo, swap1, pick1);
    hi = pairs(hi, swap1, pick1);
    lo = pairs(lo, swap2, pick2);
    hi = pairs(hi, swap2, pick2);
    const F4x a = lo, b = hi;
    lo = a + b;
    hi = a - b;
}

// LossyArith::out<T>() of four values, as float: to_voxel_in_range's comparisons lane by
// lane, and for integer types its rounding (the value lies within T's range, so the
// integer converts to float exactly as T's value would).
template <class T>
inline F4x out_lanes(const LossyArith& ar, F4x v) {
    const F4x lo = {ar.lo, ar.lo, ar.lo, ar.lo}, hi = {ar.hi, ar.hi, ar.hi, ar.hi};
    if constexpr (std::is_same_v<T, float>) {
        constexpr float kMax = std::numeric_limits<float>::max();
        const F4x mx = {kMax, kMax, kMax, kMax};
        v = v < lo ? lo : v;
        v = v > hi ? hi : v;
        return v > mx ? mx : (v < -mx ? -mx : v);
    } else {
        using I4 = int32_t __attribute__((vector_size(16)));
        v = v > lo ? v : lo;  // NaN becomes lo
        v = v < hi ? v : hi;
        const F4x half = {0.5f, 0.5f, 0.5f, 0.5f};
        const F4x r = v + (v >= F4x{} ? half : -half);
        return __builtin_convertvector(__builtin_convertvector(r, I4), F4x);
    }
}

// Lanes (0, 1) of v at p[0], p[1] and lanes (2, 3) at p[s], p[s + 1].
inline void store_pairs(float* p, size_t s, F4x v) {
    std::memcpy(p, &v, 8);
    const F4x h = __builtin_shufflevector(v, v, 2, 3, 2, 3);
    std::memcpy(p + s, &h, 8);
}

// A cell's outputs, shared by both arithmetics: level 1's eight group averages, one group's
// eight voxels (p x fastest, at o's 2^3 with strides 1, sy, sz), or one value for all eight.
template <class T, class O, class Ar, class A>
inline void write_level1(const Ar& ar, O* out, size_t sy, size_t sz, const A a[8]) {
    for (int g = 0; g < 8; ++g)
        out[(g & 1) + sy * ((g >> 1) & 1) + sz * (g >> 2)] = O(ar.template out<T>(a[g]));
}
template <class T, class O, class Ar, class A>
inline void write_group(const Ar& ar, O* o, size_t sy, size_t sz, const A t[8]) {
    o[0] = O(ar.template out<T>(t[0]));
    o[1] = O(ar.template out<T>(t[1]));
    o[sy] = O(ar.template out<T>(t[2]));
    o[sy + 1] = O(ar.template out<T>(t[3]));
    o[sz] = O(ar.template out<T>(t[4]));
    o[sz + 1] = O(ar.template out<T>(t[5]));
    o[sz + sy] = O(ar.template out<T>(t[6]));
    o[sz + sy + 1] = O(ar.template out<T>(t[7]));
}
template <class O>
inline void fill_group(O* o, size_t sy, size_t sz, O v) {
    o[0] = o[1] = o[sy] = o[sy + 1] = o[sz] = o[sz + 1] = o[sz + sy] = o[sz + sy + 1] = v;
}

// decode_cell() of a lossy cell that has details: the level-2 and level-1 inverses by
// wht8_lanes, with the coefficients gathered into registers.
template <int level, class T, class V, class O>
inline void decode_lossy_details(const LossyArith& ar, float avg, const uint8_t* p, O* out, size_t sy,
                                 size_t sz) {
    const uint64_t m = load_mask(p);
    const uint8_t* vals = p + 8;
    uint32_t vi = 0;
    // Branch-free gathers (the arena's padding makes the speculative load safe).
    auto next = [&](uint32_t bit, float step) {
        const float v = dequantize(load_value<V>(vals, vi), step);
        vi += bit;
        return bit ? v : 0.0f;
    };
    float d2[8];
    d2[0] = avg;
    for (int k = 1; k < 8; ++k) d2[k] = next(uint32_t(m >> k) & 1, ar.s2);
    F4x alo = {d2[0], d2[1], d2[2], d2[3]}, ahi = {d2[4], d2[5], d2[6], d2[7]};
    wht8_lanes(alo, ahi);  // the level-1 averages
    const float a[8] = {alo[0], alo[1], alo[2], alo[3], ahi[0], ahi[1], ahi[2], ahi[3]};
    if constexpr (level == 1) {
        write_level1<T>(ar, out, sy, sz, a);
        return;
    }
    for (int g = 0; g < 8; ++g) {
        O* o = out + 2 * (g & 1) + 2 * sy * ((g >> 1) & 1) + 2 * sz * (g >> 2);
        const unsigned gm = unsigned(m >> (8 + 7 * g)) & 0x7F;
        if (!gm) {
            fill_group(o, sy, sz, O(ar.template out<T>(a[g])));
            continue;
        }
        float t[8];
        t[0] = a[g];
        for (int k = 1; k < 8; ++k) t[k] = next((gm >> (k - 1)) & 1, ar.s1);
        F4x lo = {t[0], t[1], t[2], t[3]}, hi = {t[4], t[5], t[6], t[7]};
        wht8_lanes(lo, hi);
        if constexpr (std::is_same_v<O, float>) {
            store_pairs(o, sy, out_lanes<T>(ar, lo));
            store_pairs(o + sz, sy, out_lanes<T>(ar, hi));
        } else {
            const float r[8] = {lo[0], lo[1], lo[2], lo[3], hi[0], hi[1], hi[2], hi[3]};
            write_group<T>(ar, o, sy, sz, r);
        }
    }
}

// Writes cell `e` at `level` into out with strides (1, sy, sz): 4^3 values at level 0,
// 2^3 (group averages) at level 1, 1 (the cell average) at level 2. Values are T's; `O`
// is what is stored (T, or float for a renderer's samples: T's value converted).
// The level is a template parameter so that loop bounds are constants the compiler can
// unroll and vectorize.
template <int level, class T, class V, class Ar, class O = T>
inline void decode_cell(const Ar& ar, const CellEntry& e, const uint8_t* payload, O* out, size_t sy,
                        size_t sz) {
    using A = typename Ar::A;
    const A avg = ar.average(e);
    if constexpr (level == 2) {
        out[0] = O(ar.template out<T>(avg));
        return;
    }
    constexpr int n = level == 0 ? 4 : 2;
    if (e.offset == kNoDetails) {
        const O v = O(ar.template out<T>(avg));
        for (int z = 0; z < n; ++z)
            for (int y = 0; y < n; ++y)
                for (int x = 0; x < n; ++x) out[x + sy * y + sz * z] = v;
        return;
    }
    const uint8_t* p = payload + e.offset;
    if constexpr (std::is_same_v<Ar, LossyArith>) {
        decode_lossy_details<level, T, V>(ar, avg, p, out, sy, sz);
        return;
    }
    const uint64_t m = load_mask(p);
    const uint8_t* vals = p + 8;
    uint32_t vi = 0;
    A a[8];
    a[0] = avg;
    // Branch-free gathers (the arena's padding makes the speculative load safe).
    for (int k = 1; k < 8; ++k) {
        const uint32_t bit = uint32_t(m >> k) & 1;
        const A v = ar.level2(load_value<V>(vals, vi));
        a[k] = bit ? v : A(0);
        vi += bit;
    }
    Ar::inverse(a);  // a[g]: the level-1 averages
    if constexpr (level == 1) {
        write_level1<T>(ar, out, sy, sz, a);
        return;
    }
    for (int g = 0; g < 8; ++g) {
        O* o = out + 2 * (g & 1) + 2 * sy * ((g >> 1) & 1) + 2 * sz * (g >> 2);
        const unsigned gm = unsigned(m >> (8 + 7 * g)) & 0x7F;
        if (!gm) {
            fill_group(o, sy, sz, O(ar.template out<T>(a[g])));
            continue;
        }
        A t[8];
        t[0] = a[g];
        for (int k = 1; k < 8; ++k) {
            const uint32_t bit = (gm >> (k - 1)) & 1;
            const A v = ar.level1(load_value<V>(vals, vi));
            t[k] = bit ? v : A(0);
            vi += bit;
        }
        Ar::inverse(t);
        write_group<T>(ar, o, sy, sz, t);
    }
}

// One value at `level` from at most 15 coefficients. Branch-free where the data decides
// (which details exist, how wide the block's values are): on random access those
// branches would mispredict, and a mispredict costs more than the arithmetic.
template <class T, class Ar>
inline T voxel_in_cell(const Ar& ar, const CellEntry& e, const uint8_t* payload, int wl, int level, int g,
                       int pos) {
    using A = typename Ar::A;
    const A avg = ar.average(e);
    if (level == 2 || e.offset == kNoDetails) return ar.template out<T>(avg);
    const uint8_t* p = payload + e.offset;
    const uint64_t m = load_mask(p);
    const uint8_t* vals = p + 8;
    A a[8];
    a[0] = avg;
    uint32_t vi = 0;
    for (int k = 1; k < 8; ++k) {
        const uint32_t bit = uint32_t(m >> k) & 1;
        const A v = ar.level2(load_any(vals, vi, wl));
        a[k] = bit ? v : A(0);
        vi += bit;
    }
    const A ag = Ar::inverse_at(a, g);
    if (level == 1) return ar.template out<T>(ag);
    const unsigned gm = unsigned(m >> (8 + 7 * g)) & 0x7F;
    uint32_t gi = uint32_t(__builtin_popcountll(m & ((uint64_t(1) << (8 + 7 * g)) - 1)));
    A t[8];
    t[0] = ag;
    for (int k = 1; k < 8; ++k) {
        const uint32_t bit = (gm >> (k - 1)) & 1;
        const A v = ar.level1(load_any(vals, gi, wl));
        t[k] = bit ? v : A(0);
        gi += bit;
    }
    return ar.template out<T>(Ar::inverse_at(t, pos));
}

// Calls fn(arith, value-type tag) for the volume's transform and a block's value width.
template <class Fn>
inline auto with_arith(const VolumeImpl& vol, uint8_t code, Fn&& fn) {
    const int wl = code & kValueWidthMask;
    auto by_width = [&](const auto& ar) {
        switch (wl) {
            case 0: return fn(ar, int8_t{});
            case 1: return fn(ar, int16_t{});
            case 2: return fn(ar, int32_t{});
            default: return fn(ar, int64_t{});
        }
    };
    if (vol.lossless() || (code & kLiftingBlock)) return by_width(LosslessArith{});
    return by_width(LossyArith{vol.step_l2, vol.step_l1, vol.clamp_min, vol.clamp_max});
}

// Calls fn(std::integral_constant<int, level>) for a runtime level in 0..2.
template <class Fn>
inline void with_level(int level, Fn&& fn) {
    switch (level) {
        case 0: fn(std::integral_constant<int, 0>{}); break;
        case 1: fn(std::integral_constant<int, 1>{}); break;
        default: fn(std::integral_constant<int, 2>{}); break;
    }
}

}  // namespace wvol::detail
