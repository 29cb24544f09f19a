// `wvol report ORIGINAL FILE.wvol`: the error of a .wvol file against its original
// (figures, error histogram, worst block, slice images). `wvol report ORIGINAL --sweep`:
// wvol at many keeps beside zfp and zstd on the same volume, every contender measured by
// quality.h, written as CSV and JSON and drawn by the embedded bench/charts.gp.
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>

#include "app.h"
#include "bench_util.h"
#include "charts_gp.h"  // generated at build time from bench/charts.gp
#include "commands.h"
#include "gnuplot.h"
#include "peers.h"
#include "quality.h"
#include "report_stability.h"
#include "wvol/image_io.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

extern char** environ;

namespace wvol::cli {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string strf(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
std::string strf(const char* fmt, ...) {
    char buf[512];
    va_list ap;
    va_start(ap, fmt);
    std::vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    return buf;
}

// A number for text output: non-finite values as "inf", "-inf", "nan".
std::string num(double v, const char* fmt = "%.4g") {
    if (std::isnan(v)) return "nan";
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    return strf(fmt, v);
}

std::string join_path(const std::string& dir, const std::string& name) {
    if (dir.empty()) return name;
    return dir.back() == '/' ? dir + name : dir + "/" + name;
}

// "../shared/data/vhm_head.nhdr" -> "vhm_head".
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

// Creates `dir` (and its parents) when missing.
Status make_directory(const std::string& dir) {
    std::error_code ec;
    if (std::filesystem::is_directory(dir, ec)) return Status::Ok();
    std::filesystem::create_directories(dir, ec);
    if (ec) return Status(ErrorCode::kIo, "cannot create the directory: " + ec.message());
    if (!std::filesystem::is_directory(dir, ec)) return Status(ErrorCode::kIo, "is not a directory");
    return Status::Ok();
}

double value_at(const VolumeView& v, uint64_t i) {
    switch (v.type) {
        case VoxelType::kU8:
            return static_cast<const uint8_t*>(v.data)[i];
        case VoxelType::kI16:
            return static_cast<const int16_t*>(v.data)[i];
        case VoxelType::kU16:
            return static_cast<const uint16_t*>(v.data)[i];
        case VoxelType::kF32:
            return static_cast<const float*>(v.data)[i];
    }
    return 0;
}

// ---------------------------------------------------------------------------------
// Slice images
// ---------------------------------------------------------------------------------

struct PlaneSpec {
    const char* name;  // axial, coronal, sagittal
    char fixed_axis;   // 'z', 'y', 'x'
};
constexpr PlaneSpec kPlanes[3] = {{"axial", 'z'}, {"coronal", 'y'}, {"sagittal", 'x'}};

std::string slice_path(const std::string& dir, int plane) {
    return join_path(dir, std::string(kPlanes[plane].name) + ".png");
}

struct SliceOut {
    int plane = 0;
    uint32_t index = 0;      // the fixed coordinate
    double error_scale = 1;  // the error map spans [-scale, +scale]
    uint32_t width = 0, height = 0;
    std::string path;
};

constexpr uint8_t kNonFiniteRgb[3] = {255, 0, 255};  // NaN or Inf: magenta in every panel
constexpr uint8_t kGapRgb[3] = {96, 96, 96};
constexpr uint32_t kGap = 4;
constexpr uint32_t kMaxSide = 4096;

// Signed error t in [-1, 1] -> blue (ColorBrewer RdBu ends), white at 0, red.
void diverging(double t, uint8_t* rgb) {
    t = std::clamp(t, -1.0, 1.0);
    static constexpr double kBlue[3] = {33, 102, 172}, kRed[3] = {178, 24, 43};
    const double* end = t < 0 ? kBlue : kRed;
    const double a = std::fabs(t);
    for (int c = 0; c < 3; ++c) rgb[c] = uint8_t(std::lround(255 * (1 - a) + end[c] * a));
}

double sane_spacing(double s) {
    return std::isfinite(s) && s > 0 ? s : 1;
}

// The middle slice across `plane`, three panels: original | decoded | signed error.
// Rows and columns are resampled (nearest neighbour) so that pixels are square in mm.
Result<SliceOut> write_slice(const std::string& path, int plane, const VolumeView& orig,
                             const VolumeView& dec, double lo, double hi, bool force) {
    const Dims d = orig.dims;
    const uint64_t sx = 1, sy = d.x, sz = uint64_t(d.x) * d.y;
    // (u, v) are image columns and rows; z runs upwards in the coronal and sagittal views.
    uint32_t nu = 0, nv = 0, fixed = 0;
    uint64_t base = 0, su = 0, sv = 0;
    double du = 1, dv = 1;
    bool flip_v = false;
    if (plane == 0) {
        fixed = d.z / 2;
        base = fixed * sz;
        nu = d.x, su = sx, du = orig.spacing[0];
        nv = d.y, sv = sy, dv = orig.spacing[1];
    } else if (plane == 1) {
        fixed = d.y / 2;
        base = fixed * sy;
        nu = d.x, su = sx, du = orig.spacing[0];
        nv = d.z, sv = sz, dv = orig.spacing[2];
        flip_v = true;
    } else {
        fixed = d.x / 2;
        base = fixed * sx;
        nu = d.y, su = sy, du = orig.spacing[1];
        nv = d.z, sv = sz, dv = orig.spacing[2];
        flip_v = true;
    }
    du = sane_spacing(du);
    dv = sane_spacing(dv);
    const double pixel = std::min(du, dv);
    double w = std::max(1.0, std::round(nu * du / pixel)), h = std::max(1.0, std::round(nv * dv / pixel));
    if (std::max(w, h) > kMaxSide) {
        const double f = kMaxSide / std::max(w, h);
        w = std::max(1.0, std::round(w * f));
        h = std::max(1.0, std::round(h * f));
    }
    const uint32_t W = uint32_t(w), H = uint32_t(h);

    SliceOut s;
    s.plane = plane;
    s.index = fixed;
    s.width = 3 * W + 2 * kGap;
    s.height = H;
    s.path = path;
    double max_err = 0;
    for (uint32_t v = 0; v < nv; ++v)
        for (uint32_t u = 0; u < nu; ++u) {
            const uint64_t i = base + u * su + v * sv;
            const double e = value_at(dec, i) - value_at(orig, i);
            if (std::isfinite(e)) max_err = std::max(max_err, std::fabs(e));
        }
    s.error_scale = max_err > 0 ? max_err : 1;

    std::vector<uint8_t> img(size_t(s.width) * s.height * 3);
    for (size_t p = 0; p < img.size(); p += 3) std::memcpy(&img[p], kGapRgb, 3);
    auto grey = [&](double value, uint8_t* rgb) {
        if (!std::isfinite(value)) return (void)std::memcpy(rgb, kNonFiniteRgb, 3);
        const double t = hi > lo ? (value - lo) / (hi - lo) : 0.5;
        rgb[0] = rgb[1] = rgb[2] = uint8_t(std::lround(255 * std::clamp(t, 0.0, 1.0)));
    };
    for (uint32_t row = 0; row < H; ++row) {
        uint32_t v = std::min(nv - 1, uint32_t((row + 0.5) * nv / H));
        if (flip_v) v = nv - 1 - v;
        uint8_t* line = &img[size_t(row) * s.width * 3];
        for (uint32_t col = 0; col < W; ++col) {
            const uint32_t u = std::min(nu - 1, uint32_t((col + 0.5) * nu / W));
            const uint64_t i = base + u * su + v * sv;
            const double o = value_at(orig, i), r = value_at(dec, i);
            grey(o, line + 3 * col);
            grey(r, line + 3 * (W + kGap + col));
            uint8_t* e = line + 3 * (2 * (W + kGap) + col);
            if (std::isfinite(o) && std::isfinite(r))
                diverging((r - o) / s.error_scale, e);
            else
                std::memcpy(e, kNonFiniteRgb, 3);
        }
    }
    Status st = io::write_png(path, s.width, s.height, 3, img.data(), force);
    if (!st.ok()) return st;
    return s;
}

// ---------------------------------------------------------------------------------
// wvol report ORIGINAL FILE.wvol
// ---------------------------------------------------------------------------------

struct CommonArgs {
    std::string tool, original;
    std::optional<io::RawLayout> raw;
    uint64_t max_voxels = kDefaultMaxVoxels;
    int threads = 0;
    bool force = false, json = false, quiet = false;
};

std::string describe(const Dims& d, VoxelType t) {
    return strf("%ux%ux%u %s", d.x, d.y, d.z, voxel_type_name(t));
}

void print_histogram(const ErrorHistogram& h) {
    const size_t bins = h.counts.size();
    uint64_t peak = 0, total = 0;
    for (uint64_t c : h.counts) {
        peak = std::max(peak, c);
        total += c;
    }
    constexpr int kBar = 40;
    std::printf("error histogram (decoded - original, %zu bins over +-%s):\n", bins, num(h.limit).c_str());
    for (size_t b = 0; b < bins; ++b) {
        const double a = -h.limit + 2 * h.limit * double(b) / double(bins);
        const double z = -h.limit + 2 * h.limit * double(b + 1) / double(bins);
        const uint64_t c = h.counts[b];
        int len = peak ? int(std::lround(kBar * double(c) / double(peak))) : 0;
        if (c > 0 && len == 0) len = 1;
        std::printf("  %9s .. %9s |%-*s| %llu (%.2f%%)\n", num(a, "%+.3g").c_str(), num(z, "%+.3g").c_str(),
                    kBar, std::string(size_t(len), '#').c_str(), (unsigned long long)c,
                    total ? 100.0 * double(c) / double(total) : 0.0);
    }
}

int run_report(const CommonArgs& a, const std::string& file, const std::string& slices_dir) {
    const std::string& tool = a.tool;
    std::vector<std::string> slice_paths;
    if (!slices_dir.empty()) {
        for (int p = 0; p < 3; ++p) {
            slice_paths.push_back(slice_path(slices_dir, p));
            if (!a.force && path_exists(slice_paths.back()))
                return report_error(tool, slice_paths.back(), "already exists (use -f to overwrite)");
        }
    }
    auto orig = io::read_volume(a.original, a.raw, io::ReadLimits{a.max_voxels});
    if (!orig.ok()) return report_error(tool, a.original, orig.status());
    OpenOptions oo;
    oo.cell_ranges = false;
    oo.max_voxels = a.max_voxels;
    oo.threads = a.threads;
    auto cv = CompressedVolume::open(file, oo);
    if (!cv.ok()) return report_error(tool, file, cv.status());
    const VolumeInfo& info = cv->info();
    if (!(info.dims == orig->dims) || info.type != orig->type)
        return report_error(tool, file,
                            "holds " + describe(info.dims, info.type) + " but the original " + a.original +
                                " is " + describe(orig->dims, orig->type));
    std::vector<uint8_t> decoded;
    try {
        decoded.resize(orig->data.size());
    } catch (const std::bad_alloc&) {
        return report_error(tool, file, "cannot allocate memory for the decoded volume");
    }
    Status s = cv->decode(decoded.data(), decoded.size(), a.threads);
    if (!s.ok()) return report_error(tool, file, s);
    VolumeView dv = orig->view();
    dv.data = decoded.data();
    const Quality q = measure_quality(orig->view(), dv);

    std::vector<SliceOut> slices;
    if (!slices_dir.empty()) {
        s = make_directory(slices_dir);
        if (!s.ok()) return report_error(tool, slices_dir, s);
        for (int p = 0; p < 3; ++p) {
            auto out = write_slice(slice_paths[size_t(p)], p, orig->view(), dv, q.original_min,
                                   q.original_max, a.force);
            if (!out.ok()) return report_error(tool, slice_paths[size_t(p)], out.status());
            slices.push_back(*out);
        }
    }

    const uint64_t original_bytes = orig->data.size();
    const double ratio = info.file_bytes ? double(original_bytes) / double(info.file_bytes) : 0;
    const double bpv = 8.0 * double(info.file_bytes) / double(info.dims.count());
    const uint32_t* wb = q.worst_block;
    if (a.json) {
        nlohmann::json j;
        j["original"] = a.original;
        j["file"] = file;
        j["dims"] = {info.dims.x, info.dims.y, info.dims.z};
        j["type"] = voxel_type_name(info.type);
        j["spacing"] = {orig->spacing[0], orig->spacing[1], orig->spacing[2]};
        j["lossless"] = info.lossless;
        j["keep_percent"] = info.lossless ? nlohmann::json(nullptr) : nlohmann::json(info.keep_percent);
        j["original_bytes"] = original_bytes;
        j["file_bytes"] = info.file_bytes;
        j["ratio"] = ratio;
        j["bits_per_voxel"] = bpv;
        j["rmse"] = json_number(q.rmse);
        j["max_abs_error"] = json_number(q.max_abs_error);
        j["mean_error"] = json_number(q.mean_error);
        j["psnr_db"] = json_number(q.psnr_db);
        j["snr_db"] = json_number(q.snr_db);
        j["original_min"] = q.original_min;
        j["original_max"] = q.original_max;
        j["original_variance"] = q.original_variance;
        j["histogram"] = {{"limit", json_number(q.histogram.limit)}, {"counts", q.histogram.counts}};
        j["worst_block"] = {{"block", {wb[0], wb[1], wb[2]}},
                            {"origin", {16 * wb[0], 16 * wb[1], 16 * wb[2]}},
                            {"max_abs_error", json_number(q.worst_block_max_error)},
                            {"rmse", json_number(q.worst_block_rmse)}};
        j["nonfinite"] = {{"original", q.nonfinite_original},
                          {"kept", q.nonfinite_kept},
                          {"lost", q.nonfinite_original - q.nonfinite_kept},
                          {"finite_became_nonfinite", q.finite_became_nonfinite}};
        if (!slices.empty()) {
            j["slices"] = nlohmann::json::array();
            for (const auto& sl : slices)
                j["slices"].push_back({{"plane", kPlanes[sl.plane].name},
                                       {"axis", std::string(1, kPlanes[sl.plane].fixed_axis)},
                                       {"index", sl.index},
                                       {"file", sl.path},
                                       {"width", sl.width},
                                       {"height", sl.height},
                                       {"error_scale", sl.error_scale}});
        }
        std::cout << j.dump(2) << std::endl;
        return kExitOk;
    }
    std::printf("original:    %s (%s, %s)\n", a.original.c_str(), describe(orig->dims, orig->type).c_str(),
                human_bytes(double(original_bytes)).c_str());
    std::printf("file:        %s (%s, %s)\n", file.c_str(),
                info.lossless ? "lossless" : strf("lossy, keep %g%%", info.keep_percent).c_str(),
                human_bytes(double(info.file_bytes)).c_str());
    std::printf("ratio:       %.2f:1, %.3f bits/voxel\n", ratio, bpv);
    std::printf("RMSE:        %s\n", num(q.rmse).c_str());
    std::printf("max error:   %s\n", num(q.max_abs_error).c_str());
    std::printf("mean error:  %s\n", num(q.mean_error).c_str());
    std::printf("PSNR:        %s dB (peak = original max - min = %s)\n", num(q.psnr_db, "%.2f").c_str(),
                num(q.original_max - q.original_min).c_str());
    std::printf("SNR:         %s dB (original variance / MSE)\n", num(q.snr_db, "%.2f").c_str());
    std::printf("worst block: (%u, %u, %u), voxels from (%u, %u, %u): max error %s, RMSE %s\n", wb[0], wb[1],
                wb[2], 16 * wb[0], 16 * wb[1], 16 * wb[2], num(q.worst_block_max_error).c_str(),
                num(q.worst_block_rmse).c_str());
    if (q.nonfinite_original || q.finite_became_nonfinite)
        std::printf(
            "non-finite:  %llu original voxels are NaN/Inf (%llu kept, %llu lost); %llu finite voxels "
            "decoded "
            "to NaN/Inf\n",
            (unsigned long long)q.nonfinite_original, (unsigned long long)q.nonfinite_kept,
            (unsigned long long)(q.nonfinite_original - q.nonfinite_kept),
            (unsigned long long)q.finite_became_nonfinite);
    print_histogram(q.histogram);
    if (!slices.empty()) {
        std::string line = "slices (original | decoded | error, grey " + num(q.original_min) + ".." +
                           num(q.original_max) + ", error blue - white 0 red +" +
                           (q.nonfinite_original || q.finite_became_nonfinite ? ", NaN/Inf magenta" : "") +
                           "):";
        for (const auto& sl : slices)
            line += strf(" %s %c=%u +-%s;", sl.path.c_str(), kPlanes[sl.plane].fixed_axis, sl.index,
                         num(sl.error_scale).c_str());
        line.pop_back();
        std::printf("%s\n", line.c_str());
    }
    return kExitOk;
}

// ---------------------------------------------------------------------------------
// wvol report ORIGINAL --sweep KEEPS --out DIR
// ---------------------------------------------------------------------------------

struct Row {
    std::string method, setting;
    std::optional<double> tolerance;
    uint64_t bytes = 0;
    double ratio = 0, bits_per_voxel = 0, rmse = 0, psnr_db = 0, snr_db = 0;
    std::optional<double> max_abs_error;
    std::optional<double> encode_mbps_1t, encode_mbps_all, decode_mbps_1t, decode_mbps_all;
    nlohmann::json extra = nlohmann::json::object();
};

constexpr const char* kCsvHeader =
    "dataset,method,setting,tolerance,bytes,ratio,bits_per_voxel,rmse,psnr_db,snr_db,max_abs_error,"
    "encode_mbps_1t,encode_mbps_all,decode_mbps_1t,decode_mbps_all";

std::string csv_number(const std::optional<double>& v) {
    if (!v) return "";
    return num(*v, "%.9g");
}

nlohmann::json json_opt(const std::optional<double>& v) {
    return v ? json_number(*v) : nlohmann::json(nullptr);
}

struct Samples {
    std::vector<double> enc1, encall, dec1, decall;
};

std::optional<double> mbps(double mb, const std::vector<double>& seconds) {
    if (seconds.empty()) return std::nullopt;
    const double m = median(seconds);
    return m > 0 ? std::optional<double>(mb / m) : std::nullopt;
}

class Sweep {
public:
    Sweep(const CommonArgs& a, const io::Volume& v, std::string name, int repeat, int threads_all)
        : a_(a),
          vol_(v),
          view_(v.view()),
          name_(std::move(name)),
          repeat_(repeat),
          threads_all_(threads_all),
          mb_(double(v.data.size()) / 1e6) {}

    void log(const std::string& line) const {
        if (!a_.quiet) std::fprintf(stderr, "%s: %s\n", a_.tool.c_str(), line.c_str());
    }
    void note(const std::string& line) {
        notes_.push_back(line);
        log("note: " + line);
    }

    Row make_row(std::string method, std::string setting, uint64_t bytes, const Quality& q,
                 const Samples& t) const {
        Row r;
        r.method = std::move(method);
        r.setting = std::move(setting);
        r.bytes = bytes;
        r.ratio = bytes ? double(vol_.data.size()) / double(bytes) : 0;
        r.bits_per_voxel = 8.0 * double(bytes) / double(vol_.dims.count());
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

    void announce(const Row& r) const {
        auto speed = [](const std::optional<double>& x) { return x ? strf("%.0f", *x) : std::string("-"); };
        log(strf(
            "%s %s: %llu B (%.2f:1, %.3f bits/voxel), RMSE %s, PSNR %s dB, max error %s; MB/s encode %s/%s, "
            "decode %s/%s (1/%d threads)",
            r.method.c_str(), r.setting.c_str(), (unsigned long long)r.bytes, r.ratio, r.bits_per_voxel,
            num(r.rmse).c_str(), num(r.psnr_db, "%.2f").c_str(),
            r.max_abs_error ? num(*r.max_abs_error).c_str() : "-", speed(r.encode_mbps_1t).c_str(),
            speed(r.encode_mbps_all).c_str(), speed(r.decode_mbps_1t).c_str(),
            speed(r.decode_mbps_all).c_str(), threads_all_));
    }

    Quality quality_of(const std::vector<uint8_t>& decoded) const {
        VolumeView dv = view_;
        dv.data = decoded.data();
        return measure_quality(view_, dv);
    }

    // One wvol encode and decode; `decoded` receives the voxels, `bytes` the file size.
    Status wvol_once(double keep, int threads, double& enc_s, double& dec_s, std::vector<uint8_t>& decoded,
                     uint64_t& bytes) const {
        EncodeOptions opt;
        opt.lossless = keep == 0;
        if (keep > 0) opt.keep_percent = keep;
        opt.threads = threads;
        opt.max_voxels = a_.max_voxels;
        auto t0 = now();
        auto enc = encode(view_, opt);
        enc_s = seconds_since(t0);
        if (!enc.ok()) return enc.status();
        bytes = enc->bytes.size();
        decoded.resize(vol_.data.size());
        OpenOptions oo;
        oo.cell_ranges = false;  // as wvol-decode opens files
        oo.threads = threads;
        oo.max_voxels = a_.max_voxels;
        t0 = now();
        auto cv = CompressedVolume::from_bytes(enc->bytes.data(), enc->bytes.size(), oo);
        if (!cv.ok()) return cv.status();
        Status s = cv->decode(decoded.data(), decoded.size(), threads);
        dec_s = seconds_since(t0);
        return s;
    }

    // Returns false (after reporting) on a wvol error: wvol is the subject, so it is fatal.
    bool run_wvol(double keep) {
        Samples t;
        std::vector<uint8_t> decoded, scratch;
        uint64_t bytes = 0, bytes_all = 0;
        Quality q;
        for (int r = 0; r < repeat_; ++r) {
            double e = 0, d = 0;
            Status s = wvol_once(keep, 1, e, d, r == 0 ? decoded : scratch, bytes);
            if (s.ok()) {
                t.enc1.push_back(e);
                t.dec1.push_back(d);
                s = wvol_once(keep, threads_all_, e, d, scratch, bytes_all);
            }
            if (!s.ok()) {
                report_error(a_.tool, a_.original, s);
                return false;
            }
            t.encall.push_back(e);
            t.decall.push_back(d);
            if (r == 0) q = quality_of(decoded);
        }
        const bool lossless = keep == 0;
        if (lossless && decoded != vol_.data) {
            report_error(a_.tool, a_.original, "wvol lossless round trip differs from the original");
            return false;
        }
        Row row = make_row(lossless ? "wvol_lossless" : "wvol",
                           lossless ? "lossless" : "keep=" + format_number(keep), bytes, q, t);
        if (bytes_all != bytes) row.extra["bytes_all_threads"] = bytes_all;
        if (!lossless) wvol_by_keep_[keep] = {bytes, q};
        announce(row);
        rows_.push_back(std::move(row));
        return true;
    }

    // zfp at tolerance 2^k (scale 1), measured once and cached: the search and the
    // tolerance rows share these points.
    struct Point {
        uint64_t bytes = 0;
        Quality q;
    };
    Result<Point> zfp_pow2(int k) {
        auto it = pow2_.find(k);
        if (it != pow2_.end()) return it->second;
        auto r = zfp_accuracy(view_, std::ldexp(1.0, k), 1, 1);
        if (!r.ok()) return r.status();
        Point p{r->bytes, quality_of(r->decoded)};
        pow2_[k] = p;
        return p;
    }

    struct Match {
        double keep = 0, target = 0;
        bool found = false, converged = false;
        int k = 0, trials = 0;
        double scale = 1, tolerance = 0;
        Point point;
        // Bracketing power-of-two points: 2^(k-1) (RMSE below the target) and 2^k.
        Point lo, hi;
    };

    // Finds k with rmse(2^(k-1)) < target <= rmse(2^k), then a scale s in [1, 2) whose
    // RMSE (effective tolerance 2^k / s) is within 0.5% of the target.
    Result<Match> match_rmse(double keep, double target) {
        constexpr double kClose = 0.005;
        constexpr int kMaxWalk = 48, kMaxTrials = 30;
        Match m;
        m.keep = keep;
        m.target = target;
        int k = std::ilogb(target) + 1;
        auto rmse_at = [&](int e) -> Result<double> {
            if (!pow2_.count(e)) ++m.trials;
            auto p = zfp_pow2(e);
            if (!p.ok()) return p.status();
            return p->q.rmse;
        };
        auto r = rmse_at(k);
        if (!r.ok()) return r.status();
        int steps = 0;
        if (*r < target) {
            while (*r < target && steps++ < kMaxWalk) {
                r = rmse_at(++k);
                if (!r.ok()) return r.status();
            }
            if (*r < target) return m;  // zfp's error never grows this large
        } else {
            while (steps++ < kMaxWalk) {
                auto below = rmse_at(k - 1);
                if (!below.ok()) return below.status();
                if (*below < target) break;
                --k;
            }
            if (steps > kMaxWalk) return m;  // zfp's error never falls this low
        }
        m.found = true;
        m.k = k;
        m.hi = pow2_[k];
        m.lo = pow2_[k - 1];
        auto close = [&](double x) { return std::fabs(x / target - 1) <= kClose; };
        if (close(m.hi.q.rmse) || close(m.lo.q.rmse)) {
            const bool use_hi = std::fabs(m.hi.q.rmse / target - 1) <= std::fabs(m.lo.q.rmse / target - 1);
            m.k = use_hi ? k : k - 1;
            m.point = use_hi ? m.hi : m.lo;
            m.tolerance = std::ldexp(1.0, m.k);
            m.converged = true;
            return m;
        }
        // Regula falsi in log-log (RMSE is close to proportional to the tolerance), each
        // step kept inside the middle 80% of the bracket so that it always shrinks.
        double s_lo = 1, r_lo = m.hi.q.rmse, s_hi = 2, r_hi = m.lo.q.rmse;
        double best_gap = kInf;
        for (int it = 0; it < kMaxTrials; ++it) {
            double t = std::log(target / r_lo) / std::log(r_hi / r_lo);
            if (!std::isfinite(t)) t = 0.5;
            t = std::clamp(t, 0.1, 0.9);
            const double s = s_lo * std::pow(s_hi / s_lo, t);
            auto z = zfp_accuracy(view_, std::ldexp(1.0, k), s, 1);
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
        return m;
    }

    // Timings of zfp at (tolerance, scale): 1-thread compression and decompression, and
    // OpenMP compression when zfp has it. Decompression is serial in zfp's CPU backend.
    Result<Samples> time_zfp(double tolerance, double scale, uint64_t* bytes_all) {
        Samples t;
        for (int r = 0; r < repeat_; ++r) {
            auto one = zfp_accuracy(view_, tolerance, scale, 1);
            if (!one.ok()) return one.status();
            t.enc1.push_back(one->encode_s);
            t.dec1.push_back(one->decode_s);
            if (zfp_omp_) {
                auto all = zfp_accuracy(view_, tolerance, scale, threads_all_);
                if (!all.ok()) return all.status();
                t.encall.push_back(all->encode_s);
                *bytes_all = all->bytes;
            }
        }
        return t;
    }

    void run_zfp(const std::vector<double>& keeps, const std::vector<double>& user_tolerances) {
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
        // 1. Match each wvol RMSE (this measures the bracketing power-of-two points too).
        std::vector<Match> matches;
        for (double keep : keeps) {
            const double target = wvol_by_keep_[keep].q.rmse;
            if (!(target > 0) || !std::isfinite(target)) {
                note("wvol keep=" + format_number(keep) + " has RMSE " + num(target) + ": no zfp match");
                continue;
            }
            auto m = match_rmse(keep, target);
            if (!m.ok()) {
                note("zfp: " + m.status().message() + "; no zfp rows");
                return;
            }
            if (!m->found) {
                note("zfp cannot reach RMSE " + num(target) + " of wvol keep=" + format_number(keep) +
                     " at any tolerance: no match");
                continue;
            }
            if (!m->converged)
                note(strf("zfp match for keep=%s stopped %.2f%% from the target RMSE after %d trials",
                          format_number(keep).c_str(), 100 * std::fabs(m->point.q.rmse / target - 1),
                          m->trials));
            log(strf("zfp_matched keep=%s: tolerance %s (2^%d / %.6f), RMSE %s vs wvol %s, %d trials",
                     format_number(keep).c_str(), num(m->tolerance).c_str(), m->k, m->scale,
                     num(m->point.q.rmse).c_str(), num(target).c_str(), m->trials));
            matches.push_back(*m);
        }
        // 2. The tolerance sweep: powers of two from one below the lowest bracket to one
        //    above the highest, unless given.
        std::vector<double> tolerances = user_tolerances;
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
            if (!p.ok()) {
                note("zfp: " + p.status().message() + "; no zfp rows");
                return;
            }
            uint64_t bytes_all = 0;
            auto t = time_zfp(tol, 1, &bytes_all);
            if (!t.ok()) {
                note("zfp: " + t.status().message() + "; no zfp rows");
                return;
            }
            Row row = make_row("zfp", "tol=" + format_number(tol), p->bytes, p->q, *t);
            row.tolerance = zfp_effective_tolerance(tol);
            if (zfp_omp_ && bytes_all != p->bytes) row.extra["bytes_all_threads"] = bytes_all;
            announce(row);
            rows_.push_back(std::move(row));
        }
        // 3. The matched points, measured, and the interpolated cross-check.
        std::vector<Row> interp;
        for (const Match& m : matches) {
            uint64_t bytes_all = 0;
            auto t = time_zfp(std::ldexp(1.0, m.k), m.scale, &bytes_all);
            if (!t.ok()) {
                note("zfp: " + t.status().message() + "; no zfp_matched rows");
                return;
            }
            const std::string setting = "keep=" + format_number(m.keep);
            Row row = make_row("zfp_matched", setting, m.point.bytes, m.point.q, *t);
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

            // Size log-log interpolated at the target RMSE between 2^(k-1) and 2^k.
            const double lr0 = std::log(m.lo.q.rmse), lr1 = std::log(m.hi.q.rmse);
            const double lb0 = std::log(double(m.lo.bytes)), lb1 = std::log(double(m.hi.bytes));
            double f = lr1 > lr0 ? (std::log(m.target) - lr0) / (lr1 - lr0) : 1;
            if (!std::isfinite(f)) f = 1;
            const double bytes = std::exp(lb0 + f * (lb1 - lb0));
            Row ir;
            ir.method = "zfp_interp";
            ir.setting = setting;
            ir.bytes = uint64_t(std::llround(bytes));
            ir.ratio = double(vol_.data.size()) / bytes;
            ir.bits_per_voxel = 8.0 * bytes / double(vol_.dims.count());
            ir.rmse = m.target;
            const Quality& wq = wvol_by_keep_[m.keep].q;
            ir.psnr_db = psnr_db(wq.original_max - wq.original_min, m.target * m.target);
            ir.snr_db = snr_db(wq.original_variance, m.target * m.target);
            ir.extra["bracket"] = {
                {{"tolerance", std::ldexp(1.0, m.k - 1)}, {"bytes", m.lo.bytes}, {"rmse", m.lo.q.rmse}},
                {{"tolerance", std::ldexp(1.0, m.k)}, {"bytes", m.hi.bytes}, {"rmse", m.hi.q.rmse}}};
            interp.push_back(std::move(ir));
        }
        for (auto& r : interp) rows_.push_back(std::move(r));
    }

    void run_zstd(int level) {
        Samples t;
        uint64_t bytes = 0, bytes_all = 0;
        Quality q;
        for (int r = 0; r < repeat_; ++r) {
            auto one = zstd_raw(view_, level, 1);
            if (!one.ok()) return note("zstd level " + std::to_string(level) + ": " + one.status().message());
            t.enc1.push_back(one->encode_s);
            t.dec1.push_back(one->decode_s);
            bytes = one->bytes;
            if (r == 0) q = quality_of(one->decoded);
            auto all = zstd_raw(view_, level, threads_all_);
            if (!all.ok()) {
                note("zstd level " + std::to_string(level) + " multi-threaded: " + all.status().message());
            } else {
                t.encall.push_back(all->encode_s);
                bytes_all = all->bytes;
            }
        }
        Row row = make_row("zstd", "level=" + std::to_string(level), bytes, q, t);
        if (!t.encall.empty() && bytes_all != bytes) row.extra["bytes_all_threads"] = bytes_all;
        announce(row);
        rows_.push_back(std::move(row));
    }

    std::string csv() const {
        std::string out = std::string(kCsvHeader) + "\n";
        for (const Row& r : rows_) {
            out += name_ + "," + r.method + "," + r.setting + "," + csv_number(r.tolerance) + "," +
                   std::to_string(r.bytes) + "," + csv_number(r.ratio) + "," + csv_number(r.bits_per_voxel) +
                   "," + csv_number(r.rmse) + "," + csv_number(r.psnr_db) + "," + csv_number(r.snr_db) + "," +
                   csv_number(r.max_abs_error) + "," + csv_number(r.encode_mbps_1t) + "," +
                   csv_number(r.encode_mbps_all) + "," + csv_number(r.decode_mbps_1t) + "," +
                   csv_number(r.decode_mbps_all) + "\n";
        }
        return out;
    }

    nlohmann::json json() const {
        nlohmann::json j;
        j["dataset"] = name_;
        j["input"] = a_.original;
        j["dims"] = {vol_.dims.x, vol_.dims.y, vol_.dims.z};
        j["type"] = voxel_type_name(vol_.type);
        j["spacing"] = {vol_.spacing[0], vol_.spacing[1], vol_.spacing[2]};
        j["original_bytes"] = vol_.data.size();
        j["repeat"] = repeat_;
        j["threads_all"] = threads_all_;
        j["mb"] = "1 MB = 1e6 bytes of original voxels; speeds are medians over repeat runs";
        j["zfp_version"] = zfp_available() ? nlohmann::json(zfp_version()) : nlohmann::json(nullptr);
        j["zstd_version"] = zstd_version();
        j["notes"] = notes_;
        j["rows"] = nlohmann::json::array();
        for (const Row& r : rows_) {
            nlohmann::json o;
            o["dataset"] = name_;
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
            j["rows"].push_back(o);
        }
        return j;
    }

    const Row* find(const std::string& method, const std::string& setting) const {
        for (const Row& r : rows_)
            if (r.method == method && r.setting == setting) return &r;
        return nullptr;
    }

    void print_tables(const std::vector<double>& keeps) const {
        std::printf(
            "%s (%s): %s, %s; medians of %d runs; speeds in MB/s of original data (1 MB = 1e6 bytes), "
            "1 and %d threads\n\n",
            name_.c_str(), a_.original.c_str(), describe(vol_.dims, vol_.type).c_str(),
            human_bytes(double(vol_.data.size())).c_str(), repeat_, threads_all_);
        std::printf(
            "| method | setting | tolerance | bytes | ratio | bits/voxel | RMSE | PSNR dB | SNR dB | max err "
            "| enc 1T | enc %dT | dec 1T | dec %dT |\n",
            threads_all_, threads_all_);
        std::printf("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
        auto opt = [](const std::optional<double>& v, const char* fmt) {
            return v ? num(*v, fmt) : std::string();
        };
        for (const Row& r : rows_) {
            std::printf("| %s | %s | %s | %llu | %.3f | %.4f | %s | %s | %s | %s | %s | %s | %s | %s |\n",
                        r.method.c_str(), r.setting.c_str(), opt(r.tolerance, "%.6g").c_str(),
                        (unsigned long long)r.bytes, r.ratio, r.bits_per_voxel, num(r.rmse).c_str(),
                        num(r.psnr_db, "%.2f").c_str(), num(r.snr_db, "%.2f").c_str(),
                        opt(r.max_abs_error, "%.4g").c_str(), opt(r.encode_mbps_1t, "%.0f").c_str(),
                        opt(r.encode_mbps_all, "%.0f").c_str(), opt(r.decode_mbps_1t, "%.0f").c_str(),
                        opt(r.decode_mbps_all, "%.0f").c_str());
        }

        std::printf(
            "\nzfp at wvol's RMSE: zfp_matched is measured (tolerance 2^k / s, RMSE within 0.5%%), "
            "zfp_interp is log-log interpolated between the bracketing powers of two\n\n");
        std::printf(
            "| keep %% | wvol bytes | wvol RMSE | zfp_matched bytes | zfp RMSE | zfp tolerance | zfp/wvol | "
            "zfp_interp bytes | interp/matched |\n");
        std::printf("|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
        for (double keep : keeps) {
            const std::string setting = "keep=" + format_number(keep);
            const Row* w = find("wvol", setting);
            const Row* m = find("zfp_matched", setting);
            const Row* ip = find("zfp_interp", setting);
            if (!w) continue;
            std::printf("| %s | %llu | %s |", format_number(keep).c_str(), (unsigned long long)w->bytes,
                        num(w->rmse).c_str());
            if (m)
                std::printf(" %llu | %s | %s | %.3f |", (unsigned long long)m->bytes, num(m->rmse).c_str(),
                            num(*m->tolerance).c_str(), double(m->bytes) / double(w->bytes));
            else
                std::printf(" | | | |");
            if (ip)
                std::printf(" %llu | %s |\n", (unsigned long long)ip->bytes,
                            m ? strf("%.3f", double(ip->bytes) / double(m->bytes)).c_str() : "");
            else
                std::printf(" | |\n");
        }

        // The paper's Table 1: keeps 3, 5, 7 and 10.
        std::vector<const Row*> t1;
        std::vector<double> t1_keeps;
        for (double keep : {3.0, 5.0, 7.0, 10.0})
            if (const Row* w = find("wvol", "keep=" + format_number(keep))) {
                t1.push_back(w);
                t1_keeps.push_back(keep);
            }
        if (t1.empty()) return;
        std::printf(
            "\nTable 1 (the paper's layout): compression quality of wvol on %s, %s; columns: desired ratio "
            "of "
            "the wavelet coefficients used\n\n",
            name_.c_str(), human_bytes(double(vol_.data.size())).c_str());
        std::printf("| | |");
        for (double k : t1_keeps) std::printf(" %s%% |", format_number(k).c_str());
        std::printf("\n|---|---|");
        for (size_t i = 0; i < t1.size(); ++i) std::printf("---:|");
        std::printf("\n| Compression data size (MB) | Compressed |");
        for (const Row* r : t1) std::printf(" %.2f |", double(r->bytes) / 1e6);
        std::printf("\n| | Performance (ratio) |");
        for (const Row* r : t1) std::printf(" %.2f |", r->ratio);
        std::printf("\n| Errors in voxel values | SNR (dB) |");
        for (const Row* r : t1) std::printf(" %s |", num(r->snr_db, "%.2f").c_str());
        std::printf("\n| | PSNR (dB) |");
        for (const Row* r : t1) std::printf(" %s |", num(r->psnr_db, "%.2f").c_str());
        std::printf(
            "\n\nMB = 1e6 bytes (the paper's 720 MB volume is 720 * 2^20 bytes; ratios do not depend on "
            "it).\n");
    }

    const std::vector<std::string>& notes() const { return notes_; }

private:
    const CommonArgs& a_;
    const io::Volume& vol_;
    VolumeView view_;
    std::string name_;
    int repeat_, threads_all_;
    double mb_;
    bool zfp_omp_ = false;
    std::vector<Row> rows_;
    std::vector<std::string> notes_;
    std::map<double, Point> wvol_by_keep_;
    std::map<int, Point> pow2_;
};

// The charts the embedded script draws for `name`, and the script's own copy in DIR.
std::vector<std::string> chart_files(const std::string& dir, const std::string& name) {
    std::vector<std::string> out;
    for (const char* kind : {"rd", "speed", "maxerr"})
        for (const char* ext : {"png", "svg"})
            out.push_back(join_path(dir, std::string(kind) + "-" + name + "." + ext));
    return out;
}

std::string embedded_script() {
    return std::string(reinterpret_cast<const char*>(wvol_charts_gp), wvol_charts_gp_size);
}

// Runs gnuplot on DIR/charts.gp (stdout to stderr). Returns its exit status, or -1.
int run_gnuplot(const std::string& gnuplot, const std::string& script, const std::string& csv,
                const std::string& dir, const std::string& name) {
    return run_gnuplot_script(gnuplot, script,
                              "csv=" + gnuplot_quote(csv) + "; outdir=" + gnuplot_quote(dir) + "; dataset=" + gnuplot_quote(name));
}

int run_sweep(const CommonArgs& a, const std::string& sweep, const std::string& out_dir, int repeat,
              const std::string& tolerances_arg, std::string name, bool charts) {
    const std::string& tool = a.tool;
    auto keeps = parse_number_list(sweep);
    if (!keeps || keeps->empty())
        return report_error(tool, "", "--sweep takes keep percentages separated by commas"), kExitUsage;
    for (double k : *keeps)
        if (!(k > 0 && k <= 100))
            return report_error(tool, "", "--sweep keeps must be in (0, 100]"), kExitUsage;
    std::sort(keeps->begin(), keeps->end());
    keeps->erase(std::unique(keeps->begin(), keeps->end()), keeps->end());
    std::vector<double> tolerances;
    if (!tolerances_arg.empty()) {
        auto t = parse_number_list(tolerances_arg);
        if (!t) return report_error(tool, "", "--tolerances takes numbers separated by commas"), kExitUsage;
        for (double x : *t)
            if (!(x > 0) || !std::isfinite(x))
                return report_error(tool, "", "--tolerances must be above 0"), kExitUsage;
        tolerances = *t;
    }
    if (name.empty()) name = dataset_name(a.original);
    if (!valid_dataset_name(name))
        return report_error(
                   tool, "",
                   "dataset name '" + name + "' needs letters, digits, '_', '-' or '.' (use --name)"),
               kExitUsage;

    // Refuse existing outputs before minutes of work.
    const std::string csv_path = join_path(out_dir, "results-" + name + ".csv");
    const std::string json_path = join_path(out_dir, "results-" + name + ".json");
    const std::string script_path = join_path(out_dir, "charts.gp");
    std::vector<std::string> outputs = {csv_path, json_path};
    if (charts)
        for (const auto& f : chart_files(out_dir, name)) outputs.push_back(f);
    if (!a.force)
        for (const auto& f : outputs)
            if (path_exists(f)) return report_error(tool, f, "already exists (use -f to overwrite)");
    const std::string script = embedded_script();
    bool write_script = charts;
    if (charts && path_exists(script_path)) {
        auto old = io::read_file(script_path, 1 << 24);
        if (old.ok() && std::string(old->begin(), old->end()) == script)
            write_script = false;
        else if (!a.force)
            return report_error(tool, script_path,
                                "already exists and differs from this build's charts.gp (use -f)");
    }
    Status s = make_directory(out_dir);
    if (!s.ok()) return report_error(tool, out_dir, s);

    auto vol = io::read_volume(a.original, a.raw, io::ReadLimits{a.max_voxels});
    if (!vol.ok()) return report_error(tool, a.original, vol.status());
    const int threads_all = resolve_threads(a.threads);
    Sweep sw(a, *vol, name, repeat, threads_all);
    sw.log(strf(
        "sweep of %s (%s, %s): wvol at %zu keeps and lossless, zfp, zstd; %d run(s) each, 1 and %d threads",
        name.c_str(), describe(vol->dims, vol->type).c_str(), human_bytes(double(vol->data.size())).c_str(),
        keeps->size(), repeat, threads_all));
    for (double k : *keeps)
        if (!sw.run_wvol(k)) return kExitData;
    if (!sw.run_wvol(0)) return kExitData;
    sw.run_zfp(*keeps, tolerances);
    sw.note("zstd decompression is single-threaded: decode_mbps_all of zstd is empty");
    for (int level : {3, 19}) sw.run_zstd(level);

    const std::string csv = sw.csv();
    const nlohmann::json j = sw.json();
    const std::string js = j.dump(2) + "\n";
    s = io::write_file_atomic(csv_path, csv.data(), csv.size(), io::WriteOptions{a.force});
    if (!s.ok()) return report_error(tool, csv_path, s);
    s = io::write_file_atomic(json_path, js.data(), js.size(), io::WriteOptions{a.force});
    if (!s.ok()) return report_error(tool, json_path, s);

    if (a.json)
        std::cout << js << std::flush;
    else
        sw.print_tables(*keeps);

    std::string drawn;
    if (charts) {
        const std::string gnuplot = find_in_path("gnuplot");
        if (gnuplot.empty()) {
            std::fprintf(
                stderr,
                "%s: gnuplot is not on PATH: no charts (install gnuplot-nox); %s and %s are written\n",
                tool.c_str(), csv_path.c_str(), json_path.c_str());
        } else {
            if (write_script) {
                s = io::write_file_atomic(script_path, script.data(), script.size(), io::WriteOptions{true});
                if (!s.ok()) return report_error(tool, script_path, s);
            }
            const int rc = run_gnuplot(gnuplot, script_path, csv_path, out_dir, name);
            if (rc != 0)
                return report_error(
                    tool, script_path,
                    rc < 0 ? std::string("cannot start gnuplot") : strf("gnuplot failed (exit %d)", rc));
            for (const auto& f : chart_files(out_dir, name))
                if (path_exists(f)) drawn += " " + f;
            if (wvol_charts_gp_placeholder)
                std::fprintf(
                    stderr,
                    "%s: bench/charts.gp did not exist when wvol was built: the embedded charts.gp is a "
                    "placeholder that draws nothing\n",
                    tool.c_str());
        }
    }
    if (!a.json) {
        std::printf("\nwrote %s %s%s%s\n", csv_path.c_str(), json_path.c_str(), drawn.empty() ? "" : ";",
                    drawn.c_str());
        for (const auto& n : sw.notes()) std::printf("note: %s\n", n.c_str());
    }
    return kExitOk;
}

}  // namespace

int cmd_report(int argc, char** argv) {
    CommonArgs a;
    a.tool = argv[0];
    CLI::App app{
        "Compare a .wvol file with its original (quality figures, error histogram, worst block, slice "
        "images); with --sweep, measure wvol at many keeps beside zfp and zstd; with --stability, run\n"
        "every adversarial volume (wvol phantom --kind list) through wvol, zfp and zstd.",
        a.tool};
    std::string file, slices, sweep, out_dir, tolerances, name;
    int repeat = 3;
    bool no_charts = false, stability = false;
    RawInputOptions raw_opts;
    // Not required by the parser: a mode without ORIGINAL (--stability) may come.
    app.add_option("ORIGINAL", a.original, "original volume: .nrrd, .nhdr, or raw with --dims and --type");
    app.add_option("FILE", file, ".wvol file to compare with ORIGINAL (not with --sweep)");
    app.add_flag("--json", a.json, "print one JSON object on stdout instead of text");
    app.add_option("--slices", slices,
                   "write axial.png, coronal.png, sagittal.png (middle slices) into this directory");
    app.add_flag("-f,--force", a.force, "overwrite existing outputs");
    app.add_option("--sweep", sweep, "keep percentages to sweep, e.g. 1,2,3,5,7,10,15,20 (needs --out)");
    app.add_option("--out", out_dir, "sweep: directory for results-NAME.csv/json, charts.gp and the charts");
    app.add_option("--repeat", repeat, "sweep: runs per contender; speeds are medians (default 3)")
        ->check(CLI::Range(1, 100));
    app.add_option("--tolerances", tolerances,
                   "sweep: zfp tolerances (default: powers of two around wvol's RMSE)");
    app.add_option("--name", name, "sweep: dataset name (default: ORIGINAL's base name without extension)");
    app.add_flag("--no-charts", no_charts, "sweep: write the CSV and JSON only, do not run gnuplot");
    app.add_option("-T,--threads", a.threads,
                   "threads of the decode, and of the sweep's \"all threads\" runs; 0 = all cores")
        ->check(CLI::Range(0, 1024));
    app.add_flag("-q,--quiet", a.quiet, "sweep: no progress lines on stderr");
    app.add_flag("--stability", stability,
                 "the stability table: every adversarial case, for wvol, zfp and zstd (--out DIR also writes it)");
    raw_opts.add(app, "ORIGINAL");
    app.add_option("--max-voxels", a.max_voxels, "refuse volumes with more voxels (default 2^34)");
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;

    if (raw_opts.given()) {
        a.raw = raw_opts.layout();
        if (!a.raw) return report_error(a.tool, "", RawInputOptions::kIncomplete), kExitUsage;
    }
    const bool sweeping = !sweep.empty();
    auto usage = [&](const std::string& msg) { return report_error(a.tool, "", msg), kExitUsage; };
    if (stability) {
        if (!a.original.empty() || sweeping || !slices.empty())
            return usage("--stability makes its own volumes: give no ORIGINAL, --sweep or --slices");
        return report_stability(a.tool, out_dir, a.json, a.force);
    }
    if (a.original.empty()) return usage("give ORIGINAL and FILE.wvol, or ORIGINAL --sweep KEEPS --out DIR");
    if (sweeping) {
        if (!file.empty()) return usage("--sweep compresses ORIGINAL itself: give no FILE");
        if (out_dir.empty()) return usage("--sweep needs --out DIR");
        if (!slices.empty()) return usage("--slices applies to a FILE report, not to --sweep");
        return run_sweep(a, sweep, out_dir, repeat, tolerances, name, !no_charts);
    }
    if (file.empty()) return usage("give ORIGINAL and FILE.wvol, or ORIGINAL --sweep KEEPS --out DIR");
    if (!out_dir.empty() || !tolerances.empty() || !name.empty() || no_charts || app.count("--repeat"))
        return usage("--out, --repeat, --tolerances, --name and --no-charts apply to --sweep only");
    return run_report(a, file, slices);
}

}  // namespace wvol::cli
