#include "tf_table.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#include "tf_util.h"

namespace wvol::render::detail {

Result<TfTable> TfTable::build(const TransferFunction& tf, double lo, double hi, uint32_t n) {
    WVOL_RETURN_IF_ERROR(validate_transfer_function(tf));
    if (!std::isfinite(lo) || !std::isfinite(hi) || lo > hi) {
        return invalid("transfer function table: the value range [" + num(lo) + ", " + num(hi) +
                       "] is not valid");
    }
    if (n < 1 || n > (uint32_t(1) << 24)) {
        return invalid("transfer function table: " + std::to_string(n) + " entries (1 to 2^24 allowed)");
    }
    double scale = n > 1 && hi > lo ? double(n - 1) / (hi - lo) : 0.0;
    if (!std::isfinite(scale) || scale > double(std::numeric_limits<float>::max())) scale = 0;
    if (scale == 0) n = 1;

    TfTable t;
    t.n_ = n;
    t.lo_d_ = lo;
    t.hi_d_ = hi;
    t.scale_d_ = scale;
    t.lo_ = float(lo);
    t.scale_ = float(scale);
    t.last_ = float(n - 1);
    t.unit_ = tf.opacity_unit_distance;

    const double h = n > 1 ? (hi - lo) / double(n - 1) : 0.0;
    std::vector<float> bin_max(n);
    t.entries_.resize(size_t(n) + 1);
    t.nonzero_prefix_.assign(size_t(n) + 1, 0);
    for (uint32_t i = 0; i < n; ++i) {
        const double x = i + 1 == n ? hi : lo + i * h;
        double rgb[3];
        tf_color(tf, x, rgb);
        // The points' colours are sRGB-encoded (as ParaView's, Slicer's and VTK's presets
        // are); light adds up in linear values, so the table holds those.
        t.entries_[i] = {float(srgb_to_linear(rgb[0])), float(srgb_to_linear(rgb[1])),
                         float(srgb_to_linear(rgb[2])), float(tf_opacity(tf, x))};
        // The end bins stop at lo and hi: the table spans the data's range, lookups clamp
        // to the end entries, so opacity beyond it can never be sampled.
        const double b0 = i == 0 ? lo : x - 0.5 * h;
        const double b1 = i + 1 == n ? hi : x + 0.5 * h;
        const double m = tf_max_opacity(tf, b0, b1);
        // Rounding to float must not turn a tiny opacity into 0.
        bin_max[i] = m > 0 ? std::max(float(m), std::numeric_limits<float>::denorm_min()) : 0.0f;
        t.nonzero_prefix_[i + 1] = t.nonzero_prefix_[i] + (m > 0 ? 1 : 0);
    }
    t.entries_[n] = t.entries_[n - 1];

    const uint32_t levels = uint32_t(std::bit_width(n));
    t.sparse_max_.assign(size_t(levels) * n, 0.0f);
    std::copy(bin_max.begin(), bin_max.end(), t.sparse_max_.begin());
    for (uint32_t k = 1; k < levels; ++k) {
        const float* prev = t.sparse_max_.data() + size_t(k - 1) * n;
        float* cur = t.sparse_max_.data() + size_t(k) * n;
        const uint32_t half = uint32_t(1) << (k - 1);
        for (uint32_t i = 0; i + 2 * half <= n; ++i) cur[i] = std::max(prev[i], prev[i + half]);
    }
    return t;
}

Result<TfTable> TfTable::for_step(double step_mm) const {
    if (!std::isfinite(step_mm) || step_mm <= 0) {
        return invalid("transfer function table: step " + num(step_mm) + " mm is not positive");
    }
    if (step_mm_ != 0) return invalid("transfer function table: opacity is already corrected for a step");
    TfTable t = *this;
    t.step_mm_ = step_mm;
    const double e = step_mm / unit_;
    auto correct = [e](float a) { return float(1.0 - std::pow(1.0 - double(a), e)); };
    for (Entry& en : t.entries_) en.a = correct(en.a);
    for (float& m : t.sparse_max_) {
        if (m > 0) m = std::max(correct(m), std::numeric_limits<float>::denorm_min());
    }
    return t;
}

}  // namespace wvol::render::detail
