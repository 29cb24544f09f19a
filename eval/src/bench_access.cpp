#include "wvol/eval/bench_access.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

#include "wvol/eval/format.h"
#include "wvol/eval/peers.h"
#include "wvol/eval/timing.h"
#include "wvol/wvol.h"

#ifdef WVOL_HAVE_ZFP
#include <zfp/constarray3.hpp>
#endif

namespace wvol::eval {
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
                std::memcpy(buf + 16 * z + 4 * y, raw + (uint64_t(z0 + z) * d.y + y0 + y) * d.x + x0,
                            nx * sizeof(T));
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

// The random fetch sequence every contender reads (a 64-bit LCG, the same on every machine).
std::vector<Xyz> random_voxels(const Dims& d, uint64_t fetches) {
    std::vector<Xyz> idx(fetches);
    uint64_t state = 0x2545F4914F6CDD1Dull;
    for (auto& p : idx) {
        state = state * 6364136223846793005ull + 1442695040888963407ull;
        p = {uint32_t((state >> 11) % d.x), uint32_t((state >> 27) % d.y), uint32_t((state >> 43) % d.z)};
    }
    return idx;
}

// Every cell, and the "skin" cells: those whose original value range crosses the iso value.
template <class T>
void list_cells(const T* raw, const Dims& d, double iso, std::vector<Xyz>& all, std::vector<Xyz>& skin) {
    const Dims cg{(d.x + 3) / 4, (d.y + 3) / 4, (d.z + 3) / 4};
    all.reserve(cg.count());
    for (uint32_t cz = 0; cz < cg.z; ++cz)
        for (uint32_t cy = 0; cy < cg.y; ++cy)
            for (uint32_t cx = 0; cx < cg.x; ++cx) {
                all.push_back({cx, cy, cz});
                double mn = INFINITY, mx = -INFINITY;
                for (uint32_t z = 4 * cz; z < std::min(d.z, 4 * cz + 4); ++z)
                    for (uint32_t y = 4 * cy; y < std::min(d.y, 4 * cy + 4); ++y)
                        for (uint32_t x = 4 * cx; x < std::min(d.x, 4 * cx + 4); ++x) {
                            double v = double(raw[(uint64_t(z) * d.y + y) * d.x + x]);
                            mn = std::min(mn, v);
                            mx = std::max(mx, v);
                        }
                if (mn <= iso && iso <= mx) skin.push_back({cx, cy, cz});
            }
}

Status encode_contenders(const io::Volume& vol, const std::vector<double>& keeps,
                         std::vector<AccessContender>& wv, std::vector<CompressedVolume>& vols) {
    for (double k : keeps) {
        EncodeOptions opt;
        opt.keep_percent = k;
        auto e = encode(vol.view(), opt);
        if (!e.ok()) return e.status();
        auto cv = CompressedVolume::from_bytes(e->bytes.data(), e->bytes.size());
        if (!cv.ok()) return cv.status();
        vols.push_back(std::move(cv).value());
        AccessContender c;
        c.name = "wvol_" + format_number(k);
        c.keep = k;
        c.bytes = e->bytes.size();
        c.rmse = e->stats.error.rmse;
        wv.push_back(std::move(c));
    }
    return Status::Ok();
}

#ifdef WVOL_HAVE_ZFP
using ZfpArray = zfp::const_array3<float>;

// Fixed-accuracy zfp at the tolerance whose RMSE matches wvol's: RMSE grows about linearly
// with the tolerance, so a few secant steps in log space converge.
std::unique_ptr<ZfpArray> match_zfp(const AccessContender& w, const Dims& d,
                                    const std::vector<float>& as_float, std::vector<float>& back,
                                    AccessContender& c) {
    VolumeView original, decoded;
    original.type = decoded.type = VoxelType::kF32;
    original.dims = decoded.dims = d;
    original.data = as_float.data();
    decoded.data = back.data();
    double tol = 4 * w.rmse, best_gap = INFINITY;
    std::unique_ptr<ZfpArray> best;
    for (int it = 0; it < 7; ++it) {
        auto a = std::make_unique<ZfpArray>(d.x, d.y, d.z, zfp_config_accuracy(tol), as_float.data());
        a->get(back.data());
        const double r = compare_volumes(original, decoded).rmse;
        const double gap = std::fabs(std::log(r / w.rmse));
        if (gap < best_gap) {
            best_gap = gap;
            best = std::move(a);
            c.tolerance = tol;
            c.rmse = r;
        }
        if (gap < 0.01) break;
        tol *= w.rmse / r;
    }
    c.name = "zfp_" + format_number(w.keep);
    c.keep = w.keep;
    c.bytes = best->compressed_size();
    return best;
}
#endif

template <class T>
struct Run {
    explicit Run(const io::Volume& v) : vol(v) {}

    const io::Volume& vol;
    const T* raw = reinterpret_cast<const T*>(vol.data.data());
    std::vector<Xyz> idx, all_cells, skin_cells;
    std::vector<CompressedVolume> vols;
#ifdef WVOL_HAVE_ZFP
    std::vector<std::unique_ptr<ZfpArray>> zarrays;
    std::vector<float> back;
#endif

    void match_all_zfp(AccessBench& b) {
#ifdef WVOL_HAVE_ZFP
        const uint64_t n = vol.dims.count();
        std::vector<float> as_float(raw, raw + n);
        back.resize(n);
        for (const AccessContender& w : b.wvol) {
            AccessContender c;
            zarrays.push_back(match_zfp(w, vol.dims, as_float, back, c));
            b.zfp.push_back(std::move(c));
        }
#else
        (void)b;
#endif
    }

    void time_random(AccessBench& b, std::vector<double>& gathered) {
        b.raw_random_s.push_back(time_raw_random(raw, vol.dims, idx));
        for (size_t i = 0; i < b.wvol.size(); ++i) {
            b.wvol[i].random_s.push_back(time_wvol_random(vols[i], idx));
            b.wvol[i].gather_s.push_back(time_wvol_gather(vols[i], idx, gathered));
#ifdef WVOL_HAVE_ZFP
            auto t0 = now();
            double sum = 0;
            const auto& a = *zarrays[i];
            for (const Xyz& p : idx) sum += a(p.x, p.y, p.z);
            g_sink = sum;
            b.zfp[i].random_s.push_back(seconds_since(t0));
#endif
        }
    }

    void time_cells_and_decodes(AccessBench& b, std::vector<uint8_t>& out) {
        b.raw_all_s.push_back(time_raw_cells(raw, vol.dims, all_cells));
        b.raw_skin_s.push_back(time_raw_cells(raw, vol.dims, skin_cells));
        for (size_t i = 0; i < b.wvol.size(); ++i) {
            b.wvol[i].cells_all_s.push_back(time_wvol_cells<T>(vols[i], all_cells));
            b.wvol[i].cells_skin_s.push_back(time_wvol_cells<T>(vols[i], skin_cells));
            auto t0 = now();
            (void)vols[i].decode(out.data(), out.size(), 1);
            b.wvol[i].decode_1t_s.push_back(seconds_since(t0));
            t0 = now();
            (void)vols[i].decode(out.data(), out.size(), 0);
            b.wvol[i].decode_all_s.push_back(seconds_since(t0));
#ifdef WVOL_HAVE_ZFP
            t0 = now();
            zarrays[i]->get(back.data());
            b.zfp[i].decode_1t_s.push_back(seconds_since(t0));
#endif
        }
    }

    Status run(AccessBench& b) {
        idx = random_voxels(vol.dims, b.options.fetches);
        list_cells(raw, vol.dims, b.options.iso, all_cells, skin_cells);
        b.cells_all = all_cells.size();
        b.cells_skin = skin_cells.size();
        WVOL_RETURN_IF_ERROR(encode_contenders(vol, b.options.keeps, b.wvol, vols));
        match_all_zfp(b);
        std::vector<double> gathered(idx.size());
        std::vector<uint8_t> out(vol.dims.count() * sizeof(T));
        for (int r = 0; r < b.options.repeat; ++r) {
            time_random(b, gathered);
            time_cells_and_decodes(b, out);
        }
        return Status::Ok();
    }
};

template <class T>
Status run_as(const io::Volume& vol, AccessBench& b) {
    Run<T> r(vol);
    return r.run(b);
}

// Speed-ups against the raw array: " 12.3 (1.45x) |" per contender.
std::string timed_cells(const std::vector<AccessContender>& cs, std::vector<double> AccessContender::*s,
                        double raw, double scale, const char* fmt) {
    std::string o;
    for (const auto& c : cs) o += strf(fmt, median(c.*s) * scale, median(c.*s) / raw);
    return o;
}

}  // namespace

Result<AccessBench> run_access_bench(const io::Volume& volume, const std::string& input,
                                     const AccessBenchOptions& options) {
    AccessBench b;
    b.input = input;
    b.dims = volume.dims;
    b.type = volume.type;
    b.options = options;
    Status s;
    switch (volume.type) {
        case VoxelType::kU8:
            s = run_as<uint8_t>(volume, b);
            break;
        case VoxelType::kI16:
            s = run_as<int16_t>(volume, b);
            break;
        case VoxelType::kU16:
            s = run_as<uint16_t>(volume, b);
            break;
        case VoxelType::kF32:
            s = run_as<float>(volume, b);
            break;
    }
    if (!s.ok()) return s;
    return b;
}

nlohmann::json access_bench_json(const AccessBench& b) {
    const double ns = 1e9 / double(b.options.fetches);
    const double gb =
        double(b.dims.count()) * double(voxel_size(b.type)) / 1e9;  // output in the volume's own type
    nlohmann::json j;
    j["input"] = b.input;
    j["dims"] = {b.dims.x, b.dims.y, b.dims.z};
    j["type"] = voxel_type_name(b.type);
    j["repeat"] = b.options.repeat;
    j["fetches"] = b.options.fetches;
    j["cells_all"] = b.cells_all;
    j["cells_skin"] = b.cells_skin;
    j["iso"] = b.options.iso;
    j["zfp_available"] = !b.zfp.empty() || b.options.keeps.empty();
    j["random_voxel_ns"]["raw"] = median(b.raw_random_s) * ns;
    j["cellwise_all_s"]["raw"] = median(b.raw_all_s);
    j["cellwise_skin_s"]["raw"] = median(b.raw_skin_s);
    for (const auto& c : b.wvol) {
        j["random_voxel_ns"][c.name] = median(c.random_s) * ns;
        j["random_voxel_gather_ns"][c.name] = median(c.gather_s) * ns;
        j["cellwise_all_s"][c.name] = median(c.cells_all_s);
        j["cellwise_skin_s"][c.name] = median(c.cells_skin_s);
        j["decode_gbps"][c.name + "_1t"] = gb / median(c.decode_1t_s);
        j["decode_gbps"][c.name + "_all"] = gb / median(c.decode_all_s);
        j["bytes"][c.name] = c.bytes;
        j["rmse"][c.name] = c.rmse;
    }
    for (const auto& c : b.zfp) {
        j["random_voxel_ns"][c.name] = median(c.random_s) * ns;
        j["decode_gbps"][c.name + "_1t"] = gb / median(c.decode_1t_s);
        j["bytes"][c.name] = c.bytes;
        j["rmse"][c.name] = c.rmse;
        j["zfp_tolerance"][c.name] = c.tolerance;
    }
    return j;
}

std::string access_bench_table(const AccessBench& b) {
    const double ns = 1e9 / double(b.options.fetches);
    const size_t vs = voxel_size(b.type);
    const double gb = double(b.dims.count()) * double(vs) / 1e9;
    std::string zfp_blank;  // the zfp columns of the rows zfp has no figure for
    for (size_t i = 0; i < b.zfp.size(); ++i) zfp_blank += " |";
    const double raw_random = median(b.raw_random_s), raw_all = median(b.raw_all_s),
                 raw_skin = median(b.raw_skin_s);
    std::string o =
        strf("%s: %s; medians of %d runs; %llu random fetches; %llu cells, %llu crossing %g\n\n",
             b.input.c_str(), volume_shape(b.dims, b.type).c_str(), b.options.repeat,
             (unsigned long long)b.options.fetches, (unsigned long long)b.cells_all,
             (unsigned long long)b.cells_skin, b.options.iso);
    o += "| | uncompressed |";
    for (const auto& c : b.wvol) o += strf(" wvol %g%% |", c.keep);
    for (const auto& c : b.zfp) o += strf(" zfp @ RMSE of %g%% |", c.keep);
    o += "\n|---|---:|";
    for (size_t i = 0; i < b.wvol.size() + b.zfp.size(); ++i) o += "---:|";
    o += strf("\n| size (bytes) | %llu |", (unsigned long long)(b.dims.count() * vs));
    for (const auto& c : b.wvol) o += strf(" %llu |", (unsigned long long)c.bytes);
    for (const auto& c : b.zfp) o += strf(" %llu |", (unsigned long long)c.bytes);
    o += "\n| RMSE | 0 |";
    for (const auto& c : b.wvol) o += strf(" %.3f |", c.rmse);
    for (const auto& c : b.zfp) o += strf(" %.3f (tol %.3g) |", c.rmse, c.tolerance);
    o += strf("\n| pure random (ns/voxel) | %.1f |", raw_random * ns);
    o += timed_cells(b.wvol, &AccessContender::random_s, raw_random, ns, " %.1f (%.2fx) |");
    o += timed_cells(b.zfp, &AccessContender::random_s, raw_random, ns, " %.1f (%.2fx) |");
    o += strf("\n| pure random, voxels() gather (ns/voxel) | %.1f |", raw_random * ns);
    o += timed_cells(b.wvol, &AccessContender::gather_s, raw_random, ns, " %.1f (%.2fx) |") + zfp_blank;
    o += strf("\n| cell-wise, all (s) | %.4f |", raw_all);
    o += timed_cells(b.wvol, &AccessContender::cells_all_s, raw_all, 1, " %.4f (%.2fx) |") + zfp_blank;
    o += strf("\n| cell-wise, skin (s) | %.4f |", raw_skin);
    o += timed_cells(b.wvol, &AccessContender::cells_skin_s, raw_skin, 1, " %.4f (%.2fx) |") + zfp_blank;
    o += "\n| full decode, 1 thread (GB/s) | |";
    for (const auto& c : b.wvol) o += strf(" %.2f |", gb / median(c.decode_1t_s));
    for (const auto& c : b.zfp) o += strf(" %.2f |", gb / median(c.decode_1t_s));
    o += "\n| full decode, all threads (GB/s) | |";
    for (const auto& c : b.wvol) o += strf(" %.2f |", gb / median(c.decode_all_s));
    o += zfp_blank + "\n";
    if (!zfp_available())
        o += "\nzfp: not built in (install libzfp-dev with `scripts/install-deps.sh bench` and reconfigure); "
             "column "
             "skipped\n";
    o += strf("\nGB/s count output bytes of the volume's type (%zu B/voxel) for every contender.\n", vs);
    return o;
}

}  // namespace wvol::eval
