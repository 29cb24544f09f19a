// The sweep's results written out: CSV, JSON, the printed tables, the charts.
#include <cstdio>

#include "charts_gp.h"  // generated at build time from bench/charts.gp
#include "sweep_internal.h"
#include "wvol/eval/files.h"
#include "wvol/eval/format.h"
#include "wvol/eval/gnuplot.h"
#include "wvol/eval/peers.h"
#include "wvol/volume_io.h"

namespace wvol::eval {
namespace {

constexpr const char* kCsvHeader =
    "dataset,method,setting,tolerance,bytes,ratio,bits_per_voxel,rmse,psnr_db,snr_db,max_abs_error,"
    "encode_mbps_1t,encode_mbps_all,decode_mbps_1t,decode_mbps_all";

std::string csv_number(const std::optional<double>& v) {
    return v ? figure(*v, "%.9g") : std::string();
}

nlohmann::json json_opt(const std::optional<double>& v) {
    return v ? json_number(*v) : nlohmann::json(nullptr);
}

// Every row with every figure.
std::string rows_table(const SweepResult& res) {
    const int threads_all = res.options.threads_all;
    std::string o = strf(
        "| method | setting | tolerance | bytes | ratio | bits/voxel | RMSE | PSNR dB | SNR dB | max err "
        "| enc 1T | enc %dT | dec 1T | dec %dT |\n",
        threads_all, threads_all);
    o += "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    auto opt = [](const std::optional<double>& v, const char* fmt) {
        return v ? figure(*v, fmt) : std::string();
    };
    for (const SweepRow& r : res.rows)
        o += strf("| %s | %s | %s | %llu | %.3f | %.4f | %s | %s | %s | %s | %s | %s | %s | %s |\n",
                  r.method.c_str(), r.setting.c_str(), opt(r.tolerance, "%.6g").c_str(),
                  (unsigned long long)r.bytes, r.ratio, r.bits_per_voxel, figure(r.rmse).c_str(),
                  figure(r.psnr_db, "%.2f").c_str(), figure(r.snr_db, "%.2f").c_str(),
                  opt(r.max_abs_error, "%.4g").c_str(), opt(r.encode_mbps_1t, "%.0f").c_str(),
                  opt(r.encode_mbps_all, "%.0f").c_str(), opt(r.decode_mbps_1t, "%.0f").c_str(),
                  opt(r.decode_mbps_all, "%.0f").c_str());
    return o;
}

// zfp beside wvol at wvol's RMSE, per keep.
std::string matched_table(const SweepResult& res) {
    std::string o =
        "\nzfp at wvol's RMSE: zfp_matched is measured (tolerance 2^k / s, RMSE within 0.5%), "
        "zfp_interp is log-log interpolated between the bracketing powers of two\n\n"
        "| keep % | wvol bytes | wvol RMSE | zfp_matched bytes | zfp RMSE | zfp tolerance | zfp/wvol | "
        "zfp_interp bytes | interp/matched |\n"
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for (double keep : res.options.keeps) {
        const std::string setting = detail::keep_setting(keep);
        const SweepRow* w = res.find("wvol", setting);
        const SweepRow* m = res.find("zfp_matched", setting);
        const SweepRow* ip = res.find("zfp_interp", setting);
        if (!w) continue;
        o += strf("| %s | %llu | %s |", format_number(keep).c_str(), (unsigned long long)w->bytes,
                  figure(w->rmse).c_str());
        if (m)
            o += strf(" %llu | %s | %s | %.3f |", (unsigned long long)m->bytes, figure(m->rmse).c_str(),
                      figure(*m->tolerance).c_str(), double(m->bytes) / double(w->bytes));
        else
            o += " | | | |";
        if (ip)
            o += strf(" %llu | %s |\n", (unsigned long long)ip->bytes,
                      m ? strf("%.3f", double(ip->bytes) / double(m->bytes)).c_str() : "");
        else
            o += " | |\n";
    }
    return o;
}

// The paper's Table 1: keeps 3, 5, 7 and 10.
std::string table1(const SweepResult& res) {
    std::vector<const SweepRow*> t1;
    std::vector<double> t1_keeps;
    for (double keep : {3.0, 5.0, 7.0, 10.0})
        if (const SweepRow* w = res.find("wvol", detail::keep_setting(keep))) {
            t1.push_back(w);
            t1_keeps.push_back(keep);
        }
    if (t1.empty()) return "";
    std::string o = strf(
        "\nTable 1 (the paper's layout): compression quality of wvol on %s, %s; columns: desired ratio of "
        "the wavelet coefficients used\n\n",
        res.options.name.c_str(), human_bytes(double(res.original_bytes)).c_str());
    o += "| | |";
    for (double k : t1_keeps) o += strf(" %s%% |", format_number(k).c_str());
    o += "\n|---|---|";
    for (size_t i = 0; i < t1.size(); ++i) o += "---:|";
    o += "\n| Compression data size (MB) | Compressed |";
    for (const SweepRow* r : t1) o += strf(" %.2f |", double(r->bytes) / 1e6);
    o += "\n| | Performance (ratio) |";
    for (const SweepRow* r : t1) o += strf(" %.2f |", r->ratio);
    o += "\n| Errors in voxel values | SNR (dB) |";
    for (const SweepRow* r : t1) o += strf(" %s |", figure(r->snr_db, "%.2f").c_str());
    o += "\n| | PSNR (dB) |";
    for (const SweepRow* r : t1) o += strf(" %s |", figure(r->psnr_db, "%.2f").c_str());
    o += "\n\nMB = 1e6 bytes (the paper's 720 MB volume is 720 * 2^20 bytes; ratios do not depend on it).\n";
    return o;
}

nlohmann::json row_json(const std::string& name, const SweepRow& r) {
    nlohmann::json o;
    o["dataset"] = name;
    o["method"] = r.method;
    o["setting"] = r.setting;
    o["tolerance"] = json_opt(r.tolerance);
    o["bytes"] = r.bytes;
    o["ratio"] = json_number(r.ratio);
    o["bits_per_voxel"] = json_number(r.bits_per_voxel);
    o["rmse"] = json_number(r.rmse);
    o["psnr_db"] = json_number(r.psnr_db);
    o["snr_db"] = json_number(r.snr_db);
    o["max_abs_error"] = json_opt(r.max_abs_error);
    o["encode_mbps_1t"] = json_opt(r.encode_mbps_1t);
    o["encode_mbps_all"] = json_opt(r.encode_mbps_all);
    o["decode_mbps_1t"] = json_opt(r.decode_mbps_1t);
    o["decode_mbps_all"] = json_opt(r.decode_mbps_all);
    if (!r.extra.empty()) o["extra"] = r.extra;
    return o;
}

}  // namespace

std::string sweep_csv(const SweepResult& res) {
    std::string out = std::string(kCsvHeader) + "\n";
    const std::string& name = res.options.name;
    for (const SweepRow& r : res.rows) {
        out += name + "," + r.method + "," + r.setting + "," + csv_number(r.tolerance) + "," +
               std::to_string(r.bytes) + "," + csv_number(r.ratio) + "," + csv_number(r.bits_per_voxel) +
               "," + csv_number(r.rmse) + "," + csv_number(r.psnr_db) + "," + csv_number(r.snr_db) + "," +
               csv_number(r.max_abs_error) + "," + csv_number(r.encode_mbps_1t) + "," +
               csv_number(r.encode_mbps_all) + "," + csv_number(r.decode_mbps_1t) + "," +
               csv_number(r.decode_mbps_all) + "\n";
    }
    return out;
}

nlohmann::json sweep_json(const SweepResult& res) {
    nlohmann::json j;
    j["dataset"] = res.options.name;
    j["input"] = res.options.input;
    j["dims"] = {res.dims.x, res.dims.y, res.dims.z};
    j["type"] = voxel_type_name(res.type);
    j["spacing"] = {res.spacing[0], res.spacing[1], res.spacing[2]};
    j["original_bytes"] = res.original_bytes;
    j["repeat"] = res.options.repeat;
    j["threads_all"] = res.options.threads_all;
    j["mb"] = "1 MB = 1e6 bytes of original voxels; speeds are medians over repeat runs";
    j["zfp_version"] = zfp_available() ? nlohmann::json(zfp_version()) : nlohmann::json(nullptr);
    j["zstd_version"] = zstd_version();
    j["notes"] = res.notes;
    j["rows"] = nlohmann::json::array();
    for (const SweepRow& r : res.rows) j["rows"].push_back(row_json(res.options.name, r));
    return j;
}

std::string sweep_tables(const SweepResult& res) {
    std::string o = strf(
        "%s (%s): %s, %s; medians of %d runs; speeds in MB/s of original data (1 MB = 1e6 bytes), "
        "1 and %d threads\n\n",
        res.options.name.c_str(), res.options.input.c_str(), volume_shape(res.dims, res.type).c_str(),
        human_bytes(double(res.original_bytes)).c_str(), res.options.repeat, res.options.threads_all);
    return o + rows_table(res) + matched_table(res) + table1(res);
}

SweepFiles sweep_files(const std::string& dir, const std::string& name) {
    SweepFiles f;
    f.csv = join_path(dir, "results-" + name + ".csv");
    f.json = join_path(dir, "results-" + name + ".json");
    f.script = join_path(dir, "charts.gp");
    for (const char* kind : {"rd", "speed", "maxerr"})
        for (const char* ext : {"png", "svg"})
            f.charts.push_back(join_path(dir, std::string(kind) + "-" + name + "." + ext));
    return f;
}

std::string sweep_charts_script() {
    return std::string(reinterpret_cast<const char*>(wvol_charts_gp), wvol_charts_gp_size);
}

Result<std::vector<std::string>> draw_sweep_charts(const SweepFiles& f, const std::string& dir,
                                                   const std::string& name, bool write_script,
                                                   const Log& log) {
    std::vector<std::string> drawn;
    const std::string gnuplot = find_in_path("gnuplot");
    if (gnuplot.empty()) {
        log("gnuplot is not on PATH: no charts (install gnuplot-nox); " + f.csv + " and " + f.json +
            " are written");
        return drawn;
    }
    if (write_script) {
        const std::string script = sweep_charts_script();
        Status s = io::write_file_atomic(f.script, script.data(), script.size(), io::WriteOptions{true});
        if (!s.ok()) return with_subject(f.script, s);
    }
    const int rc = run_gnuplot_script(gnuplot, f.script,
                                      "csv=" + gnuplot_quote(f.csv) + "; outdir=" + gnuplot_quote(dir) +
                                          "; dataset=" + gnuplot_quote(name));
    if (rc != 0)
        return Status(ErrorCode::kIo, f.script + ": " +
                                          (rc < 0 ? std::string("cannot start gnuplot")
                                                  : strf("gnuplot failed (exit %d)", rc)));
    for (const auto& c : f.charts)
        if (path_exists(c)) drawn.push_back(c);
    if (wvol_charts_gp_placeholder)
        log("bench/charts.gp did not exist when wvol was built: the embedded charts.gp is a placeholder that "
            "draws "
            "nothing");
    return drawn;
}

}  // namespace wvol::eval
