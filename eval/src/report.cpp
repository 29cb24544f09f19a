#include "wvol/eval/report.h"

#include <algorithm>
#include <cmath>

#include "wvol/block_grid.h"
#include "wvol/eval/format.h"

namespace wvol::eval {
namespace {

std::string histogram_text(const ErrorHistogram& h) {
    const size_t bins = h.counts.size();
    uint64_t peak = 0, total = 0;
    for (uint64_t c : h.counts) {
        peak = std::max(peak, c);
        total += c;
    }
    constexpr int kBar = 40;
    std::string o =
        strf("error histogram (decoded - original, %zu bins over +-%s):\n", bins, figure(h.limit).c_str());
    for (size_t b = 0; b < bins; ++b) {
        const double a = -h.limit + 2 * h.limit * double(b) / double(bins);
        const double z = -h.limit + 2 * h.limit * double(b + 1) / double(bins);
        const uint64_t c = h.counts[b];
        int len = peak ? int(std::lround(kBar * double(c) / double(peak))) : 0;
        if (c > 0 && len == 0) len = 1;
        o += strf("  %9s .. %9s |%-*s| %llu (%.2f%%)\n", figure(a, "%+.3g").c_str(), figure(z, "%+.3g").c_str(),
                  kBar, std::string(size_t(len), '#').c_str(), (unsigned long long)c,
                  total ? 100.0 * double(c) / double(total) : 0.0);
    }
    return o;
}

bool has_nonfinite(const Quality& q) {
    return q.nonfinite_original || q.finite_became_nonfinite;
}

std::string slices_text(const FileReport& r) {
    const Quality& q = r.quality;
    std::string line = "slices (original | decoded | error, grey " + figure(q.original_min) + ".." +
                       figure(q.original_max) + ", error blue - white 0 red +" +
                       (has_nonfinite(q) ? ", NaN/Inf magenta" : "") + "):";
    for (const Slice& sl : r.slices)
        line += strf(" %s %c=%u +-%s;", sl.path.c_str(), slice_fixed_axis(sl.plane), sl.index,
                     figure(sl.error_scale).c_str());
    line.pop_back();
    return line + "\n";
}

}  // namespace

std::string file_report_text(const FileReport& r) {
    const Quality& q = r.quality;
    const uint32_t* wb = q.worst_block;
    std::string o;
    o += strf("original:    %s (%s, %s)\n", r.original.c_str(), volume_shape(r.dims, r.type).c_str(),
              human_bytes(double(r.original_bytes)).c_str());
    o += strf("file:        %s (%s, %s)\n", r.file.c_str(),
              r.lossless ? "lossless" : strf("lossy, keep %g%%", r.keep_percent).c_str(),
              human_bytes(double(r.file_bytes)).c_str());
    o += strf("ratio:       %.2f:1, %.3f bits/voxel\n",
              compression_ratio(double(r.original_bytes), double(r.file_bytes)),
              bits_per_voxel(double(r.file_bytes), r.dims.count()));
    o += "RMSE:        " + figure(q.rmse) + "\n";
    o += "max error:   " + figure(q.max_abs_error) + "\n";
    o += "mean error:  " + figure(q.mean_error) + "\n";
    o += "PSNR:        " + figure(q.psnr_db, "%.2f") +
         " dB (peak = original max - min = " + figure(q.original_max - q.original_min) + ")\n";
    o += "SNR:         " + figure(q.snr_db, "%.2f") + " dB (original variance / MSE)\n";
    o += strf("worst block: (%u, %u, %u), voxels from (%u, %u, %u): max error %s, RMSE %s\n", wb[0], wb[1],
              wb[2], kBlockEdge * wb[0], kBlockEdge * wb[1], kBlockEdge * wb[2],
              figure(q.worst_block_max_error).c_str(), figure(q.worst_block_rmse).c_str());
    if (has_nonfinite(q))
        o += strf(
            "non-finite:  %llu original voxels are NaN/Inf (%llu kept, %llu lost); %llu finite voxels "
            "decoded "
            "to NaN/Inf\n",
            (unsigned long long)q.nonfinite_original, (unsigned long long)q.nonfinite_kept,
            (unsigned long long)(q.nonfinite_original - q.nonfinite_kept),
            (unsigned long long)q.finite_became_nonfinite);
    o += histogram_text(q.histogram);
    if (!r.slices.empty()) o += slices_text(r);
    return o;
}

nlohmann::json file_report_json(const FileReport& r) {
    const Quality& q = r.quality;
    const uint32_t* wb = q.worst_block;
    nlohmann::json j;
    j["original"] = r.original;
    j["file"] = r.file;
    j["dims"] = {r.dims.x, r.dims.y, r.dims.z};
    j["type"] = voxel_type_name(r.type);
    j["spacing"] = {r.spacing[0], r.spacing[1], r.spacing[2]};
    j["lossless"] = r.lossless;
    j["keep_percent"] = r.lossless ? nlohmann::json(nullptr) : nlohmann::json(r.keep_percent);
    j["original_bytes"] = r.original_bytes;
    j["file_bytes"] = r.file_bytes;
    j["ratio"] = compression_ratio(double(r.original_bytes), double(r.file_bytes));
    j["bits_per_voxel"] = bits_per_voxel(double(r.file_bytes), r.dims.count());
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
                        {"origin", {kBlockEdge * wb[0], kBlockEdge * wb[1], kBlockEdge * wb[2]}},
                        {"max_abs_error", json_number(q.worst_block_max_error)},
                        {"rmse", json_number(q.worst_block_rmse)}};
    j["nonfinite"] = {{"original", q.nonfinite_original},
                      {"kept", q.nonfinite_kept},
                      {"lost", q.nonfinite_original - q.nonfinite_kept},
                      {"finite_became_nonfinite", q.finite_became_nonfinite}};
    if (!r.slices.empty()) {
        j["slices"] = nlohmann::json::array();
        for (const Slice& sl : r.slices)
            j["slices"].push_back({{"plane", slice_plane_name(sl.plane)},
                                   {"axis", std::string(1, slice_fixed_axis(sl.plane))},
                                   {"index", sl.index},
                                   {"file", sl.path},
                                   {"width", sl.width},
                                   {"height", sl.height},
                                   {"error_scale", sl.error_scale}});
    }
    return j;
}

}  // namespace wvol::eval
