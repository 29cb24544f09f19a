// The renderer's transfer-function lookup table (internal to wvol_render).
//
// A TfTable samples a TransferFunction at n values evenly spaced over [lo, hi] (the
// volume's min-max): entry i holds the colour and opacity at x_i = lo + i * h,
// h = (hi - lo) / (n - 1). A lookup takes the nearest entry, so it returns the TF at a
// value at most h / 2 away: the error is at most (h / 2) * the TF's steepest slope, and a
// jump in the TF (skin's opacity floor at -800 HU) moves by up to h / 2. For a CT range
// of -3024..3071 HU and the default 4096 entries, h = 1.49 HU, and the presets' largest
// opacity error is 0.02 for muscle (its sharpness-0.92 rise about 31 HU), 0.008 for bone
// and 0.0015 for skin away from its jump; at_linear() cuts these to 0.0014, 0.0001 and
// 0.0005.
//
// visible() and max_opacity() answer for the continuous TF, not for the samples: each
// entry also stores the TF's exact maximum opacity over its bin [x_i - h/2, x_i + h/2]
// (the first bin reaching down to -inf, the last up to +inf), and a query widens its
// range by one entry on each side, so neither a narrow opacity spike between two samples
// nor float rounding in a lookup's index can make a visible range read as empty.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <utility>
#include <vector>

#include "wvol/render.h"
#include "wvol/status.h"

namespace wvol::render::detail {

// Four floats in one SSE register (GCC and Clang vector extension): an RGBA entry.
using F4 = float __attribute__((vector_size(16)));

// The TF's own piecewise-linear functions, evaluated exactly in double. Constant beyond
// the end points; where several points share an x (a jump), the last of them holds from
// that x on.
double tf_opacity(const TransferFunction& tf, double v);
void tf_color(const TransferFunction& tf, double v, double rgb[3]);
// The sRGB decoding of one channel in [0, 1] (IEC 61966-2-1).
double srgb_to_linear(double c);
// The largest opacity of the TF over [a, b] (a <= b), exactly.
double tf_max_opacity(const TransferFunction& tf, double a, double b);

// What a TransferFunction must satisfy: at least one colour and one opacity point, all
// finite, x non-decreasing (repeats allowed), colours and opacities in [0, 1],
// opacity_unit_distance > 0, finite shading terms. kInvalidArgument naming the field.
Status validate_transfer_function(const TransferFunction& tf);

class TfTable {
public:
    // 16 bytes: one aligned load per sample. `a` is the opacity per unit distance in a
    // table from build(), and the opacity of one step in a table from for_step().
    struct alignas(16) Entry {
        float r, g, b, a;
    };
    static constexpr uint32_t kDefaultSize = 4096;  // 64 KiB of entries

    // n entries (1 to 2^24) over [lo, hi] (finite, lo <= hi); lo == hi gives a single entry.
    // kInvalidArgument for a TF that validate_transfer_function() rejects.
    static Result<TfTable> build(const TransferFunction& tf, double lo, double hi,
                                 uint32_t n = kDefaultSize);

    // The same table with opacity corrected for a step of `step_mm` > 0:
    // alpha = 1 - (1 - a)^(step_mm / opacity_unit_distance). Colours are unchanged.
    Result<TfTable> for_step(double step_mm) const;

    // Nearest entry. Branch-free apart from the clamp; NaN maps to entry 0.
    uint32_t index(float v) const {
        float t = (v - lo_) * scale_ + 0.5f;
        t = 0.0f < t ? t : 0.0f;  // also NaN -> 0
        t = t < last_ ? t : last_;
        return uint32_t(t);
    }
    const Entry& at(float v) const { return entries_[index(v)]; }

    // Linear interpolation between the two nearest entries (one more load than at()), as
    // (r, g, b, a) in one register.
    F4 at_linear4(float v) const {
        float t = (v - lo_) * scale_;
        t = 0.0f < t ? t : 0.0f;
        t = t < last_ ? t : last_;
        const uint32_t i = uint32_t(t);
        const float f = t - float(i);
        F4 e0, e1;
        std::memcpy(&e0, &entries_[i], sizeof e0);
        std::memcpy(&e1, &entries_[i + 1], sizeof e1);  // entries_ holds a copy of the last entry at n
        return e0 + f * (e1 - e0);
    }
    // What at_linear4() reads, for kernels that take several values at once.
    struct Linear {
        const Entry* entries;
        float lo, scale, last;
    };
    Linear linear() const { return {entries_.data(), lo_, scale_, last_}; }
    Entry at_linear(float v) const {
        const F4 e = at_linear4(v);
        return {e[0], e[1], e[2], e[3]};
    }

    // Whether the TF has opacity > 0 anywhere in [a, b]: never false when it has (see the
    // top of this file), and true as well for NaN bounds. O(1).
    bool visible(double a, double b) const {
        uint32_t i0, i1;
        if (!bin_range(a, b, i0, i1)) return true;
        return nonzero_prefix_[i1 + 1] != nonzero_prefix_[i0];
    }

    // An upper bound on the TF's opacity over [a, b], in the units of the entries (per unit
    // distance, or per step after for_step()): the exact maximum over the bins that cover
    // [a, b], widened by one. 1 for NaN bounds. O(1).
    float max_opacity(double a, double b) const {
        uint32_t i0, i1;
        if (!bin_range(a, b, i0, i1)) return 1.0f;
        const uint32_t k = uint32_t(std::bit_width(i1 - i0 + 1)) - 1;
        const float* level = sparse_max_.data() + size_t(k) * n_;
        const float m0 = level[i0], m1 = level[i1 + 1 - (uint32_t(1) << k)];
        return m0 > m1 ? m0 : m1;
    }

    uint32_t size() const { return n_; }
    double lo() const { return lo_d_; }
    double hi() const { return hi_d_; }
    double entry_spacing() const { return n_ > 1 ? (hi_d_ - lo_d_) / (n_ - 1) : 0.0; }
    double step_mm() const { return step_mm_; }  // 0 for a table from build()
    const Entry* entries() const { return entries_.data(); }
    double opacity_unit_distance() const { return unit_; }

private:
    // The widened, clamped index range of bins covering [a, b]; false for NaN bounds.
    bool bin_range(double a, double b, uint32_t& i0, uint32_t& i1) const {
        if (!(a <= b)) {
            if (!(a > b)) return false;  // NaN
            std::swap(a, b);
        }
        const double last = double(n_ - 1);
        double t0 = std::floor((a - lo_d_) * scale_d_ + 0.5) - 1.0;
        double t1 = std::floor((b - lo_d_) * scale_d_ + 0.5) + 1.0;
        t0 = t0 > 0.0 ? t0 : 0.0;
        t0 = t0 < last ? t0 : last;
        t1 = t1 > 0.0 ? t1 : 0.0;
        t1 = t1 < last ? t1 : last;
        i0 = uint32_t(t0);
        i1 = uint32_t(t1);
        return true;
    }

    std::vector<Entry> entries_;              // n + 1: the last entry repeated for at_linear()
    std::vector<uint32_t> nonzero_prefix_;    // n + 1: bins with max opacity > 0 among [0, i)
    std::vector<float> sparse_max_;           // levels k = 0..log2(n): max over bins [i, i + 2^k)
    float lo_ = 0, scale_ = 0, last_ = 0;     // for index(): scale = (n - 1) / (hi - lo)
    double lo_d_ = 0, hi_d_ = 0, scale_d_ = 0;
    uint32_t n_ = 0;
    double unit_ = 1, step_mm_ = 0;
};

}  // namespace wvol::render::detail
