// The sweep's zfp rows: the tolerance sweep, zfp matched to each wvol keep's RMSE, and
// the interpolated cross-check.
#include <algorithm>
#include <cmath>
#include <limits>

#include "sweep_internal.h"
#include "wvol/eval/peers.h"

namespace wvol::eval::detail {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kClose = 0.005;  // a match: RMSE within 0.5% of the target

}  // namespace

// zfp at tolerance 2^k (scale 1), measured once and cached: the search and the tolerance
// rows share these points.
Result<Point> Sweep::zfp_pow2(int k) {
    auto it = pow2_.find(k);
    if (it != pow2_.end()) return it->second;
    auto r = zfp_accuracy(view_, std::ldexp(1.0, k), 1, 1);
    if (!r.ok()) return r.status();
    Point p{r->bytes, quality_of(r->decoded)};
    pow2_[k] = p;
    return p;
}

Result<double> Sweep::zfp_rmse_at(int k, Match& m) {
    if (!pow2_.count(k)) ++m.trials;
    auto p = zfp_pow2(k);
    if (!p.ok()) return p.status();
    return p->q.rmse;
}

// Finds k with rmse(2^(k-1)) < target <= rmse(2^k); m.found stays false when zfp's error
// never reaches the target within 48 steps of its first guess.
Status Sweep::bracket(Match& m) {
    constexpr int kMaxWalk = 48;
    const double target = m.target;
    int k = std::ilogb(target) + 1;
    auto r = zfp_rmse_at(k, m);
    if (!r.ok()) return r.status();
    int steps = 0;
    if (*r < target) {
        while (*r < target && steps++ < kMaxWalk) {
            r = zfp_rmse_at(++k, m);
            if (!r.ok()) return r.status();
        }
        if (*r < target) return Status::Ok();  // zfp's error never grows this large
    } else {
        while (steps++ < kMaxWalk) {
            auto below = zfp_rmse_at(k - 1, m);
            if (!below.ok()) return below.status();
            if (*below < target) break;
            --k;
        }
        if (steps > kMaxWalk) return Status::Ok();  // zfp's error never falls this low
    }
    m.found = true;
    m.k = k;
    m.hi = pow2_[k];
    m.lo = pow2_[k - 1];
    return Status::Ok();
}

// A scale s in [1, 2) whose RMSE (effective tolerance 2^k / s) is within kClose of the
// target: regula falsi in log-log (RMSE is close to proportional to the tolerance), each
// step kept inside the middle 80% of the bracket so that it always shrinks.
Status Sweep::refine(Match& m) {
    constexpr int kMaxTrials = 30;
    const double target = m.target;
    double s_lo = 1, r_lo = m.hi.q.rmse, s_hi = 2, r_hi = m.lo.q.rmse;
    double best_gap = kInf;
    for (int it = 0; it < kMaxTrials; ++it) {
        double t = std::log(target / r_lo) / std::log(r_hi / r_lo);
        if (!std::isfinite(t)) t = 0.5;
        t = std::clamp(t, 0.1, 0.9);
        const double s = s_lo * std::pow(s_hi / s_lo, t);
        auto z = zfp_accuracy(view_, std::ldexp(1.0, m.k), s, 1);
        if (!z.ok()) return z.status();
        ++m.trials;
        const Quality q = quality_of(z->decoded);
        const double gap = std::fabs(q.rmse / target - 1);
        if (gap < best_gap) {
            best_gap = gap;
            m.scale = s;
            m.tolerance = z->tolerance;
            m.point = {z->bytes, q};
        }
        if (gap <= kClose) {
            m.converged = true;
            break;
        }
        if (q.rmse >= target) {
            s_lo = s;
            r_lo = q.rmse;
        } else {
            s_hi = s;
            r_hi = q.rmse;
        }
        if (s_hi / s_lo < 1 + 1e-9) break;
    }
    return Status::Ok();
}

Result<Match> Sweep::match_rmse(double keep, double target) {
    Match m;
    m.keep = keep;
    m.target = target;
    WVOL_RETURN_IF_ERROR(bracket(m));
    if (!m.found) return m;
    auto close = [&](double x) { return std::fabs(x / target - 1) <= kClose; };
    if (close(m.hi.q.rmse) || close(m.lo.q.rmse)) {
        const bool use_hi = std::fabs(m.hi.q.rmse / target - 1) <= std::fabs(m.lo.q.rmse / target - 1);
        m.k = use_hi ? m.k : m.k - 1;
        m.point = use_hi ? m.hi : m.lo;
        m.tolerance = std::ldexp(1.0, m.k);
        m.converged = true;
        return m;
    }
    WVOL_RETURN_IF_ERROR(refine(m));
    return m;
}

// Timings of zfp at (tolerance, scale): 1-thread compression and decompression, and
// OpenMP compression when zfp has it. Decompression is serial in zfp's CPU backend.
Result<Samples> Sweep::time_zfp(double tolerance, double scale, uint64_t* bytes_all) {
    Samples t;
    for (int r = 0; r < options_.repeat; ++r) {
        auto one = zfp_accuracy(view_, tolerance, scale, 1);
        if (!one.ok()) return one.status();
        t.enc1.push_back(one->encode_s);
        t.dec1.push_back(one->decode_s);
        if (zfp_omp_) {
            auto all = zfp_accuracy(view_, tolerance, scale, options_.threads_all);
            if (!all.ok()) return all.status();
            t.encall.push_back(all->encode_s);
            *bytes_all = all->bytes;
        }
    }
    return t;
}

// 1. Match each wvol RMSE (this measures the bracketing power-of-two points too). False
//    (after a note) when zfp fails.
bool Sweep::match_all(std::vector<Match>& matches) {
    for (double keep : options_.keeps) {
        const double target = wvol_by_keep_[keep].q.rmse;
        const std::string setting = keep_setting(keep);
        if (!(target > 0) || !std::isfinite(target)) {
            note("wvol " + setting + " has RMSE " + format_number(target, "%.4g") + ": no zfp match");
            continue;
        }
        auto m = match_rmse(keep, target);
        if (!m.ok()) {
            note("zfp: " + m.status().message() + "; no zfp rows");
            return false;
        }
        if (!m->found) {
            note("zfp cannot reach RMSE " + format_number(target, "%.4g") + " of wvol " + setting +
                 " at any tolerance: no match");
            continue;
        }
        if (!m->converged)
            note(strf("zfp match for keep=%s stopped %.2f%% from the target RMSE after %d trials",
                      format_number(keep).c_str(), 100 * std::fabs(m->point.q.rmse / target - 1), m->trials));
        log(strf("zfp_matched keep=%s: tolerance %s (2^%d / %.6f), RMSE %s vs wvol %s, %d trials",
                 format_number(keep).c_str(), format_number(m->tolerance, "%.4g").c_str(), m->k, m->scale,
                 format_number(m->point.q.rmse, "%.4g").c_str(), format_number(target, "%.4g").c_str(),
                 m->trials));
        matches.push_back(*m);
    }
    return true;
}

// 2. The tolerance sweep: powers of two from one below the lowest bracket to one above
//    the highest, unless given.
bool Sweep::add_tolerance_rows(const std::vector<Match>& matches) {
    std::vector<double> tolerances = options_.tolerances;
    if (tolerances.empty()) {
        int lo = -2, hi = 6;
        if (!matches.empty()) {
            lo = hi = matches[0].k;
            for (const auto& m : matches) {
                lo = std::min(lo, m.k - 1);
                hi = std::max(hi, m.k);
            }
            --lo;
            ++hi;
        }
        for (int k = lo; k <= hi; ++k) tolerances.push_back(std::ldexp(1.0, k));
    }
    std::sort(tolerances.begin(), tolerances.end());
    for (double tol : tolerances) {
        int e = 0;
        std::frexp(tol, &e);
        auto p = zfp_pow2(e - 1);  // zfp's own rounding of the tolerance
        uint64_t bytes_all = 0;
        auto t = p.ok() ? time_zfp(tol, 1, &bytes_all) : Result<Samples>(p.status());
        if (!t.ok()) {
            note("zfp: " + t.status().message() + "; no zfp rows");
            return false;
        }
        SweepRow row = make_row("zfp", "tol=" + format_number(tol), p->bytes, p->q, *t);
        row.tolerance = zfp_effective_tolerance(tol);
        if (zfp_omp_ && bytes_all != p->bytes) row.extra["bytes_all_threads"] = bytes_all;
        announce(row);
        rows_.push_back(std::move(row));
    }
    return true;
}

// Size log-log interpolated at the target RMSE between 2^(k-1) and 2^k.
SweepRow Sweep::interpolated_row(const Match& m) const {
    const double lr0 = std::log(m.lo.q.rmse), lr1 = std::log(m.hi.q.rmse);
    const double lb0 = std::log(double(m.lo.bytes)), lb1 = std::log(double(m.hi.bytes));
    double f = lr1 > lr0 ? (std::log(m.target) - lr0) / (lr1 - lr0) : 1;
    if (!std::isfinite(f)) f = 1;
    const double bytes = std::exp(lb0 + f * (lb1 - lb0));
    SweepRow ir;
    ir.method = "zfp_interp";
    ir.setting = keep_setting(m.keep);
    ir.bytes = uint64_t(std::llround(bytes));
    ir.ratio = compression_ratio(double(vol_.data.size()), bytes);
    ir.bits_per_voxel = bits_per_voxel(bytes, vol_.dims.count());
    ir.rmse = m.target;
    const Quality& wq = wvol_by_keep_.at(m.keep).q;
    ir.psnr_db = psnr_db(wq.original_max - wq.original_min, m.target * m.target);
    ir.snr_db = snr_db(wq.original_variance, m.target * m.target);
    ir.extra["bracket"] = {
        {{"tolerance", std::ldexp(1.0, m.k - 1)}, {"bytes", m.lo.bytes}, {"rmse", m.lo.q.rmse}},
        {{"tolerance", std::ldexp(1.0, m.k)}, {"bytes", m.hi.bytes}, {"rmse", m.hi.q.rmse}}};
    return ir;
}

// 3. The matched points, measured, then the interpolated cross-check of each.
bool Sweep::add_matched_rows(const std::vector<Match>& matches) {
    std::vector<SweepRow> interp;
    for (const Match& m : matches) {
        uint64_t bytes_all = 0;
        auto t = time_zfp(std::ldexp(1.0, m.k), m.scale, &bytes_all);
        if (!t.ok()) {
            note("zfp: " + t.status().message() + "; no zfp_matched rows");
            return false;
        }
        SweepRow row = make_row("zfp_matched", keep_setting(m.keep), m.point.bytes, m.point.q, *t);
        row.tolerance = m.tolerance;
        row.extra["target_rmse"] = m.target;
        row.extra["rmse_gap_percent"] = 100 * (m.point.q.rmse / m.target - 1);
        row.extra["exponent"] = m.k;
        row.extra["scale"] = m.scale;
        row.extra["trials"] = m.trials;
        row.extra["converged"] = m.converged;
        if (zfp_omp_ && bytes_all != m.point.bytes) row.extra["bytes_all_threads"] = bytes_all;
        announce(row);
        rows_.push_back(std::move(row));
        interp.push_back(interpolated_row(m));
    }
    for (auto& r : interp) rows_.push_back(std::move(r));
    return true;
}

void Sweep::run_zfp() {
    if (!zfp_available()) {
        note(
            "zfp is not built in (install libzfp-dev with `scripts/install-deps.sh bench` and "
            "reconfigure); "
            "no zfp rows");
        return;
    }
    zfp_omp_ = zfp_parallel_compression();
    if (!zfp_omp_) note("zfp has no OpenMP execution here: encode_mbps_all of zfp is empty");
    note("zfp decompression is serial in zfp's CPU backend: decode_mbps_all of zfp is empty");
    std::vector<Match> matches;
    if (match_all(matches) && add_tolerance_rows(matches)) add_matched_rows(matches);
}

}  // namespace wvol::eval::detail
