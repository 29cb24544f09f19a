// The sweep's driver and its lossless contenders' runs: wvol at each keep and lossless, zstd.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <optional>

#include "sweep_internal.h"
#include "wvol/eval/format.h"
#include "wvol/eval/peers.h"
#include "wvol/eval/timing.h"
#include "wvol/wvol.h"

namespace wvol::eval {
namespace detail {
namespace {

std::optional<double> mbps(double mb, const std::vector<double>& seconds) {
    if (seconds.empty()) return std::nullopt;
    const double m = median(seconds);
    return m > 0 ? std::optional<double>(mb / m) : std::nullopt;
}

}  // namespace

Sweep::Sweep(const io::Volume& v, const SweepOptions& options)
    : vol_(v), view_(v.view()), options_(options), mb_(double(v.data.size()) / 1e6) {}

void Sweep::log(const std::string& line) const {
    if (options_.log) options_.log(line);
}

void Sweep::note(const std::string& line) {
    notes_.push_back(line);
    log("note: " + line);
}

SweepRow Sweep::make_row(std::string method, std::string setting, uint64_t bytes, const Quality& q,
                         const Samples& t) const {
    SweepRow r;
    r.method = std::move(method);
    r.setting = std::move(setting);
    r.bytes = bytes;
    r.ratio = compression_ratio(double(vol_.data.size()), double(bytes));
    r.bits_per_voxel = bits_per_voxel(double(bytes), vol_.dims.count());
    r.rmse = q.rmse;
    r.psnr_db = q.psnr_db;
    r.snr_db = q.snr_db;
    r.max_abs_error = q.max_abs_error;
    r.encode_mbps_1t = mbps(mb_, t.enc1);
    r.encode_mbps_all = mbps(mb_, t.encall);
    r.decode_mbps_1t = mbps(mb_, t.dec1);
    r.decode_mbps_all = mbps(mb_, t.decall);
    return r;
}

void Sweep::announce(const SweepRow& r) const {
    auto speed = [](const std::optional<double>& x) {
        return x ? format_number(*x, "%.0f") : std::string("-");
    };
    log(
        strf("%s %s: %llu B (%.2f:1, %.3f bits/voxel), RMSE %s, PSNR %s dB, max error %s; MB/s encode %s/%s, "
             "decode %s/%s (1/%d threads)",
             r.method.c_str(), r.setting.c_str(), (unsigned long long)r.bytes, r.ratio, r.bits_per_voxel,
             format_number(r.rmse, "%.4g").c_str(), format_number(r.psnr_db, "%.2f").c_str(),
             r.max_abs_error ? format_number(*r.max_abs_error, "%.4g").c_str() : "-",
             speed(r.encode_mbps_1t).c_str(), speed(r.encode_mbps_all).c_str(),
             speed(r.decode_mbps_1t).c_str(), speed(r.decode_mbps_all).c_str(), options_.threads_all));
}

Quality Sweep::quality_of(const std::vector<uint8_t>& decoded) const {
    VolumeView dv = view_;
    dv.data = decoded.data();
    return measure_quality(view_, dv);
}

// One wvol encode and decode; `decoded` receives the voxels, `bytes` the file size.
Status Sweep::wvol_once(double keep, EntropyStage entropy, int threads, double& enc_s, double& dec_s,
                        std::vector<uint8_t>& decoded, uint64_t& bytes) const {
    EncodeOptions opt;
    opt.entropy = entropy;
    opt.lossless = keep == 0;
    if (keep > 0) opt.keep_percent = keep;
    opt.threads = threads;
    opt.max_voxels = options_.max_voxels;
    auto t0 = now();
    auto enc = encode(view_, opt);
    enc_s = seconds_since(t0);
    if (!enc.ok()) return enc.status();
    bytes = enc->bytes.size();
    decoded.resize(vol_.data.size());
    OpenOptions oo;
    oo.cell_ranges = false;  // as wvol-decode opens files
    oo.threads = threads;
    oo.max_voxels = options_.max_voxels;
    t0 = now();
    auto cv = CompressedVolume::from_bytes(enc->bytes.data(), enc->bytes.size(), oo);
    if (!cv.ok()) return cv.status();
    Status s = cv->decode(decoded.data(), decoded.size(), threads);
    dec_s = seconds_since(t0);
    return s;
}

Status Sweep::run_wvol(double keep, EntropyStage entropy) {
    Samples t;
    std::vector<uint8_t> decoded, scratch;
    uint64_t bytes = 0, bytes_all = 0;
    Quality q;
    for (int r = 0; r < options_.repeat; ++r) {
        double e = 0, d = 0;
        Status s = wvol_once(keep, entropy, 1, e, d, r == 0 ? decoded : scratch, bytes);
        if (s.ok()) {
            t.enc1.push_back(e);
            t.dec1.push_back(d);
            s = wvol_once(keep, entropy, options_.threads_all, e, d, scratch, bytes_all);
        }
        if (!s.ok()) return s;
        t.encall.push_back(e);
        t.decall.push_back(d);
        if (r == 0) q = quality_of(decoded);
    }
    const bool lossless = keep == 0;
    if (lossless && decoded != vol_.data)
        return Status::Corrupt("wvol lossless round trip differs from the original");
    const bool zstd_stage = entropy == EntropyStage::kZstd;
    std::string method = lossless ? "wvol_lossless" : "wvol";
    if (zstd_stage) method += "_zstd";
    SweepRow row = make_row(method, lossless ? "lossless" : keep_setting(keep), bytes, q, t);
    if (bytes_all != bytes) row.extra["bytes_all_threads"] = bytes_all;
    if (!lossless && !zstd_stage) wvol_by_keep_[keep] = {bytes, q};
    announce(row);
    rows_.push_back(std::move(row));
    return Status::Ok();
}

void Sweep::run_zstd(int level) {
    Samples t;
    uint64_t bytes = 0, bytes_all = 0;
    Quality q;
    const std::string setting = "level=" + std::to_string(level);
    for (int r = 0; r < options_.repeat; ++r) {
        auto one = zstd_raw(view_, level, 1);
        if (!one.ok()) return note("zstd level " + std::to_string(level) + ": " + one.status().message());
        t.enc1.push_back(one->encode_s);
        t.dec1.push_back(one->decode_s);
        bytes = one->bytes;
        if (r == 0) q = quality_of(one->decoded);
        auto all = zstd_raw(view_, level, options_.threads_all);
        if (!all.ok()) {
            note("zstd level " + std::to_string(level) + " multi-threaded: " + all.status().message());
        } else {
            t.encall.push_back(all->encode_s);
            bytes_all = all->bytes;
        }
    }
    SweepRow row = make_row("zstd", setting, bytes, q, t);
    if (!t.encall.empty() && bytes_all != bytes) row.extra["bytes_all_threads"] = bytes_all;
    announce(row);
    rows_.push_back(std::move(row));
}

SweepResult Sweep::finish() && {
    SweepResult r;
    r.options = std::move(options_);
    r.options.log = nullptr;
    r.dims = vol_.dims;
    r.type = vol_.type;
    std::copy(vol_.spacing, vol_.spacing + 3, r.spacing);
    r.original_bytes = vol_.data.size();
    r.rows = std::move(rows_);
    r.notes = std::move(notes_);
    return r;
}

}  // namespace detail

const SweepRow* SweepResult::find(const std::string& method, const std::string& setting) const {
    for (const SweepRow& r : rows)
        if (r.method == method && r.setting == setting) return &r;
    return nullptr;
}

Result<SweepResult> run_sweep(const io::Volume& volume, const SweepOptions& options) {
    detail::Sweep sw(volume, options);
    sw.log(strf(
        "sweep of %s (%s, %s): wvol (modelled and zstd stages) at %zu keeps and lossless, zfp, zstd; %d run(s) "
        "each, 1 and %d threads",
        options.name.c_str(), volume_shape(volume.dims, volume.type).c_str(),
        human_bytes(double(volume.data.size())).c_str(), options.keeps.size(), options.repeat,
        options.threads_all));
    for (double k : options.keeps) WVOL_RETURN_IF_ERROR(sw.run_wvol(k));
    WVOL_RETURN_IF_ERROR(sw.run_wvol(0));
    // The zstd stage beside it: the codec as it was before the modelled stage (format 2.x).
    for (double k : options.keeps) WVOL_RETURN_IF_ERROR(sw.run_wvol(k, EntropyStage::kZstd));
    WVOL_RETURN_IF_ERROR(sw.run_wvol(0, EntropyStage::kZstd));
    sw.run_zfp();
    sw.note("zstd decompression is single-threaded: decode_mbps_all of zstd is empty");
    for (int level : {3, 19}) sw.run_zstd(level);
    return std::move(sw).finish();
}

std::string dataset_name(const std::string& path) {
    std::string base = std::filesystem::path(path).filename().string();
    const size_t dot = base.rfind('.');
    if (dot != std::string::npos && dot > 0) base.resize(dot);
    return base;
}

bool valid_dataset_name(const std::string& s) {
    if (s.empty() || s.size() > 100 || s[0] == '.') return false;
    for (char c : s)
        if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-' && c != '.') return false;
    return true;
}

}  // namespace wvol::eval
