// `wvol bench render`: the renderer side by side in one run: wvol from .wvol at several
// keeps, wvol's object-order renderer on the raw volume, the ray-order reference on the
// raw volume, and VTK's vtkFixedPointVolumeRayCastMapper (bench/vtk_render.py) with the
// same camera, transfer function preset, image size, sample distance and shading.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "app.h"
#include "bench_util.h"
#include "commands.h"
#include "wvol/image_io.h"
#include "wvol/render.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::cli {
namespace {

struct Entry {
    Entry(std::string n, std::string t, double k = 0, uint64_t b = 0)
        : name(std::move(n)), tf(std::move(t)), keep(k), bytes(b) {}
    std::string name;  // "wvol keep 7", "wvol raw", "reference", "vtk"
    std::string tf;
    double keep = 0;
    uint64_t bytes = 0;
    std::vector<double> frames;  // render seconds
    double first_s = 0;          // open (or set-up) to first image
    double psnr = NAN;           // against the reference image
    render::RenderStats stats;
    std::string image;
};

std::string fmt(double v, const char* f = "%.3f") { return format_cell(v, f); }

std::string shell_quote(const std::string& s) {
    std::string o = "'";
    for (char c : s) o += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return o + "'";
}

std::string vec(const render::Vec3& v) {
    char b[96];
    std::snprintf(b, sizeof b, "%.6g,%.6g,%.6g", v.x, v.y, v.z);
    return b;
}

}  // namespace

int bench_render(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{"Render benchmark: wvol from .wvol at each keep, from raw, the ray-order reference, and VTK.", tool};
    std::string input, keeps = "3,7,10", tfs = "skin,bone", size = "512x1024", out_dir = "bench/images", vtk_script;
    int frames = 5, threads = 2;
    uint32_t tile = 32;
    bool json = false, no_vtk = false, force = false;
    app.add_option("INPUT", input, "original volume (.nrrd/.nhdr)")->required();
    app.add_option("--keep", keeps, "keeps to render from (default 3,7,10)");
    app.add_option("--tf", tfs, "presets, comma-separated (default skin,bone)");
    app.add_option("--size", size, "image WIDTHxHEIGHT (default 512x1024)");
    app.add_option("--frames", frames, "frames per contender after the first; medians (default 5)")->check(CLI::Range(1, 100));
    app.add_option("-T,--threads", threads, "render threads (default 2)")->check(CLI::Range(1, 1024));
    app.add_option("--tile", tile, "tile size (default 32)")->check(CLI::IsMember({16u, 32u}));
    app.add_option("--out", out_dir, "folder for the images (default bench/images)");
    app.add_option("--vtk-script", vtk_script, "path of vtk_render.py (default: bench/vtk_render.py)");
    app.add_flag("--no-vtk", no_vtk, "leave VTK out");
    app.add_flag("--json", json, "print JSON instead of a Markdown table");
    app.add_flag("-f,--force", force, "overwrite images");
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;

    render::RenderOptions ro;
    char xc;
    if (std::sscanf(size.c_str(), "%u%c%u", &ro.width, &xc, &ro.height) != 3)
        return report_error(tool, "", "--size takes WIDTHxHEIGHT"), kExitUsage;
    ro.threads = threads;
    ro.tile = tile;
    auto keep_list = parse_number_list(keeps);
    if (!keep_list) return report_error(tool, "", "--keep takes numbers separated by commas"), kExitUsage;
    std::vector<std::string> tf_names;
    {
        std::string item;
        for (char c : tfs + ",") {
            if (c == ',') {
                if (!item.empty()) tf_names.push_back(item);
                item.clear();
            } else {
                item += c;
            }
        }
    }
    std::error_code ec;
    std::filesystem::create_directories(out_dir, ec);
    if (ec) return report_error(tool, out_dir, "cannot create the folder: " + ec.message());

    auto vol = io::read_volume(input, std::nullopt);
    if (!vol.ok()) return report_error(tool, input, vol.status());
    const Dims d = vol->dims;
    const double* sp = vol->spacing;
    auto cam = render::camera_view(d, sp, "front");
    if (!cam.ok()) return report_error(tool, input, cam.status());

    // The compressed files, written to disk so that "open to first image" reads a file.
    std::vector<std::string> files;
    std::vector<uint64_t> sizes;
    for (double k : *keep_list) {
        EncodeOptions eo;
        eo.keep_percent = k;
        auto enc = encode(vol->view(), eo);
        if (!enc.ok()) return report_error(tool, input, enc.status());
        const std::string f = out_dir + "/bench-keep" + format_number(k) + ".wvol";
        Status s = io::write_file_atomic(f, enc->bytes.data(), enc->bytes.size(), io::WriteOptions{true});
        if (!s.ok()) return report_error(tool, f, s);
        files.push_back(f);
        sizes.push_back(enc->bytes.size());
    }

    std::vector<Entry> entries;
    auto save = [&](const render::Image& im, const std::string& name) -> std::string {
        const std::string p = out_dir + "/" + name + ".png";
        Status s = io::write_rgba_image(p, im.width, im.height, im.rgba.data(), true);
        if (!s.ok()) report_error(tool, p, s);
        return p;
    };
    for (const std::string& tfn : tf_names) {
        auto tf = render::transfer_function_preset(tfn);
        if (!tf.ok()) return report_error(tool, tfn, tf.status());
        std::fprintf(stderr, "%s: %s: reference (ray order, raw)\n", tool.c_str(), tfn.c_str());
        // The reference: every ray on its own through the raw voxels.
        render::RenderOptions rr = ro;
        rr.method = render::Method::kRayOrder;
        Entry ref{"reference (ray order, raw)", tfn};
        auto t0 = now();
        auto refimg = render::render(vol->view(), *cam, *tf, rr, &ref.stats);
        if (!refimg.ok()) return report_error(tool, input, refimg.status());
        ref.frames.push_back(seconds_since(t0));
        ref.first_s = ref.frames[0];
        ref.psnr = INFINITY;
        ref.image = save(*refimg, "reference-" + tfn);
        // A brute-force ray caster: no early termination, no skipping.
        render::RenderOptions bf = rr;
        bf.ert_threshold = 2;
        Entry brute{"brute force (no ERT, no skipping)", tfn};
        auto bimg = render::render(vol->view(), *cam, *tf, bf, &brute.stats);
        if (!bimg.ok()) return report_error(tool, input, bimg.status());

        std::fprintf(stderr, "%s: %s: wvol object order on raw\n", tool.c_str(), tfn.c_str());
        Entry raw{"wvol object order, raw", tfn};
        raw.bytes = vol->data.size();
        // One renderer per contender for all its frames, as a viewer keeps one (VTK's
        // mapper keeps its state between frames too).
        auto t_raw = now();
        render::VolumeRenderer raw_renderer(vol->view());
        for (int f = 0; f <= frames; ++f) {
            auto im = raw_renderer.render(*cam, *tf, ro, &raw.stats);
            if (!im.ok()) return report_error(tool, input, im.status());
            // Per frame: the TF table and the tiles. The raw source's min-max scan (what a
            // .wvol file carries in its headers) and the octree are built once, in the
            // first image, as VTK's set-up is.
            const double s = raw.stats.seconds_octree + raw.stats.seconds_render;
            if (f == 0) {
                raw.first_s = seconds_since(t_raw);
                raw.psnr = render::image_psnr(*refimg, *im);
                raw.image = save(*im, "raw-" + tfn);
            } else {
                raw.frames.push_back(s);
            }
        }
        std::vector<Entry> mine;
        for (size_t i = 0; i < files.size(); ++i) {
            std::fprintf(stderr, "%s: %s: wvol keep %g\n", tool.c_str(), tfn.c_str(), (*keep_list)[i]);
            Entry e{"wvol keep " + format_number((*keep_list)[i]), tfn, (*keep_list)[i], sizes[i]};
            auto t = now();
            OpenOptions oo;
            // Cell ranges (one decode pass at open) let the renderer decode only the cells
            // that can show; the pass counts in the first image.
            oo.threads = threads;
            auto cv = CompressedVolume::open(files[i], oo);
            if (!cv.ok()) return report_error(tool, files[i], cv.status());
            render::VolumeRenderer renderer(*cv);
            for (int f = 0; f <= frames; ++f) {
                auto im = renderer.render(*cam, *tf, ro, &e.stats);
                if (!im.ok()) return report_error(tool, files[i], im.status());
                const double s = e.stats.seconds_octree + e.stats.seconds_render;
                if (f == 0) {
                    e.first_s = seconds_since(t);
                    e.psnr = render::image_psnr(*refimg, *im);
                    e.image = save(*im, "keep" + format_number((*keep_list)[i]) + "-" + tfn);
                } else {
                    e.frames.push_back(s);
                }
            }
            mine.push_back(std::move(e));
        }
        Entry vtk{"VTK vtkFixedPointVolumeRayCastMapper", tfn};
        if (!no_vtk) {
            const std::string script = vtk_script.empty() ? "bench/vtk_render.py" : vtk_script;
            const std::string png = out_dir + "/vtk-" + tfn + ".png", js = out_dir + "/vtk-" + tfn + ".json";
            const std::string cmd = "/usr/bin/python3 " + shell_quote(script) + " " + shell_quote(input) + " --preset " +
                                    tfn + " --width " + std::to_string(ro.width) + " --height " + std::to_string(ro.height) +
                                    " -f --threads " + std::to_string(threads) + " --frames " + std::to_string(frames) +
                                    " --eye " + vec(cam->eye) + " --at " + vec(cam->at) + " --up " + vec(cam->up) +
                                    " --fov " + fmt(cam->fov_deg, "%g") + " --out " + shell_quote(png) + " > " +
                                    shell_quote(js);
            std::fprintf(stderr, "%s: %s: %s\n", tool.c_str(), tfn.c_str(), cmd.c_str());
            if (std::system(cmd.c_str()) == 0) {
                auto text = io::read_file(js);
                if (text.ok()) {
                    try {
                        auto j = nlohmann::json::parse(text->begin(), text->end());
                        vtk.first_s = j.at("first_frame_s").get<double>();
                        vtk.frames = j.at("frame_s").get<std::vector<double>>();
                        vtk.image = png;
                    } catch (const std::exception& ex) {
                        std::fprintf(stderr, "%s: %s: unreadable VTK result: %s\n", tool.c_str(), js.c_str(), ex.what());
                    }
                }
            } else {
                std::fprintf(stderr, "%s: VTK run failed (install with scripts/install-deps.sh vtk); column left empty\n",
                             tool.c_str());
            }
        }
        entries.push_back(std::move(ref));
        entries.push_back(std::move(brute));
        entries.push_back(std::move(raw));
        for (auto& e : mine) entries.push_back(std::move(e));
        if (!vtk.frames.empty()) entries.push_back(std::move(vtk));
    }

    for (const std::string& f : files) std::filesystem::remove(f, ec);  // scratch, not results
    // Render time against image PSNR, as `render` rows of the report's CSV schema, for
    // bench/charts.gp (decode_mbps_1t carries the median frame time in ms there).
    {
        std::string name = std::filesystem::path(input).stem().string();
        std::string csv =
            "dataset,method,setting,tolerance,bytes,ratio,bits_per_voxel,rmse,psnr_db,snr_db,max_abs_error,"
            "encode_mbps_1t,encode_mbps_all,decode_mbps_1t,decode_mbps_all\n";
        for (const Entry& e : entries) {
            if (!e.keep || e.frames.empty()) continue;
            csv += name + "-" + e.tf + ",render,keep=" + format_number(e.keep) + ",," + std::to_string(e.bytes) + ",,,," +
                   fmt(e.psnr, "%.4f") + ",,,,," + fmt(1000 * median(e.frames), "%.2f") + ",\n";
        }
        const std::string path = out_dir + "/render-" + name + ".csv";
        Status s = io::write_file_atomic(path, csv.data(), csv.size(), io::WriteOptions{true});
        if (!s.ok()) return report_error(tool, path, s);
    }
    if (json) {
        nlohmann::json j = nlohmann::json::array();
        for (const Entry& e : entries) {
            nlohmann::json o;
            o["name"] = e.name;
            o["tf"] = e.tf;
            if (e.keep) o["keep"] = e.keep;
            if (e.bytes) o["bytes"] = e.bytes;
            o["frames_s"] = e.frames;
            o["median_frame_s"] = json_number(e.frames.empty() ? NAN : median(e.frames));
            o["first_image_s"] = json_number(e.first_s);
            o["image_psnr_db"] = json_number(e.psnr);
            o["samples"] = e.stats.samples;
            o["blocks_decoded"] = e.stats.blocks_decoded;
            o["rays_terminated"] = e.stats.rays_terminated;
            o["image"] = e.image;
            j.push_back(o);
        }
        std::printf("%s\n", j.dump(1).c_str());
        return kExitOk;
    }
    std::printf("| tf | renderer | bytes | median frame s | first image s | image PSNR dB | samples | blocks decoded |\n"
                "|---|---|---:|---:|---:|---:|---:|---:|\n");
    for (const Entry& e : entries)
        std::printf("| %s | %s | %s | %s | %s | %s | %llu | %llu |\n", e.tf.c_str(), e.name.c_str(),
                    e.bytes ? std::to_string(e.bytes).c_str() : "", e.frames.empty() ? "-" : fmt(median(e.frames)).c_str(),
                    fmt(e.first_s).c_str(), fmt(e.psnr, "%.2f").c_str(), (unsigned long long)e.stats.samples,
                    (unsigned long long)e.stats.blocks_decoded);
    return kExitOk;
}

}  // namespace wvol::cli
