// The two-level 3D Haar transform of one 4^3 cell, shared by encoder and decoder so
// that the encoder's min-max headers are computed by exactly the decoder's arithmetic.
//
// Coefficient order inside a cell (formats/wvol.md, "Cell coefficients"):
//   0               the cell average A
//   1..7            level-2 details D2[k], k = 1..7
//   8 + 7g + (k-1)  level-1 details D1[g][k] of group g = 0..7, k = 1..7
// A group is a 2^3 sub-cube: g = gx | gy<<1 | gz<<2 with gx = x>>1 (cell-local x);
// inside it a voxel is p = (x&1) | (y&1)<<1 | (z&1)<<2; detail k's bits name the axes
// on which it differences. Voxels inside a cell are indexed x + 4y + 16z.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

// Fuzz builds (WVOL_FUZZ_INSTRUMENT) leave the transforms uninstrumented: their control
// flow never depends on the data, so coverage there tells libFuzzer nothing, and tracing
// their loop tests took half of a small round trip's time.
#if defined(__clang__) && __clang_major__ >= 13
#define WVOL_NO_COVERAGE __attribute__((no_sanitize("coverage")))
#else
#define WVOL_NO_COVERAGE
#endif

namespace wvol::detail {

inline constexpr int coef_index_l1(int g, int k) { return 8 + 7 * g + (k - 1); }

struct CellTables {
    uint8_t voxel_of[8][8];  // [g][p] -> cell-local voxel index
    uint8_t group_of[64];    // voxel index -> g
    uint8_t pos_of[64];      // voxel index -> p
    constexpr CellTables() : voxel_of{}, group_of{}, pos_of{} {
        for (int z = 0; z < 4; ++z)
            for (int y = 0; y < 4; ++y)
                for (int x = 0; x < 4; ++x) {
                    int i = x + 4 * y + 16 * z;
                    int g = (x >> 1) | ((y >> 1) << 1) | ((z >> 1) << 2);
                    int p = (x & 1) | ((y & 1) << 1) | ((z & 1) << 2);
                    voxel_of[g][p] = uint8_t(i);
                    group_of[i] = uint8_t(g);
                    pos_of[i] = uint8_t(p);
                }
    }
};
inline constexpr CellTables kCell{};

// Sign of basis k at position p: (-1)^popcount(k & p).
inline constexpr int haar_sign(int k, int p) { return (__builtin_popcount(unsigned(k & p)) & 1) ? -1 : 1; }

// Unnormalized 8-point Walsh-Hadamard transform: v[p] = sum_k sign(k,p) c[k].
// It is its own inverse up to a factor 8.
template <class T>
WVOL_NO_COVERAGE inline void wht8(T* v) {
    for (int bit = 1; bit < 8; bit <<= 1)
        for (int i = 0; i < 8; ++i)
            if (!(i & bit)) {
                T a = v[i], b = v[i | bit];
                v[i] = a + b;
                v[i | bit] = a - b;
            }
}

// ---- lossy: averaging Haar ----
// Forward: c = WHT(v / 8). Scaling first keeps |c| <= max|v|, so float never overflows.
template <class T>
WVOL_NO_COVERAGE inline void forward_average_cell(const T* voxels, T* coef) {
    T avg[8];
    for (int g = 0; g < 8; ++g) {
        T t[8];
        for (int p = 0; p < 8; ++p) t[p] = voxels[kCell.voxel_of[g][p]] * T(0.125);
        wht8(t);
        avg[g] = t[0] * T(0.125);
        for (int k = 1; k < 8; ++k) coef[coef_index_l1(g, k)] = t[k];
    }
    wht8(avg);
    coef[0] = avg[0];
    for (int k = 1; k < 8; ++k) coef[k] = avg[k];
}
// (avg[g] holds the group mean pre-scaled by 1/8, so that wht8(avg) yields A and D2.)

template <class T>
WVOL_NO_COVERAGE inline void inverse_average_cell(const T* coef, T* voxels) {
    T avg[8];
    avg[0] = coef[0];
    for (int k = 1; k < 8; ++k) avg[k] = coef[k];
    wht8(avg);
    for (int g = 0; g < 8; ++g) {
        T t[8];
        t[0] = avg[g];
        for (int k = 1; k < 8; ++k) t[k] = coef[coef_index_l1(g, k)];
        wht8(t);
        for (int p = 0; p < 8; ++p) voxels[kCell.voxel_of[g][p]] = t[p];
    }
}

// ---- lossless: integer S-transform by lifting ----
// Per axis pair (x0, x1): d = x0 - x1, s = x1 + floor(d/2) = floor((x0 + x1)/2).
// Axes in order x, y, z forward; z, y, x inverse. Details grow by one bit per axis pass.
WVOL_NO_COVERAGE inline void lift_forward8(int64_t* v) {
    for (int bit = 1; bit < 8; bit <<= 1)
        for (int i = 0; i < 8; ++i)
            if (!(i & bit)) {
                int64_t d = v[i] - v[i | bit];
                v[i] = v[i | bit] + (d >> 1);
                v[i | bit] = d;
            }
}
// The inverse keeps its passes in locals: written in place over v, as the forward is, it
// was miscompiled by GCC 12.2 at -O3 once inlined into decode_cell (basic-block SLP dropped
// the store of v[7] between the z and y passes), and float32 lifting blocks decoded wrongly.
WVOL_NO_COVERAGE inline void unlift(int64_t& lo, int64_t& hi) {
    const int64_t x1 = lo - (hi >> 1);
    lo = hi + x1;
    hi = x1;
}
WVOL_NO_COVERAGE inline void lift_inverse8(int64_t* v) {
    int64_t a0 = v[0], a1 = v[1], a2 = v[2], a3 = v[3], a4 = v[4], a5 = v[5], a6 = v[6], a7 = v[7];
    unlift(a0, a4), unlift(a1, a5), unlift(a2, a6), unlift(a3, a7);  // z
    unlift(a0, a2), unlift(a1, a3), unlift(a4, a6), unlift(a5, a7);  // y
    unlift(a0, a1), unlift(a2, a3), unlift(a4, a5), unlift(a6, a7);  // x
    v[0] = a0, v[1] = a1, v[2] = a2, v[3] = a3, v[4] = a4, v[5] = a5, v[6] = a6, v[7] = a7;
}

WVOL_NO_COVERAGE inline void forward_lifting_cell(const int64_t* voxels, int64_t* coef) {
    int64_t avg[8];
    for (int g = 0; g < 8; ++g) {
        int64_t t[8];
        for (int p = 0; p < 8; ++p) t[p] = voxels[kCell.voxel_of[g][p]];
        lift_forward8(t);
        avg[g] = t[0];
        for (int k = 1; k < 8; ++k) coef[coef_index_l1(g, k)] = t[k];
    }
    lift_forward8(avg);
    for (int k = 0; k < 8; ++k) coef[k] = avg[k];
}

// ---- float32 bits <-> ordered integers, for exact float lossless ----
// Monotone map: integers compare like the floats they encode (NaN payloads kept as bits).
inline int64_t float_bits_to_ordered(uint32_t bits) {
    int32_t i = int32_t(bits);
    return i >= 0 ? int64_t(i) : int64_t(int32_t(uint32_t(i) ^ 0x7FFFFFFFu));
}
inline uint32_t ordered_to_float_bits(int64_t o) {
    int32_t i = int32_t(o);
    return i >= 0 ? uint32_t(i) : (uint32_t(i) ^ 0x7FFFFFFFu);
}

// ---- conversion of reconstructed values to the voxel type ----
// An integer type's to_voxel inside [lo, hi] (within the type's range): clamp in float so
// the conversion is defined, then round half away from zero.
template <class T>
inline T to_voxel_within(float v, float lo, float hi) {
    v = v > lo ? v : lo;  // written so that NaN (only from crafted files) becomes lo
    v = v < hi ? v : hi;
    return T(int32_t(v + (v >= 0 ? 0.5f : -0.5f)));
}

template <class T>
inline T to_voxel(float v) {
    if constexpr (std::is_same_v<T, float>) {
        constexpr float kMax = std::numeric_limits<float>::max();
        return v > kMax ? kMax : (v < -kMax ? -kMax : v);
    } else {
        return to_voxel_within<T>(v, float(std::numeric_limits<T>::min()), float(std::numeric_limits<T>::max()));
    }
}

// A file's output range [lo, hi] (formats/wvol.md, "Output range"; ±inf for none) narrowed
// to T's range, so that for integer types the two are one clamp in to_voxel_in_range.
template <class T>
inline void range_within_type(float& lo, float& hi) {
    if constexpr (!std::is_same_v<T, float>) {
        lo = std::max(lo, float(std::numeric_limits<T>::min()));
        hi = std::min(hi, float(std::numeric_limits<T>::max()));
    }
}

// A lossy transform's output value as a voxel inside [lo, hi], which range_within_type has
// narrowed: the decoder's and the encoder's one definition. NaN (only from crafted files)
// becomes lo for integer types and passes on for float, as to_voxel keeps it.
template <class T>
inline T to_voxel_in_range(float v, float lo, float hi) {
    if constexpr (std::is_same_v<T, float>) {
        v = v < lo ? lo : v;
        return to_voxel<T>(v > hi ? hi : v);
    } else {
        return to_voxel_within<T>(v, lo, hi);
    }
}

}  // namespace wvol::detail

namespace wvol::detail {

// Dequantization, in one place so encoder and decoder round identically.
inline float dequantize(int64_t q, float step) { return float(q) * step; }

// v[p] of wht8 for one position p, by the same butterflies as the full network (so the
// float result is bit-identical to wht8's), touching 7 of its 12 additions.
WVOL_NO_COVERAGE inline float wht8_at(const float* v, int p) {
    float w[4], u[2];
    for (int j = 0; j < 4; ++j) w[j] = (p & 1) ? v[2 * j] - v[2 * j + 1] : v[2 * j] + v[2 * j + 1];
    for (int j = 0; j < 2; ++j) u[j] = (p & 2) ? w[2 * j] - w[2 * j + 1] : w[2 * j] + w[2 * j + 1];
    return (p & 4) ? u[0] - u[1] : u[0] + u[1];
}

// lift_inverse8 evaluated at one position p.
WVOL_NO_COVERAGE inline int64_t lift_inverse8_at(const int64_t* v, int p) {
    // z pass: pairs (i, i|4) for i in 0..3 -> keep the half with z bit = p's.
    int64_t a[4], b[2];
    for (int i = 0; i < 4; ++i) {
        int64_t x1 = v[i] - (v[i | 4] >> 1);
        a[i] = (p & 4) ? x1 : v[i | 4] + x1;
    }
    // y pass on a[0..3] (index bits: x = bit0, y = bit1).
    for (int i = 0; i < 2; ++i) {
        int64_t x1 = a[i] - (a[i | 2] >> 1);
        b[i] = (p & 2) ? x1 : a[i | 2] + x1;
    }
    int64_t x1 = b[0] - (b[1] >> 1);
    return (p & 1) ? x1 : b[1] + x1;
}

}  // namespace wvol::detail
