// Encoder: the lossy path (encoder.h, encode_lossy): the passes of lossy_passes.h run once
// at the caller's keep, or searched over the keep to meet a target: an RMSE or PSNR, a file
// size, or the smallest file under a guaranteed maximum error. Every run applies the same
// cell limits, so a target's search runs among files that meet them.
#include <algorithm>
#include <cmath>
#include <limits>

#include "check.h"
#include "encoder.h"
#include "lossy_passes.h"
#include "scene_encode.h"

namespace wvol::detail {
namespace {

// A target quantizes kept details at 1.5 times the threshold: at equal RMSE that is 4-5%
// smaller on CT than 1.0 (vhm_head and cthead, keeps 3 and 7; bench/RESULTS.md), and a
// target, unlike a keep, fixes the error rather than the count.
constexpr double kTargetStepRatio = 1.5;

double rmse_of(const std::vector<BlockOut>& blocks, uint64_t voxels) {
    double sse = 0;
    for (const BlockOut& b : blocks) sse += b.sum_sq_err;
    return std::sqrt(sse / double(voxels));
}

// One run of passes 2 to 4 at a keep; what a search varies.
template <class T>
struct Runner {
    const T* src;
    Plan& plan;
    Transformed& t;
    std::vector<uint8_t>& hidden;
    const CellLimits& limits;
    const EncodeOptions& opt;
    EncodeStats& stats;
    double step_ratio = kTargetStepRatio;

    std::vector<BlockOut> run(double keep, double progress, uint32_t sample_every = 1) {
        return code_blocks(src, plan, t, hidden, false, keep, step_ratio * opt.step_ratio, limits, opt, stats,
                           progress, progress, sample_every);
    }
    // The blocks of `keep` as the plan's: the plan's steps are those of the latest run.
    std::vector<BlockOut> settle(double keep, double latest, std::vector<BlockOut> best) {
        if (keep != latest) best = run(keep, 0.9);
        plan.keep = float(keep);
        stats.keep_percent = keep;
        return best;
    }
};

// The next keep of a secant search on log(figure) against log(keep), through the two
// latest tries (or with the power law `exponent` from the first); clamped to (0, 100].
struct Secant {
    double exponent;
    std::vector<std::pair<double, double>> tries;  // (keep, figure)

    double next(double target) const {
        const auto [k, f] = tries.back();
        double slope = exponent;
        if (tries.size() > 1) {
            const auto [k0, f0] = tries[tries.size() - 2];
            const double s = (std::log(f) - std::log(f0)) / (std::log(k) - std::log(k0));
            if (std::isfinite(s) && std::fabs(s) > 0.05 && (s > 0) == (exponent > 0)) slope = s;
        }
        const double n = k * std::exp((std::log(target) - std::log(f)) / slope);
        return std::isfinite(n) ? std::clamp(n, 1e-4, 100.0) : 100.0;
    }
};

// The keep whose RMSE is the target; `tolerance` is in log RMSE (1% for an RMSE target,
// 0.05 dB for a PSNR one), `voxels` the count the RMSE divides by (the finite ones). The
// RMSE of the weighted Haar follows a power of the keep closely (about keep^-0.8 on CT),
// so 2 to 4 runs usually do. Returns the closest run at or below the target within the
// tolerance, else the closest run.
template <class T>
std::vector<BlockOut> code_to_rmse(Runner<T>& r, double target, double tolerance, uint64_t voxels) {
    Secant secant{-0.8, {}};
    std::vector<BlockOut> best;
    double best_keep = 0, best_score = INFINITY, keep = 7.0, ran = 0;
    for (int step = 0; step < 8; ++step) {
        std::vector<BlockOut> out = r.run(keep, 0.5 + 0.05 * step);
        ran = keep;
        const double rmse = rmse_of(out, voxels);
        const double off = rmse > 0 ? std::fabs(std::log(rmse / target)) : INFINITY;
        const bool within = off <= tolerance && rmse <= target;
        const double score = within ? off : 1 + off;
        if (best.empty() || score < best_score) {
            best_score = score;
            best_keep = keep;
            best = std::move(out);
        }
        if (within && (off <= 0.3 * tolerance || step >= 2)) break;
        if (rmse == 0) break;  // exact already: no keep does better
        secant.tries.emplace_back(keep, rmse);
        const double next = secant.next(target);
        if (next == keep) break;
        keep = next;
    }
    return r.settle(best_keep, ran, std::move(best));
}

// The largest keep whose file is at most `target` bytes, within 1% of it where the keep's
// granularity allows (file size goes about as keep^0.85 on CT). Sizes are the entropy
// stage's own (estimate_file_bytes), which the file written can only undercut.
template <class T>
Result<std::vector<BlockOut>> code_to_size(Runner<T>& r, uint64_t target) {
    Secant secant{0.85, {}};
    std::vector<BlockOut> best;
    double best_keep = -1, best_bytes = 0, keep = 7.0, ran = 0;
    uint64_t smallest = UINT64_MAX;
    for (int step = 0; step < 10; ++step) {
        std::vector<BlockOut> out = r.run(keep, 0.5 + 0.04 * step);
        ran = keep;
        auto bytes = estimate_file_bytes(r.plan, r.opt, out);
        if (!bytes.ok()) return bytes.status();
        const double b = double(*bytes);
        smallest = std::min(smallest, *bytes);
        if (*bytes <= target && b > best_bytes) {
            best_bytes = b;
            best_keep = keep;
            best = std::move(out);
        }
        if (best_bytes >= 0.99 * double(target)) break;
        if (*bytes <= target && keep >= 100) break;  // everything kept, and it fits
        secant.tries.emplace_back(keep, b);
        // Aim a little under the target, so that the next try tends to fit.
        double next = secant.next(0.995 * double(target));
        if (*bytes > target && keep <= 1e-4) break;  // averages alone do not fit
        if (next == keep) next = *bytes > target ? keep * 0.5 : std::min(100.0, keep * 1.5);
        keep = next;
    }
    if (best_keep < 0)
        return Status(ErrorCode::kInvalidArgument, message("a size of ", target, " bytes is below the smallest file (",
                                                           smallest, " bytes at the smallest keep tried)"));
    return r.settle(best_keep, ran, std::move(best));
}

// The keep giving the smallest file under the limits' error bound: each run fixes the
// cells over the bound, so a low keep pays in fixed cells and exact blocks, a high one in
// details; the size is about unimodal in log keep. Five keeps spread over 0.3..60, then a
// golden-section search between the best one's neighbours, every run on every 4th chunk
// only (sizes compared within about 1% of the whole on CT, at a third of the time); then
// the keep found, on every block.
constexpr uint32_t kBoundSampling = 4;

template <class T>
Result<std::vector<BlockOut>> code_to_bound(Runner<T>& r) {
    double best_keep = 0, best_bytes = INFINITY;
    int runs = 0;
    auto size_at = [&](double log_keep) -> Result<double> {
        const double keep = std::exp(log_keep);
        const std::vector<BlockOut> out = r.run(keep, 0.5 + 0.03 * runs++, kBoundSampling);
        auto bytes = estimate_file_bytes(r.plan, r.opt, out, kBoundSampling);
        if (!bytes.ok()) return bytes.status();
        if (double(*bytes) < best_bytes) {
            best_bytes = double(*bytes);
            best_keep = keep;
        }
        return double(*bytes);
    };
    const double grid[5] = {std::log(0.3), std::log(1.2), std::log(4.0), std::log(15.0), std::log(60.0)};
    double sizes[5];
    int at = 0;
    for (int i = 0; i < 5; ++i) {
        auto s = size_at(grid[i]);
        if (!s.ok()) return s.status();
        sizes[i] = *s;
        if (sizes[i] < sizes[at]) at = i;
    }
    double a = grid[std::max(at - 1, 0)], b = grid[std::min(at + 1, 4)];
    const double g = (std::sqrt(5.0) - 1) / 2;
    double x1 = b - g * (b - a), x2 = a + g * (b - a);
    auto f1 = size_at(x1);
    auto f2 = size_at(x2);
    for (int i = 0; i < 3 && f1.ok() && f2.ok(); ++i) {
        if (*f1 < *f2) {
            b = x2, x2 = x1, f2 = f1, x1 = b - g * (b - a), f1 = size_at(x1);
        } else {
            a = x1, x1 = x2, f1 = f2, x2 = a + g * (b - a), f2 = size_at(x2);
        }
    }
    if (!f1.ok()) return f1.status();
    if (!f2.ok()) return f2.status();
    return r.settle(best_keep, -1, {});  // (the runs were sampled: code every block)
}

}  // namespace

// The output range keeps every decoded voxel inside the input's: ringing at an edge into
// -1024 HU air, or into padding, goes no lower.
CellLimits cell_limits(const EncodeOptions& opt, const ErrorStats& range, uint64_t finite, Plan& plan) {
    CellLimits lim;
    plan.max_error = opt.max_error;
    plan.clamp = finite > 0 && (opt.entropy == EntropyStage::kModel || opt.max_error > 0);
    if (plan.clamp) {
        plan.clamp_min = lim.lo = float(range.original_min);
        plan.clamp_max = lim.hi = float(range.original_max);
    }
    if (opt.max_error > 0) lim.max_error = opt.max_error;
    return lim;
}

template <class T>
Result<std::vector<BlockOut>> encode_lossy(const T* src, Plan& plan, const EncodeOptions& opt, uint64_t finite,
                                           EncodeStats& stats) {
    const BlockGrid& grid = plan.grid;
    std::vector<uint8_t> hidden;  // per block, with a scene
    if (!opt.scene.visible.empty()) hidden = scene_hidden(src, grid, opt.scene.visible, opt.threads);
    const bool spend = !hidden.empty() && opt.spend_on_visible;
    Transformed t = transform_blocks(src, grid, hidden, spend, opt.threads);
    const ErrorStats& range = stats.error;
    const CellLimits limits = cell_limits(opt, range, finite, plan);
    if (opt.progress) opt.progress(0.3);
    Runner<T> r{src, plan, t, hidden, limits, opt, stats};
    if (opt.target_rmse > 0 || opt.target_psnr_db > 0) {
        double target = opt.target_rmse, tolerance = std::log(1.01);
        if (opt.target_psnr_db > 0) {
            target = (range.original_max - range.original_min) / std::pow(10.0, opt.target_psnr_db / 20);
            tolerance = 0.05 / 20 * std::log(10.0);
        }
        // A constant (or all non-finite) input, or a PSNR past binary64: any keep meets it.
        if (finite > 0 && target > 0 && std::isfinite(target)) return code_to_rmse(r, target, tolerance, finite);
        r.step_ratio = 1.0;
        return r.settle(100.0, -1, {});
    }
    if (opt.target_bytes > 0) return code_to_size(r, opt.target_bytes);
    if (opt.max_error > 0 && opt.keep_percent == 0) return code_to_bound(r);
    if (opt.progress) opt.progress(0.5);
    stats.keep_percent = opt.keep_percent;
    return code_blocks(src, plan, t, hidden, spend, opt.keep_percent, opt.step_ratio, limits, opt, stats, 0.5,
                       0.9);
}

template Result<std::vector<BlockOut>> encode_lossy(const uint8_t*, Plan&, const EncodeOptions&, uint64_t,
                                                    EncodeStats&);
template Result<std::vector<BlockOut>> encode_lossy(const int16_t*, Plan&, const EncodeOptions&, uint64_t,
                                                    EncodeStats&);
template Result<std::vector<BlockOut>> encode_lossy(const uint16_t*, Plan&, const EncodeOptions&, uint64_t,
                                                    EncodeStats&);
template Result<std::vector<BlockOut>> encode_lossy(const float*, Plan&, const EncodeOptions&, uint64_t,
                                                    EncodeStats&);

}  // namespace wvol::detail
