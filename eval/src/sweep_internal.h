// The sweep's state while it runs: rows so far, the wvol points zfp is matched to, and
// zfp's power-of-two points, measured once and shared by the search and the tolerance rows.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "wvol/eval/format.h"
#include "wvol/eval/quality.h"
#include "wvol/eval/sweep.h"

namespace wvol::eval::detail {

struct Samples {
    std::vector<double> enc1, encall, dec1, decall;  // seconds at 1 thread and at all
};

// A measured point: compressed size and quality.
struct Point {
    uint64_t bytes = 0;
    Quality q;
};

// zfp at one wvol keep's RMSE.
struct Match {
    double keep = 0, target = 0;
    bool found = false, converged = false;
    int k = 0, trials = 0;
    double scale = 1, tolerance = 0;
    Point point;
    // Bracketing power-of-two points: 2^(k-1) (RMSE below the target) and 2^k.
    Point lo, hi;
};

class Sweep {
public:
    Sweep(const io::Volume& v, const SweepOptions& options);

    void log(const std::string& line) const;
    void note(const std::string& line);

    // keep 0: lossless. `entropy` kZstd gives the "wvol_zstd" rows: the zstd stage, what
    // 2.x files hold and the codec was before the modelled stage.
    Status run_wvol(double keep, EntropyStage entropy = EntropyStage::kModel);
    void run_zfp();
    void run_zstd(int level);
    SweepResult finish() &&;

private:
    SweepRow make_row(std::string method, std::string setting, uint64_t bytes, const Quality& q,
                      const Samples& t) const;
    void announce(const SweepRow& r) const;
    Quality quality_of(const std::vector<uint8_t>& decoded) const;
    Status wvol_once(double keep, EntropyStage entropy, int threads, double& enc_s, double& dec_s,
                     std::vector<uint8_t>& decoded, uint64_t& bytes) const;

    // zfp (sweep_zfp.cpp)
    Result<Point> zfp_pow2(int k);
    Result<double> zfp_rmse_at(int k, Match& m);
    Status bracket(Match& m);
    Status refine(Match& m);
    Result<Match> match_rmse(double keep, double target);
    Result<Samples> time_zfp(double tolerance, double scale, uint64_t* bytes_all);
    bool match_all(std::vector<Match>& matches);
    bool add_tolerance_rows(const std::vector<Match>& matches);
    bool add_matched_rows(const std::vector<Match>& matches);
    SweepRow interpolated_row(const Match& m) const;

    const io::Volume& vol_;
    VolumeView view_;
    SweepOptions options_;
    double mb_;
    bool zfp_omp_ = false;
    std::vector<SweepRow> rows_;
    std::vector<std::string> notes_;
    std::map<double, Point> wvol_by_keep_;
    std::map<int, Point> pow2_;
};

inline std::string keep_setting(double keep) {
    return "keep=" + format_number(keep);
}

}  // namespace wvol::eval::detail
