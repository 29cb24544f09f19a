// `wvol bench codec`: ratio, quality and speed of each keep and of lossless, with
// medians over repetitions and the configurations interleaved so that drift on a noisy
// machine hits all of them alike.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "app.h"
#include "bench_util.h"
#include "commands.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::cli {

int bench_access(int argc, char** argv);
int bench_render(int argc, char** argv);
int bench_mpi_model(int argc, char** argv);
int bench_lod(int argc, char** argv);
int bench_scene(int argc, char** argv);

namespace {

struct Config {
    double keep = 0;  // 0: lossless
    std::string name() const {
        if (keep == 0) return "lossless";
        char b[32];
        std::snprintf(b, sizeof b, "keep %g%%", keep);
        return b;
    }
};

struct Timings {
    std::vector<double> enc[2], open[2], dec[2];
};

int bench_codec(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{"Measure ratio, quality and encode/decode speed of wvol on a volume.", tool};
    std::string input, keeps = "3,5,7,10", threads_list = "1,2";
    int repeat = 5;
    bool lossless = true, json = false;
    app.add_option("INPUT", input, "original volume (.nrrd/.nhdr)")->required();
    app.add_option("--keep", keeps, "comma-separated keep percentages (default 3,5,7,10)");
    app.add_option("--threads", threads_list, "comma-separated thread counts (default 1,2)");
    app.add_option("--repeat", repeat, "repetitions; medians are reported (default 5)")->check(CLI::Range(1, 100));
    app.add_flag("!--no-lossless", lossless, "leave out the lossless row");
    app.add_flag("--json", json, "print JSON instead of a Markdown table");
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;

    auto vol = io::read_volume(input, std::nullopt);
    if (!vol.ok()) return report_error(tool, input, vol.status());
    std::vector<Config> configs;
    auto keep_list = parse_number_list(keeps);
    auto thread_list = parse_number_list(threads_list);
    if (!keep_list || !thread_list) {
        report_error(tool, "", "--keep and --threads take numbers separated by commas");
        return kExitUsage;
    }
    for (double k : *keep_list) configs.push_back({k});
    if (lossless) configs.push_back({0});
    std::vector<int> threads;
    for (double t : *thread_list) threads.push_back(int(t));
    if (threads.empty() || threads.size() > 2) {
        report_error(tool, "", "--threads takes one or two counts");
        return kExitUsage;
    }

    const double mb = double(vol->data.size()) / 1e6;
    std::vector<Encoded> reference(configs.size());
    std::vector<Timings> times(configs.size());
    std::vector<uint8_t> out(vol->data.size());
    for (int r = 0; r < repeat; ++r) {
        for (size_t c = 0; c < configs.size(); ++c) {
            for (size_t ti = 0; ti < threads.size(); ++ti) {
                EncodeOptions opt;
                opt.keep_percent = configs[c].keep;
                opt.lossless = configs[c].keep == 0;
                opt.threads = threads[ti];
                auto enc = encode(vol->view(), opt);
                if (!enc.ok()) return report_error(tool, input, enc.status());
                times[c].enc[ti].push_back(enc->stats.seconds);
                OpenOptions oo;
                oo.cell_ranges = false;  // as wvol-decode opens files
                oo.threads = threads[ti];
                auto t0 = now();
                auto cv = CompressedVolume::from_bytes(enc->bytes.data(), enc->bytes.size(), oo);
                if (!cv.ok()) return report_error(tool, input, cv.status());
                times[c].open[ti].push_back(seconds_since(t0));
                t0 = now();
                Status s = cv->decode(out.data(), out.size(), threads[ti]);
                if (!s.ok()) return report_error(tool, input, s);
                times[c].dec[ti].push_back(seconds_since(t0));
                if (opt.lossless && out != vol->data) return report_error(tool, input, "lossless round trip differs");
                if (r == 0 && ti == 0) reference[c] = std::move(enc).value();
            }
        }
    }

    nlohmann::json rows = nlohmann::json::array();
    for (size_t c = 0; c < configs.size(); ++c) {
        const EncodeStats& st = reference[c].stats;
        nlohmann::json j;
        j["mode"] = configs[c].name();
        j["keep_percent"] = configs[c].keep == 0 ? nlohmann::json(nullptr) : nlohmann::json(configs[c].keep);
        j["file_bytes"] = st.file_bytes;
        j["ratio"] = double(st.original_bytes) / double(st.file_bytes);
        j["bits_per_voxel"] = 8.0 * double(st.file_bytes) / double(vol->dims.count());
        j["snr_db"] = json_number(st.error.snr_db);
        j["psnr_db"] = json_number(st.error.psnr_db);
        j["rmse"] = st.error.rmse;
        j["max_abs_error"] = st.error.max_abs_error;
        for (size_t ti = 0; ti < threads.size(); ++ti) {
            std::string t = std::to_string(threads[ti]) + "t";
            j["encode_s_" + t] = median(times[c].enc[ti]);
            j["open_s_" + t] = median(times[c].open[ti]);
            j["decode_s_" + t] = median(times[c].dec[ti]);
        }
        rows.push_back(j);
    }
    if (json) {
        nlohmann::json j;
        j["input"] = input;
        j["dims"] = {vol->dims.x, vol->dims.y, vol->dims.z};
        j["type"] = voxel_type_name(vol->type);
        j["original_bytes"] = vol->data.size();
        j["repeat"] = repeat;
        j["rows"] = rows;
        std::cout << j.dump(2) << std::endl;
        return kExitOk;
    }
    std::printf("%s: %ux%ux%u %s, %.2f MB; medians of %d runs; speeds in MB/s of original voxels\n\n", input.c_str(),
                vol->dims.x, vol->dims.y, vol->dims.z, voxel_type_name(vol->type), mb, repeat);
    std::printf("| mode | bytes | ratio | bits/voxel | SNR dB | PSNR dB | RMSE | max err |");
    for (int t : threads) std::printf(" encode %dT | open+decode %dT | decode %dT |", t, t, t);
    std::printf("\n|---|---:|---:|---:|---:|---:|---:|---:|");
    for (size_t i = 0; i < threads.size(); ++i) std::printf("---:|---:|---:|");
    std::printf("\n");
    for (size_t c = 0; c < configs.size(); ++c) {
        const auto& j = rows[c];
        auto num = [&](const char* key, const char* fmt) {
            char b[32];
            if (j[key].is_string()) return j[key].get<std::string>();
            std::snprintf(b, sizeof b, fmt, j[key].get<double>());
            return std::string(b);
        };
        std::printf("| %s | %llu | %s | %s | %s | %s | %s | %s |", configs[c].name().c_str(),
                    (unsigned long long)j["file_bytes"].get<uint64_t>(), num("ratio", "%.2f").c_str(),
                    num("bits_per_voxel", "%.3f").c_str(), num("snr_db", "%.2f").c_str(), num("psnr_db", "%.2f").c_str(),
                    num("rmse", "%.3f").c_str(), num("max_abs_error", "%.0f").c_str());
        for (size_t ti = 0; ti < threads.size(); ++ti) {
            double e = median(times[c].enc[ti]), o = median(times[c].open[ti]), d = median(times[c].dec[ti]);
            std::printf(" %.0f | %.0f | %.0f |", mb / e, mb / (o + d), mb / d);
        }
        std::printf("\n");
    }
    return kExitOk;
}

}  // namespace

int cmd_bench(int argc, char** argv) {
    if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
        std::fprintf(argc < 2 ? stderr : stdout, "usage: %s codec|access|render|mpi-model|lod|scene INPUT [options]   (%s codec --help)\n", argv[0], argv[0]);
        return argc < 2 ? kExitUsage : kExitOk;
    }
    std::string sub = argv[1];
    std::string name = std::string(argv[0]) + " " + sub;
    argv[1] = name.data();
    if (sub == "codec") return bench_codec(argc - 1, argv + 1);
    if (sub == "access") return bench_access(argc - 1, argv + 1);
    if (sub == "render") return bench_render(argc - 1, argv + 1);
    if (sub == "mpi-model") return bench_mpi_model(argc - 1, argv + 1);
    if (sub == "lod") return bench_lod(argc - 1, argv + 1);
    if (sub == "scene") return bench_scene(argc - 1, argv + 1);
    std::fprintf(stderr, "%s: unknown benchmark '%s' (have: codec, access, render, mpi-model, lod, scene)\n", argv[0], sub.c_str());
    return kExitUsage;
}

}  // namespace wvol::cli
