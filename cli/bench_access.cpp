// `wvol bench access`: the paper's Table 2 measured side by side in one process: random
// voxel fetches, cell-wise decoding of all cells and of the cells that cross an iso
// value, and full decodes, for the raw array, wvol at each keep, and zfp's read-only
// compressed array at the same RMSE.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <sstream>

#include "app.h"
#include "bench_util.h"
#include "commands.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

#ifdef WVOL_HAVE_ZFP
#include <zfp/constarray3.hpp>
#endif

namespace wvol::cli {
namespace {

struct Xyz {
    uint32_t x, y, z;
};
static_assert(sizeof(Xyz) == 12, "voxels() reads packed x, y, z triples");

// Keeps a result alive so the compiler cannot drop the loop that made it.
volatile double g_sink;

template <class T>
double time_raw_random(const T* raw, const Dims& d, const std::vector<Xyz>& idx) {
    auto t0 = now();
    double sum = 0;
    for (const Xyz& p : idx) sum += double(raw[(uint64_t(p.z) * d.y + p.y) * d.x + p.x]);
    g_sink = sum;
    return seconds_since(t0);
}

double time_wvol_random(const CompressedVolume& cv, const std::vector<Xyz>& idx) {
    auto t0 = now();
    double sum = 0;
    for (const Xyz& p : idx) sum += cv.voxel(p.x, p.y, p.z);
    g_sink = sum;
    return seconds_since(t0);
}

double time_wvol_gather(const CompressedVolume& cv, const std::vector<Xyz>& idx, std::vector<double>& out) {
    auto t0 = now();
    cv.voxels(&idx[0].x, idx.size(), out.data());
    double sum = 0;
    for (double v : out) sum += v;
    g_sink = sum;
    return seconds_since(t0);
}

// Copies cells out of the raw array, as a renderer reading uncompressed data would.
template <class T>
double time_raw_cells(const T* raw, const Dims& d, const std::vector<Xyz>& cells) {
    auto t0 = now();
    T buf[64];
    double sum = 0;
    for (const Xyz& c : cells) {
        const uint32_t x0 = 4 * c.x, y0 = 4 * c.y, z0 = 4 * c.z;
        const uint32_t nx = std::min(4u, d.x - x0), ny = std::min(4u, d.y - y0), nz = std::min(4u, d.z - z0);
        for (uint32_t z = 0; z < nz; ++z)
            for (uint32_t y = 0; y < ny; ++y)
                std::memcpy(buf + 16 * z + 4 * y, raw + (uint64_t(z0 + z) * d.y + y0 + y) * d.x + x0, nx * sizeof(T));
        sum += double(buf[0]) + double(buf[63]);
    }
    g_sink = sum;
    return seconds_since(t0);
}

template <class T>
double time_wvol_cells(const CompressedVolume& cv, const std::vector<Xyz>& cells) {
    auto t0 = now();
    T buf[64];
    double sum = 0;
    for (const Xyz& c : cells) {
        cv.cell(c.x, c.y, c.z, buf);
        sum += double(buf[0]) + double(buf[63]);
    }
    g_sink = sum;
    return seconds_since(t0);
}

double rmse_of(const std::vector<float>& a, const std::vector<float>& b) {
    double s = 0;
    for (size_t i = 0; i < a.size(); ++i) {
        double e = double(a[i]) - double(b[i]);
        s += e * e;
    }
    return std::sqrt(s / double(a.size()));
}

struct Contender {
    std::string name;      // wvol_7, zfp_7
    double keep = 0;
    uint64_t bytes = 0;
    double rmse = 0;
    double tolerance = 0;  // zfp
    std::vector<double> random_s, gather_s, cells_all_s, cells_skin_s, decode_1t_s, decode_all_s;
};

template <class T>
int run(const std::string& tool, const std::string& input, const io::Volume& vol, const std::vector<double>& keeps,
        int repeat, double iso, uint64_t fetches, bool json) {
    const Dims d = vol.dims;
    const T* raw = reinterpret_cast<const T*>(vol.data.data());
    const uint64_t n = d.count();

    // Index sequences shared by every contender.
    std::vector<Xyz> idx(fetches);
    uint64_t state = 0x2545F4914F6CDD1Dull;
    for (auto& p : idx) {
        state = state * 6364136223846793005ull + 1442695040888963407ull;
        p = {uint32_t((state >> 11) % d.x), uint32_t((state >> 27) % d.y), uint32_t((state >> 43) % d.z)};
    }
    const Dims cg{(d.x + 3) / 4, (d.y + 3) / 4, (d.z + 3) / 4};
    std::vector<Xyz> all_cells, skin_cells;
    all_cells.reserve(cg.count());
    for (uint32_t cz = 0; cz < cg.z; ++cz)
        for (uint32_t cy = 0; cy < cg.y; ++cy)
            for (uint32_t cx = 0; cx < cg.x; ++cx) {
                all_cells.push_back({cx, cy, cz});
                // "Skin" cells: the original's value range crosses the iso value.
                double mn = INFINITY, mx = -INFINITY;
                for (uint32_t z = 4 * cz; z < std::min(d.z, 4 * cz + 4); ++z)
                    for (uint32_t y = 4 * cy; y < std::min(d.y, 4 * cy + 4); ++y)
                        for (uint32_t x = 4 * cx; x < std::min(d.x, 4 * cx + 4); ++x) {
                            double v = double(raw[(uint64_t(z) * d.y + y) * d.x + x]);
                            mn = std::min(mn, v);
                            mx = std::max(mx, v);
                        }
                if (mn <= iso && iso <= mx) skin_cells.push_back({cx, cy, cz});
            }

    std::vector<Contender> wv, zf;
    std::vector<CompressedVolume> vols;
    for (double k : keeps) {
        EncodeOptions opt;
        opt.keep_percent = k;
        auto e = encode(vol.view(), opt);
        if (!e.ok()) return report_error(tool, input, e.status());
        auto cv = CompressedVolume::from_bytes(e->bytes.data(), e->bytes.size());
        if (!cv.ok()) return report_error(tool, input, cv.status());
        vols.push_back(std::move(cv).value());
        Contender c;
        c.name = "wvol_" + format_number(k);
        c.keep = k;
        c.bytes = e->bytes.size();
        c.rmse = e->stats.error.rmse;
        wv.push_back(std::move(c));
    }

#ifdef WVOL_HAVE_ZFP
    std::vector<float> as_float(raw, raw + n);
    std::vector<float> back(n);
    std::vector<std::unique_ptr<zfp::const_array3<float>>> zarrays;
    for (const Contender& w : wv) {
        // Fixed-accuracy zfp at the tolerance whose RMSE matches wvol's: RMSE grows about
        // linearly with the tolerance, so a few secant steps in log space converge.
        double tol = 4 * w.rmse, best_gap = INFINITY;
        std::unique_ptr<zfp::const_array3<float>> best;
        double best_tol = tol, best_rmse = 0;
        for (int it = 0; it < 7; ++it) {
            auto a = std::make_unique<zfp::const_array3<float>>(d.x, d.y, d.z, zfp_config_accuracy(tol), as_float.data());
            a->get(back.data());
            double r = rmse_of(as_float, back);
            double gap = std::fabs(std::log(r / w.rmse));
            if (gap < best_gap) {
                best_gap = gap;
                best = std::move(a);
                best_tol = tol;
                best_rmse = r;
            }
            if (gap < 0.01) break;
            tol *= w.rmse / r;
        }
        Contender c;
        c.name = "zfp_" + format_number(w.keep);
        c.keep = w.keep;
        c.bytes = best->compressed_size();
        c.rmse = best_rmse;
        c.tolerance = best_tol;
        zf.push_back(std::move(c));
        zarrays.push_back(std::move(best));
    }
#endif

    std::vector<double> raw_random, raw_all, raw_skin;
    std::vector<double> gathered(idx.size());
    std::vector<uint8_t> out(n * sizeof(T));
    for (int r = 0; r < repeat; ++r) {
        raw_random.push_back(time_raw_random(raw, d, idx));
        for (size_t i = 0; i < wv.size(); ++i) {
            wv[i].random_s.push_back(time_wvol_random(vols[i], idx));
            wv[i].gather_s.push_back(time_wvol_gather(vols[i], idx, gathered));
#ifdef WVOL_HAVE_ZFP
            auto t0 = now();
            double sum = 0;
            const auto& a = *zarrays[i];
            for (const Xyz& p : idx) sum += a(p.x, p.y, p.z);
            g_sink = sum;
            zf[i].random_s.push_back(seconds_since(t0));
#endif
        }
        raw_all.push_back(time_raw_cells(raw, d, all_cells));
        raw_skin.push_back(time_raw_cells(raw, d, skin_cells));
        for (size_t i = 0; i < wv.size(); ++i) {
            wv[i].cells_all_s.push_back(time_wvol_cells<T>(vols[i], all_cells));
            wv[i].cells_skin_s.push_back(time_wvol_cells<T>(vols[i], skin_cells));
            auto t0 = now();
            (void)vols[i].decode(out.data(), out.size(), 1);
            wv[i].decode_1t_s.push_back(seconds_since(t0));
            t0 = now();
            (void)vols[i].decode(out.data(), out.size(), 0);
            wv[i].decode_all_s.push_back(seconds_since(t0));
#ifdef WVOL_HAVE_ZFP
            t0 = now();
            zarrays[i]->get(back.data());
            zf[i].decode_1t_s.push_back(seconds_since(t0));
#endif
        }
    }

    const double ns = 1e9 / double(fetches);
    const double gb = double(n) * sizeof(T) / 1e9;  // output in the volume's own type
    if (json) {
        nlohmann::json j;
        j["input"] = input;
        j["dims"] = {d.x, d.y, d.z};
        j["type"] = voxel_type_name(vol.type);
        j["repeat"] = repeat;
        j["fetches"] = fetches;
        j["cells_all"] = all_cells.size();
        j["cells_skin"] = skin_cells.size();
        j["iso"] = iso;
        j["zfp_available"] = !zf.empty() || keeps.empty();
        j["random_voxel_ns"]["raw"] = median(raw_random) * ns;
        j["cellwise_all_s"]["raw"] = median(raw_all);
        j["cellwise_skin_s"]["raw"] = median(raw_skin);
        for (const auto& c : wv) {
            j["random_voxel_ns"][c.name] = median(c.random_s) * ns;
            j["random_voxel_gather_ns"][c.name] = median(c.gather_s) * ns;
            j["cellwise_all_s"][c.name] = median(c.cells_all_s);
            j["cellwise_skin_s"][c.name] = median(c.cells_skin_s);
            j["decode_gbps"][c.name + "_1t"] = gb / median(c.decode_1t_s);
            j["decode_gbps"][c.name + "_all"] = gb / median(c.decode_all_s);
            j["bytes"][c.name] = c.bytes;
            j["rmse"][c.name] = c.rmse;
        }
        for (const auto& c : zf) {
            j["random_voxel_ns"][c.name] = median(c.random_s) * ns;
            j["decode_gbps"][c.name + "_1t"] = gb / median(c.decode_1t_s);
            j["bytes"][c.name] = c.bytes;
            j["rmse"][c.name] = c.rmse;
            j["zfp_tolerance"][c.name] = c.tolerance;
        }
        std::cout << j.dump(2) << std::endl;
        return kExitOk;
    }

    std::printf("%s: %ux%ux%u %s; medians of %d runs; %llu random fetches; %zu cells, %zu crossing %g\n\n",
                input.c_str(), d.x, d.y, d.z, voxel_type_name(vol.type), repeat, (unsigned long long)fetches,
                all_cells.size(), skin_cells.size(), iso);
    std::printf("| | uncompressed |");
    for (const auto& c : wv) std::printf(" wvol %g%% |", c.keep);
    for (const auto& c : zf) std::printf(" zfp @ RMSE of %g%% |", c.keep);
    std::printf("\n|---|---:|");
    for (size_t i = 0; i < wv.size() + zf.size(); ++i) std::printf("---:|");
    std::printf("\n| size (bytes) | %llu |", (unsigned long long)(n * sizeof(T)));
    for (const auto& c : wv) std::printf(" %llu |", (unsigned long long)c.bytes);
    for (const auto& c : zf) std::printf(" %llu |", (unsigned long long)c.bytes);
    std::printf("\n| RMSE | 0 |");
    for (const auto& c : wv) std::printf(" %.3f |", c.rmse);
    for (const auto& c : zf) std::printf(" %.3f (tol %.3g) |", c.rmse, c.tolerance);
    std::printf("\n| pure random (ns/voxel) | %.1f |", median(raw_random) * ns);
    for (const auto& c : wv) std::printf(" %.1f (%.2fx) |", median(c.random_s) * ns, median(c.random_s) / median(raw_random));
    for (const auto& c : zf) std::printf(" %.1f (%.2fx) |", median(c.random_s) * ns, median(c.random_s) / median(raw_random));
    std::printf("\n| pure random, voxels() gather (ns/voxel) | %.1f |", median(raw_random) * ns);
    for (const auto& c : wv) std::printf(" %.1f (%.2fx) |", median(c.gather_s) * ns, median(c.gather_s) / median(raw_random));
    for (size_t i = 0; i < zf.size(); ++i) std::printf(" |");
    std::printf("\n| cell-wise, all (s) | %.4f |", median(raw_all));
    for (const auto& c : wv) std::printf(" %.4f (%.2fx) |", median(c.cells_all_s), median(c.cells_all_s) / median(raw_all));
    for (size_t i = 0; i < zf.size(); ++i) std::printf(" |");
    std::printf("\n| cell-wise, skin (s) | %.4f |", median(raw_skin));
    for (const auto& c : wv) std::printf(" %.4f (%.2fx) |", median(c.cells_skin_s), median(c.cells_skin_s) / median(raw_skin));
    for (size_t i = 0; i < zf.size(); ++i) std::printf(" |");
    std::printf("\n| full decode, 1 thread (GB/s) | |");
    for (const auto& c : wv) std::printf(" %.2f |", gb / median(c.decode_1t_s));
    for (const auto& c : zf) std::printf(" %.2f |", gb / median(c.decode_1t_s));
    std::printf("\n| full decode, all threads (GB/s) | |");
    for (const auto& c : wv) std::printf(" %.2f |", gb / median(c.decode_all_s));
    for (size_t i = 0; i < zf.size(); ++i) std::printf(" |");
    std::printf("\n");
#ifndef WVOL_HAVE_ZFP
    std::printf("\nzfp: not built in (install libzfp-dev with `scripts/install-deps.sh bench` and reconfigure); column skipped\n");
#endif
    std::printf("\nGB/s count output bytes of the volume's type (%zu B/voxel) for every contender.\n", sizeof(T));
    return kExitOk;
}

}  // namespace

int bench_access(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{"Random-access benchmark (the paper's Table 2): raw array, wvol at each keep, zfp at equal RMSE.", tool};
    std::string input, keeps = "3,5,7,10";
    int repeat = 5;
    double iso = -500;
    uint64_t fetches = 1000000;
    bool json = false;
    app.add_option("INPUT", input, "original volume (.nrrd/.nhdr)")->required();
    app.add_option("--keep", keeps, "comma-separated keep percentages (default 3,5,7,10)");
    app.add_option("--repeat", repeat, "repetitions, medians reported (default 5)")->check(CLI::Range(1, 100));
    app.add_option("--iso", iso, "threshold that 'skin' cells cross (default -500 HU)");
    app.add_option("--fetches", fetches, "random voxel fetches per run (default 1000000)")->check(CLI::Range(1, 100000000));
    app.add_flag("--json", json, "print JSON instead of a table");
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    auto k = parse_number_list(keeps);
    if (!k) {
        report_error(tool, "", "--keep takes numbers separated by commas");
        return kExitUsage;
    }
    auto vol = io::read_volume(input, std::nullopt);
    if (!vol.ok()) return report_error(tool, input, vol.status());
    switch (vol->type) {
        case VoxelType::kU8: return run<uint8_t>(tool, input, *vol, *k, repeat, iso, fetches, json);
        case VoxelType::kI16: return run<int16_t>(tool, input, *vol, *k, repeat, iso, fetches, json);
        case VoxelType::kU16: return run<uint16_t>(tool, input, *vol, *k, repeat, iso, fetches, json);
        case VoxelType::kF32: return run<float>(tool, input, *vol, *k, repeat, iso, fetches, json);
    }
    return kExitData;
}

}  // namespace wvol::cli
