#include "wvol/eval/bench_codec.h"

#include "wvol/eval/format.h"
#include "wvol/eval/quality.h"
#include "wvol/eval/timing.h"

namespace wvol::eval {
namespace {

std::string mode_name(double keep) {
    return keep == 0 ? "lossless" : strf("keep %g%%", keep);
}

struct Timings {
    std::vector<double> enc[2], open[2], dec[2];
};

// One encode, open and decode of `volume`; times appended to `t` at thread slot `ti`.
Result<Encoded> run_once(const io::Volume& volume, double keep, EntropyStage entropy, int threads, size_t ti,
                         Timings& t, std::vector<uint8_t>& out) {
    EncodeOptions opt;
    opt.entropy = entropy;
    opt.keep_percent = keep;
    opt.lossless = keep == 0;
    opt.threads = threads;
    auto enc = encode(volume.view(), opt);
    if (!enc.ok()) return enc.status();
    t.enc[ti].push_back(enc->stats.seconds);
    OpenOptions oo;
    oo.cell_ranges = false;  // as wvol-decode opens files
    oo.threads = threads;
    auto t0 = now();
    auto cv = CompressedVolume::from_bytes(enc->bytes.data(), enc->bytes.size(), oo);
    if (!cv.ok()) return cv.status();
    t.open[ti].push_back(seconds_since(t0));
    t0 = now();
    Status s = cv->decode(out.data(), out.size(), threads);
    if (!s.ok()) return s;
    t.dec[ti].push_back(seconds_since(t0));
    if (opt.lossless && out != volume.data) return Status::Corrupt("lossless round trip differs");
    return enc;
}

}  // namespace

Result<CodecBench> run_codec_bench(const io::Volume& volume, const std::string& input,
                                   const CodecBenchOptions& options) {
    std::vector<std::pair<double, EntropyStage>> configs;
    for (double keep : options.keeps)
        for (EntropyStage e : options.entropies) configs.push_back({keep, e});
    const size_t n = configs.size();
    std::vector<EncodeStats> reference(n);
    std::vector<Timings> times(n);
    std::vector<uint8_t> out(volume.data.size());
    for (int r = 0; r < options.repeat; ++r)
        for (size_t c = 0; c < n; ++c)
            for (size_t ti = 0; ti < options.threads.size(); ++ti) {
                auto enc = run_once(volume, configs[c].first, configs[c].second, options.threads[ti], ti, times[c],
                                    out);
                if (!enc.ok()) return enc.status();
                if (r == 0 && ti == 0) reference[c] = enc->stats;
            }
    CodecBench b;
    b.input = input;
    b.dims = volume.dims;
    b.type = volume.type;
    b.original_bytes = volume.data.size();
    b.options = options;
    for (size_t c = 0; c < n; ++c) {
        CodecBenchRow row;
        row.keep = configs[c].first;
        row.entropy = configs[c].second;
        row.stats = reference[c];
        for (size_t ti = 0; ti < options.threads.size(); ++ti) {
            row.encode_s.push_back(median(times[c].enc[ti]));
            row.open_s.push_back(median(times[c].open[ti]));
            row.decode_s.push_back(median(times[c].dec[ti]));
        }
        b.rows.push_back(std::move(row));
    }
    return b;
}

nlohmann::json codec_bench_json(const CodecBench& b) {
    nlohmann::json rows = nlohmann::json::array();
    for (const CodecBenchRow& row : b.rows) {
        const EncodeStats& st = row.stats;
        nlohmann::json j;
        j["mode"] = mode_name(row.keep);
        j["entropy"] = row.entropy == EntropyStage::kZstd ? "zstd" : "model";
        j["keep_percent"] = row.keep == 0 ? nlohmann::json(nullptr) : nlohmann::json(row.keep);
        j["file_bytes"] = st.file_bytes;
        j["ratio"] = compression_ratio(double(st.original_bytes), double(st.file_bytes));
        j["bits_per_voxel"] = bits_per_voxel(double(st.file_bytes), b.dims.count());
        j["snr_db"] = json_number(st.error.snr_db);
        j["psnr_db"] = json_number(st.error.psnr_db);
        j["rmse"] = st.error.rmse;
        j["max_abs_error"] = st.error.max_abs_error;
        for (size_t ti = 0; ti < b.options.threads.size(); ++ti) {
            const std::string t = std::to_string(b.options.threads[ti]) + "t";
            j["encode_s_" + t] = row.encode_s[ti];
            j["open_s_" + t] = row.open_s[ti];
            j["decode_s_" + t] = row.decode_s[ti];
        }
        rows.push_back(j);
    }
    nlohmann::json j;
    j["input"] = b.input;
    j["dims"] = {b.dims.x, b.dims.y, b.dims.z};
    j["type"] = voxel_type_name(b.type);
    j["original_bytes"] = b.original_bytes;
    j["repeat"] = b.options.repeat;
    j["rows"] = rows;
    return j;
}

std::string codec_bench_table(const CodecBench& b) {
    const double mb = double(b.original_bytes) / 1e6;
    std::string o =
        strf("%s: %s, %.2f MB; medians of %d runs; speeds in MB/s of original voxels\n\n",
             b.input.c_str(), volume_shape(b.dims, b.type).c_str(), mb, b.options.repeat);
    o += "| mode | bytes | ratio | bits/voxel | SNR dB | PSNR dB | RMSE | max err |";
    for (int t : b.options.threads) o += strf(" encode %dT | open+decode %dT | decode %dT |", t, t, t);
    o += "\n|---|---:|---:|---:|---:|---:|---:|---:|";
    for (size_t i = 0; i < b.options.threads.size(); ++i) o += "---:|---:|---:|";
    o += "\n";
    for (const CodecBenchRow& row : b.rows) {
        const EncodeStats& st = row.stats;
        std::string mode = mode_name(row.keep);
        if (b.options.entropies.size() > 1) mode += row.entropy == EntropyStage::kZstd ? ", zstd" : ", model";
        o += strf("| %s | %llu | %s | %s | %s | %s | %s | %s |", mode.c_str(),
                  (unsigned long long)st.file_bytes,
                  format_number(compression_ratio(double(st.original_bytes), double(st.file_bytes)), "%.2f")
                      .c_str(),
                  format_number(bits_per_voxel(double(st.file_bytes), b.dims.count()), "%.3f").c_str(),
                  format_number(st.error.snr_db, "%.2f").c_str(),
                  format_number(st.error.psnr_db, "%.2f").c_str(),
                  format_number(st.error.rmse, "%.3f").c_str(),
                  format_number(st.error.max_abs_error, "%.0f").c_str());
        for (size_t ti = 0; ti < b.options.threads.size(); ++ti)
            o += strf(" %.0f | %.0f | %.0f |", mb / row.encode_s[ti],
                      mb / (row.open_s[ti] + row.decode_s[ti]), mb / row.decode_s[ti]);
        o += "\n";
    }
    return o;
}

}  // namespace wvol::eval
