#include "wvol/eval/stability_suite.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "wvol/eval/format.h"
#include "wvol/eval/peers.h"
#include "wvol/eval/stability.h"
#include "wvol/wvol.h"

namespace wvol::eval {
namespace {

using Row = StabilityRow;

std::string fmt(double v, const char* f = "%.3g") {
    return format_number(v, f);
}

double ratio_of(const Row& r) {
    return compression_ratio(double(r.raw_bytes), double(r.bytes));
}

Row row_of(const StabilityCase& c, const std::string& method, const std::string& setting) {
    Row r;
    r.case_name = c.name;
    r.method = method;
    r.setting = setting;
    r.raw_bytes = c.volume.data.size();
    return r;
}

Row measure(const StabilityCase& c, const std::string& method, const std::string& setting,
            const uint8_t* decoded, uint64_t bytes) {
    Row r = row_of(c, method, setting);
    r.ok = true;
    r.bytes = bytes;
    VolumeView dec = c.volume.view();
    dec.data = decoded;
    r.q = measure_quality(c.volume.view(), dec);
    return r;
}

Row refused(const StabilityCase& c, const std::string& method, const std::string& setting, const Status& s) {
    Row r = row_of(c, method, setting);
    r.refusal = s.message();
    return r;
}

Row run_wvol(const StabilityCase& c, double keep, bool lossless) {
    const std::string setting = lossless ? "lossless" : "keep=" + fmt(keep, "%g");
    EncodeOptions o;
    o.keep_percent = keep;
    o.lossless = lossless;
    o.threads = 1;
    auto e = encode(c.volume.view(), o);
    if (!e.ok()) return refused(c, "wvol", setting, e.status());
    auto cv = CompressedVolume::from_bytes(e->bytes.data(), e->bytes.size());
    if (!cv.ok()) return refused(c, "wvol", setting, cv.status());
    std::vector<uint8_t> out(c.volume.data.size());
    Status s = cv->decode(out.data(), out.size(), 1);
    if (!s.ok()) return refused(c, "wvol", setting, s);
    Row r = measure(c, "wvol", setting, out.data(), e->bytes.size());
    if (!validate(e->bytes.data(), e->bytes.size()).ok()) r.flags.push_back("min-max header wrong");
    // In a lossless file every block is exact; there the news is which are verbatim.
    const uint64_t special = lossless ? e->stats.stored_blocks : e->stats.exact_blocks;
    if (special)
        r.flags.push_back(std::to_string(special) + "/" + std::to_string(cv->info().blocks) +
                          (lossless ? " blocks stored verbatim" : " blocks coded exactly"));
    return r;
}

Row run_zfp(const StabilityCase& c, double relative_tolerance) {
    const Quality self = measure_quality(c.volume.view(), c.volume.view());
    const double range = self.original_max - self.original_min;
    // A tolerance relative to the range, so every case is asked for the same precision.
    double tol = relative_tolerance * (range > 0 && std::isfinite(range) ? range : 1.0);
    if (!(tol > 0) || !std::isfinite(tol)) tol = relative_tolerance;
    const std::string setting = "tol=range*" + fmt(relative_tolerance, "%g");
    auto z = zfp_accuracy(c.volume.view(), tol, 1, 1, /*allow_nonfinite=*/true);
    if (!z.ok()) return refused(c, "zfp", setting, z.status());
    Row r = measure(c, "zfp", setting, z->decoded.data(), z->bytes);
    // zfp's fixed-accuracy contract: max error <= tolerance. Say so when it is broken.
    if (r.q.max_abs_error > z->tolerance * (1 + 1e-9)) r.flags.push_back("max error above its tolerance");
    return r;
}

Row run_zstd(const StabilityCase& c, int level) {
    auto z = zstd_raw(c.volume.view(), level, 1);
    if (!z.ok()) return refused(c, "zstd", "level=" + std::to_string(level), z.status());
    return measure(c, "zstd", "level=" + std::to_string(level), z->decoded.data(), z->bytes);
}

// What a user must know about a row, beyond its numbers. `rows` are all rows, for
// comparing the row with the other methods on the same case.
void flag(Row& r, const std::vector<Row>& rows) {
    if (!r.ok) {
        r.flags.insert(r.flags.begin(), "refused: " + r.refusal);
        return;
    }
    const Quality& q = r.q;
    if (r.bytes > r.raw_bytes)
        r.flags.insert(r.flags.begin(), "expands x" + fmt(double(r.bytes) / double(r.raw_bytes), "%.3f"));
    if (q.nonfinite_kept < q.nonfinite_original)
        r.flags.push_back(std::to_string(q.nonfinite_original - q.nonfinite_kept) + " of " +
                          std::to_string(q.nonfinite_original) + " NaN/Inf turned into numbers");
    if (q.finite_became_nonfinite)
        r.flags.push_back(std::to_string(q.finite_became_nonfinite) + " finite voxels decoded as NaN/Inf");
    const double range = q.original_max - q.original_min;
    if (q.max_abs_error > range && range > 0) r.flags.push_back("overshoots: max error > value range");
    // Far worse than a sibling: another method reaches a tenth of this error (or none) in
    // no more bytes. This is where one method fails where another does not.
    const Row* better = nullptr;
    for (const Row& o : rows)
        if (o.ok && o.case_name == r.case_name && o.method != r.method && o.bytes <= r.bytes &&
            std::isfinite(o.q.rmse) && o.q.rmse * 10 < q.rmse && (!better || o.bytes < better->bytes))
            better = &o;
    if (better)
        r.flags.push_back(better->method + " " + better->setting + " has " +
                          (better->q.rmse == 0 ? std::string("no error")
                                               : fmt(q.rmse / better->q.rmse, "%.0f") + "x lower RMSE") +
                          " in " + fmt(100.0 * double(better->bytes) / double(r.bytes), "%.0f") +
                          "% of the bytes");
    if (r.method == "zstd" && q.max_abs_error != 0) r.flags.push_back("LOSSLESS CODEC NOT EXACT");
    if (r.setting == "lossless" && q.max_abs_error != 0) r.flags.push_back("LOSSLESS NOT EXACT");
}

std::string flags_text(const Row& r) {
    std::string s;
    for (const std::string& f : r.flags) s += (s.empty() ? "" : "; ") + f;
    return s;
}

}  // namespace

std::vector<StabilityRow> run_stability_suite() {
    std::vector<Row> rows;
    for (const std::string& name : stability_case_names()) {
        const StabilityCase c = make_stability_case(name);
        for (double keep : {1.0, 5.0, 20.0, 100.0}) rows.push_back(run_wvol(c, keep, false));
        rows.push_back(run_wvol(c, 0, true));
        if (zfp_available())
            for (double rel : {1e-2, 1e-4}) rows.push_back(run_zfp(c, rel));
        rows.push_back(run_zstd(c, 3));
    }
    const std::vector<Row> measured = rows;
    for (Row& r : rows) flag(r, measured);
    return rows;
}

std::string stability_markdown(const std::vector<StabilityRow>& rows) {
    std::ostringstream o;
    o << "| case | method | setting | ratio | PSNR dB | max error | what a user must know |\n"
      << "|---|---|---|---:|---:|---:|---|\n";
    for (const Row& r : rows) {
        o << "| " << r.case_name << " | " << r.method << " | " << r.setting << " | ";
        if (r.ok)
            o << fmt(ratio_of(r), "%.2f") << " | " << fmt(r.q.psnr_db, "%.1f") << " | "
              << fmt(r.q.max_abs_error) << " | ";
        else
            o << "- | - | - | ";
        o << flags_text(r) << " |\n";
    }
    return o.str();
}

std::string stability_csv(const std::vector<StabilityRow>& rows) {
    std::ostringstream o;
    o << "case,method,setting,ok,raw_bytes,bytes,ratio,rmse,psnr_db,snr_db,max_abs_error,nonfinite_original,"
         "nonfinite_kept,flags\n";
    for (const Row& r : rows) {
        std::string f = flags_text(r);
        std::replace(f.begin(), f.end(), ',', ' ');
        std::replace(f.begin(), f.end(), '"', '\'');
        o << r.case_name << "," << r.method << "," << r.setting << "," << (r.ok ? 1 : 0) << "," << r.raw_bytes
          << "," << r.bytes << "," << (r.ok ? fmt(ratio_of(r), "%.6g") : "") << ","
          << (r.ok ? fmt(r.q.rmse, "%.6g") : "") << "," << (r.ok ? fmt(r.q.psnr_db, "%.6g") : "") << ","
          << (r.ok ? fmt(r.q.snr_db, "%.6g") : "") << "," << (r.ok ? fmt(r.q.max_abs_error, "%.6g") : "")
          << "," << r.q.nonfinite_original << "," << r.q.nonfinite_kept << ",\"" << f << "\"\n";
    }
    return o.str();
}

nlohmann::json stability_json(const std::vector<StabilityRow>& rows) {
    nlohmann::json j = nlohmann::json::array();
    for (const Row& r : rows) {
        nlohmann::json e;
        e["case"] = r.case_name;
        e["method"] = r.method;
        e["setting"] = r.setting;
        e["ok"] = r.ok;
        e["raw_bytes"] = r.raw_bytes;
        if (r.ok) {
            e["bytes"] = r.bytes;
            e["ratio"] = json_number(ratio_of(r));
            e["rmse"] = json_number(r.q.rmse);
            e["psnr_db"] = json_number(r.q.psnr_db);
            e["snr_db"] = json_number(r.q.snr_db);
            e["max_abs_error"] = json_number(r.q.max_abs_error);
            e["nonfinite_original"] = r.q.nonfinite_original;
            e["nonfinite_kept"] = r.q.nonfinite_kept;
        } else {
            e["refusal"] = r.refusal;
        }
        e["flags"] = r.flags;
        j.push_back(e);
    }
    return j;
}

}  // namespace wvol::eval
