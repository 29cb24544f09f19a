// `wvol bench lod` and `wvol bench scene`: the third principle, model no more than a scene
// needs, measured side by side in one run.
//  - lod: per image size, render time and image PSNR of levels 0, 1, 2 and auto from one
//    .wvol, against the full-resolution reference (level 0 of the original volume), with the
//    decode work; the CSV feeds bench/lod.gp.
//  - scene: a normal and a scene-aware encode at the same keep, their sizes, and the image
//    PSNR of each against the reference for every transfer function asked for.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include "app.h"
#include "bench_util.h"
#include "commands.h"
#include "common.h"
#include "gnuplot.h"
#include "wvol/image_io.h"
#include "wvol/render.h"
#include "wvol/scene.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::cli {
namespace {

std::string num(double v) { return format_cell(v, "%.2f"); }

std::string with_commas(uint64_t v) {
    std::string s = std::to_string(v), o;
    for (size_t i = 0; i < s.size(); ++i) {
        if (i && (s.size() - i) % 3 == 0) o += ',';
        o += s[i];
    }
    return o;
}

std::vector<std::string> split(const std::string& s, char sep = ',') {
    std::vector<std::string> out;
    std::string item;
    for (char c : s + sep) {
        if (c == sep) {
            if (!item.empty()) out.push_back(item);
            item.clear();
        } else {
            item += c;
        }
    }
    return out;
}

bool parse_size(const std::string& s, uint32_t& w, uint32_t& h) {
    char x, tail;
    return std::sscanf(s.c_str(), "%u%c%u%c", &w, &x, &h, &tail) == 3 && (x == 'x' || x == 'X') && w > 0 && h > 0;
}

// Renders `frames` frames after a first one with one renderer; the median frame time.
Result<render::Image> timed(render::VolumeRenderer& r, const render::Camera& cam, const render::TransferFunction& tf,
                            const render::RenderOptions& o, int frames, double& median_s, render::RenderStats& st) {
    auto first = r.render(cam, tf, o, &st);
    if (!first.ok()) return first;
    std::vector<double> t;
    for (int i = 0; i < frames; ++i) {
        render::RenderStats s;
        const auto t0 = now();
        auto im = r.render(cam, tf, o, &s);
        if (!im.ok()) return im;
        t.push_back(seconds_since(t0));
    }
    median_s = median(t);
    return first;
}

// The mean of each k x k block of pixels (premultiplied RGBA): an image rendered at k times
// the size, filtered down to what a pixel covers.
render::Image box_down(const render::Image& big, uint32_t k) {
    render::Image out;
    out.width = big.width / k;
    out.height = big.height / k;
    out.rgba.assign(size_t(out.width) * out.height * 4, 0.0f);
    const float w = 1.0f / float(k * k);
    for (uint32_t y = 0; y < big.height; ++y)
        for (uint32_t x = 0; x < big.width; ++x)
            for (int c = 0; c < 4; ++c)
                out.rgba[(size_t(y / k) * out.width + x / k) * 4 + size_t(c)] += w * big.rgba[(size_t(y) * big.width + x) * 4 + size_t(c)];
    return out;
}

Result<Encoded> encode_volume(const io::Volume& v, double keep, const Scene* scene, bool spend = false) {
    EncodeOptions eo;
    eo.keep_percent = keep;
    if (scene) eo.scene = *scene;
    eo.spend_on_visible = spend;
    return encode(v.view(), eo);
}

}  // namespace

int bench_lod(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{"Level-of-detail benchmark: render time against image PSNR of --lod 0, 1, 2 and auto per image size.",
                 tool};
    std::string input, tfs = "skin,bone", sizes = "128x128,256x256,512x1024,2048x2048", csv_path = "bench/results/lod-vhm_head.csv",
                       charts_dir = "bench/charts", script = "bench/lod.gp", title = "vhm_head";
    double keep = 7, lod_error = 1;
    int frames = 5, threads = 2;
    bool force = false;
    app.add_option("INPUT", input, "original volume (.nrrd/.nhdr, any format wvol-encode reads)")->required();
    app.add_option("--keep", keep, "keep of the .wvol rendered (default 7)");
    app.add_option("--tf", tfs, "transfer functions, comma-separated (default skin,bone)");
    app.add_option("--sizes", sizes, "image sizes WxH, comma-separated (default 128x128,256x256,512x1024,2048x2048)");
    app.add_option("--lod-error", lod_error, "budget of --lod auto in pixels (default 1)");
    app.add_option("--frames", frames, "frames per contender after the first; medians (default 5)")->check(CLI::Range(1, 100));
    app.add_option("-T,--threads", threads, "render threads (default 2)")->check(CLI::Range(1, 1024));
    app.add_option("--csv", csv_path, "CSV for the charts (default bench/results/lod-vhm_head.csv)");
    app.add_option("--charts", charts_dir, "folder for the charts (default bench/charts; '' for none)");
    app.add_option("--script", script, "gnuplot script (default bench/lod.gp)");
    app.add_option("--title", title, "data set name in the charts (default vhm_head)");
    app.add_flag("-f,--force", force, "overwrite the CSV");
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    if (!force && path_exists(csv_path)) return report_error(tool, csv_path, "already exists (use -f to overwrite)");

    auto vol = io::read_volume(input, std::nullopt);
    if (!vol.ok()) return report_error(tool, input, vol.status());
    auto enc = encode_volume(*vol, keep, nullptr);
    if (!enc.ok()) return report_error(tool, input, enc.status());
    auto cv = CompressedVolume::from_bytes(enc->bytes.data(), enc->bytes.size());
    if (!cv.ok()) return report_error(tool, input, cv.status());
    auto cam = render::camera_view(vol->dims, vol->spacing, "front");
    if (!cam.ok()) return report_error(tool, input, cam.status());

    std::string csv = "tf,width,height,lod,frame_s,psnr_db,psnr_vs_level0_db,cells0,cells1,cells2,coefficients,"
                      "blocks0,blocks1,blocks2,footprint_px,psnr_supersampled_db,supersample\n";
    std::printf("| tf | size | lod | frame s | vs level 0 | image PSNR dB | PSNR against level 0 dB | PSNR against "
                "supersampled dB | blocks at 0/1/2 | cells decoded at 0/1/2 | coefficients |\n"
                "|---|---|---|---:|---:|---:|---:|---:|---|---|---:|\n");
    render::VolumeRenderer raw_renderer(vol->view());
    render::VolumeRenderer wvol_renderer(*cv);
    for (const std::string& tfn : split(tfs)) {
        auto tf = render::resolve_transfer_function(tfn);
        if (!tf.ok()) return report_error(tool, tfn, tf.status());
        for (const std::string& sz : split(sizes)) {
            render::RenderOptions o;
            if (!parse_size(sz, o.width, o.height)) return report_error(tool, sz, "sizes are WIDTHxHEIGHT"), kExitUsage;
            o.threads = threads;
            std::fprintf(stderr, "%s: %s %s\n", tool.c_str(), tfn.c_str(), sz.c_str());
            render::RenderStats rs;
            auto ref = raw_renderer.render(*cam, *tf, o, &rs);
            if (!ref.ok()) return report_error(tool, input, ref.status());
            // What each pixel should show: the original rendered at k times the size (up to 16.8 M
            // pixels) and box-filtered down; k = 1 leaves the column out.
            uint32_t k = 4;
            while (k > 1 && uint64_t(o.width) * k * o.height * k > (uint64_t(1) << 24)) k /= 2;
            std::optional<render::Image> fine;
            if (k > 1) {
                render::RenderOptions so = o;
                so.width *= k;
                so.height *= k;
                auto big = raw_renderer.render(*cam, *tf, so);
                if (!big.ok()) return report_error(tool, input, big.status());
                fine = box_down(*big, k);
            }
            double level0_s = 0;
            std::optional<render::Image> level0;
            for (const char* lod : {"0", "1", "2", "auto"}) {
                render::RenderOptions lo = o;
                lo.lod = std::string(lod) == "auto" ? render::kLodAuto : std::stoi(lod);
                lo.lod_error = lod_error;
                double frame_s = 0;
                render::RenderStats st;
                auto im = timed(wvol_renderer, *cam, *tf, lo, frames, frame_s, st);
                if (!im.ok()) return report_error(tool, input, im.status());
                if (!level0) level0 = *im, level0_s = frame_s;
                const double psnr = render::image_psnr(*ref, *im), vs0 = render::image_psnr(*level0, *im);
                const double vss = fine ? render::image_psnr(*fine, *im) : NAN;
                char line[512];
                std::snprintf(line, sizeof line, "%s,%u,%u,%s,%.6f,%.4f,%.4f,%llu,%llu,%llu,%llu,%llu,%llu,%llu,%.4f,%.4f,%u\n",
                              tfn.c_str(), o.width, o.height, lod, frame_s, std::isinf(psnr) ? 999.0 : psnr,
                              std::isinf(vs0) ? 999.0 : vs0, (unsigned long long)st.cells_at_level[0],
                              (unsigned long long)st.cells_at_level[1], (unsigned long long)st.cells_at_level[2],
                              (unsigned long long)st.coefficients_decoded, (unsigned long long)st.blocks_at_level[0],
                              (unsigned long long)st.blocks_at_level[1], (unsigned long long)st.blocks_at_level[2],
                              st.lod_footprint_px, vss, k);
                csv += line;
                std::printf("| %s | %s | %s | %.4f | %.2f× | %s | %s | %s | %s/%s/%s | %s/%s/%s | %s |\n", tfn.c_str(),
                            sz.c_str(), lod, frame_s, frame_s / level0_s, num(psnr).c_str(), num(vs0).c_str(),
                            fine ? (num(vss) + " (" + std::to_string(k) + "×)").c_str() : "-",
                            with_commas(st.blocks_at_level[0]).c_str(), with_commas(st.blocks_at_level[1]).c_str(),
                            with_commas(st.blocks_at_level[2]).c_str(), with_commas(st.cells_at_level[0]).c_str(),
                            with_commas(st.cells_at_level[1]).c_str(), with_commas(st.cells_at_level[2]).c_str(),
                            with_commas(st.coefficients_decoded).c_str());
                std::fflush(stdout);
            }
        }
    }
    std::error_code ec;
    if (auto parent = std::filesystem::path(csv_path).parent_path(); !parent.empty())
        std::filesystem::create_directories(parent, ec);
    Status ws = io::write_file_atomic(csv_path, reinterpret_cast<const uint8_t*>(csv.data()), csv.size(),
                                      io::WriteOptions{true});
    if (!ws.ok()) return report_error(tool, csv_path, ws);
    if (!charts_dir.empty() &&
        !draw_charts(tool, script, charts_dir,
                     "csv=" + gnuplot_quote(csv_path) + "; outdir=" + gnuplot_quote(charts_dir) +
                         "; dataset=" + gnuplot_quote(title) + "; keep=" + gnuplot_quote(format_number(keep))))
        return kExitData;
    return kExitOk;
}

int bench_scene(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{"Scene-aware encoding benchmark: a normal and a --scene encode at one keep, their sizes, and each\n"
                 "file's image PSNR against the reference render of the original.",
                 tool};
    std::string input, scene_tfs = "skin,bone", render_tfs = "skin,bone", size = "512x1024";
    double keep = 7;
    int threads = 2;
    app.add_option("INPUT", input, "original volume")->required();
    app.add_option("--keep", keep, "keep of both files (default 7)");
    app.add_option("--scene", scene_tfs, "the scene's transfer functions, comma-separated (default skin,bone)");
    app.add_option("--tf", render_tfs, "transfer functions to render with (default skin,bone)");
    app.add_option("--size", size, "image WIDTHxHEIGHT (default 512x1024)");
    app.add_option("-T,--threads", threads, "threads (default 2)")->check(CLI::Range(1, 1024));
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    render::RenderOptions o;
    if (!parse_size(size, o.width, o.height)) return report_error(tool, size, "--size takes WIDTHxHEIGHT"), kExitUsage;
    o.threads = threads;

    auto vol = io::read_volume(input, std::nullopt);
    if (!vol.ok()) return report_error(tool, input, vol.status());
    std::vector<render::TransferFunction> scene_list;
    for (const std::string& n : split(scene_tfs)) {
        auto tf = render::resolve_transfer_function(n);
        if (!tf.ok()) return report_error(tool, n, tf.status());
        scene_list.push_back(std::move(tf).value());
    }
    const Scene scene = make_scene(scene_list);
    auto normal = encode_volume(*vol, keep, nullptr);
    if (!normal.ok()) return report_error(tool, input, normal.status());
    auto aware = encode_volume(*vol, keep, &scene);
    if (!aware.ok()) return report_error(tool, input, aware.status());
    auto spent = encode_volume(*vol, keep, &scene, true);
    if (!spent.ok()) return report_error(tool, input, spent.status());
    auto cn = CompressedVolume::from_bytes(normal->bytes.data(), normal->bytes.size());
    auto ca = CompressedVolume::from_bytes(aware->bytes.data(), aware->bytes.size());
    auto cs = CompressedVolume::from_bytes(spent->bytes.data(), spent->bytes.size());
    if (!cn.ok() || !ca.ok() || !cs.ok()) return report_error(tool, input, "a file written here does not open");
    auto cam = render::camera_view(vol->dims, vol->spacing, "front");
    if (!cam.ok()) return report_error(tool, input, cam.status());

    std::printf("keep %s, scene %s: normal %s bytes, scene-aware %s bytes (%.1f%% smaller); %s of %s blocks hidden, "
                "%s details dropped\n\n",
                format_number(keep).c_str(), scene_tfs.c_str(), with_commas(normal->bytes.size()).c_str(),
                with_commas(aware->bytes.size()).c_str(),
                100.0 * (1 - double(aware->bytes.size()) / double(normal->bytes.size())),
                with_commas(aware->stats.hidden_blocks).c_str(), with_commas(cn->info().blocks).c_str(),
                with_commas(aware->stats.dropped_details).c_str());
    std::printf("with --scene-spend (as many details as the normal file, on the visible blocks): %s bytes\n\n",
                with_commas(spent->bytes.size()).c_str());
    std::printf("| rendered with | in the scene | normal PSNR dB | scene-aware PSNR dB | --scene-spend PSNR dB | warning |\n"
                "|---|---|---:|---:|---:|---|\n");
    render::VolumeRenderer rr(vol->view()), rn(*cn), ra(*ca), rs(*cs);
    for (const std::string& n : split(render_tfs)) {
        auto tf = render::resolve_transfer_function(n);
        if (!tf.ok()) return report_error(tool, n, tf.status());
        auto ref = rr.render(*cam, *tf, o);
        auto in = rn.render(*cam, *tf, o);
        auto ia = ra.render(*cam, *tf, o);
        auto is = rs.render(*cam, *tf, o);
        if (!ref.ok() || !in.ok() || !ia.ok() || !is.ok()) return report_error(tool, input, "render failed");
        bool member = false;
        for (const std::string& s : split(scene_tfs)) member = member || s == n;
        const auto warning = scene_warning(*ca, *tf);
        std::printf("| %s | %s | %s | %s | %s | %s |\n", n.c_str(), member ? "yes" : "no",
                    num(render::image_psnr(*ref, *in)).c_str(), num(render::image_psnr(*ref, *ia)).c_str(),
                    num(render::image_psnr(*ref, *is)).c_str(), warning ? "yes" : "no");
        std::fflush(stdout);
    }
    return kExitOk;
}

}  // namespace wvol::cli
