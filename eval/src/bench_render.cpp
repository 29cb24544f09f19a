#include "wvol/eval/bench_render.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>

#include "wvol/eval/format.h"
#include "wvol/eval/timing.h"
#include "wvol/image_io.h"
#include "wvol/wvol.h"

namespace wvol::eval {
namespace {

using Entry = RenderBenchEntry;

std::string fmt(double v, const char* f = "%.3f") {
    return format_cell(v, f);
}

std::string shell_quote(const std::string& s) {
    std::string o = "'";
    for (char c : s) o += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return o + "'";
}

std::string vec(const render::Vec3& v) {
    return strf("%.6g,%.6g,%.6g", v.x, v.y, v.z);
}

// The suffix of a configuration's images and CSV dataset: "-front-512x1024".
std::string config_tag(const Entry& e) {
    return "-" + e.view + "-" + e.size;
}

// One benchmark run: the scratch .wvol files and what every configuration adds.
class Bench {
public:
    Bench(const io::Volume& v, const RenderBenchOptions& o) : vol_(v), o_(o) {}

    Status run(std::vector<Entry>& entries);

private:
    // The contenders of one size, view and preset.
    Status run_config(const std::string& tfn, const render::TransferFunction& tf, bool brute,
                      std::vector<Entry>& entries);
    Entry entry(std::string name, const std::string& tfn, double keep = 0, uint64_t bytes = 0) const;
    void log(const std::string& line) const {
        if (o_.log) o_.log(line);
    }
    std::string save(const render::Image& im, const std::string& name) const;
    Status write_files();
    Status reference(const std::string& tfn, const render::TransferFunction& tf, std::vector<Entry>& out);
    // wvol on the raw volume (no file) or on a .wvol file, its renderer kept for its frames.
    struct Contender {
        Entry e;
        std::string file, image;  // image: the images' name stem ("raw", "keep7")
        std::unique_ptr<CompressedVolume> volume;
        std::unique_ptr<render::VolumeRenderer> renderer;
    };
    Status first_image(Contender& c, const render::TransferFunction& tf) const;
    Status next_frame(Contender& c, const render::TransferFunction& tf) const;
    Entry vtk(const std::string& tfn) const;
    Status write_csv(const std::vector<Entry>& entries) const;

    const io::Volume& vol_;
    const RenderBenchOptions& o_;
    render::RenderOptions ro_;  // this configuration's: o_.render at its size
    std::string view_, size_;
    render::Camera cam_;
    std::optional<render::Image> ref_;  // this transfer function's reference image
    std::vector<std::string> files_;
    std::vector<uint64_t> sizes_;
};

std::string Bench::save(const render::Image& im, const std::string& name) const {
    const std::string p = o_.out_dir + "/" + name + ".png";
    Status s = io::write_rgba_image(p, im.width, im.height, im.rgba.data(), true);
    if (!s.ok()) log(p + ": " + s.message());
    return p;
}

// The compressed files, written to disk so that "open to first image" reads a file.
Status Bench::write_files() {
    for (double k : o_.keeps) {
        EncodeOptions eo;
        eo.keep_percent = k;
        auto enc = encode(vol_.view(), eo);
        if (!enc.ok()) return with_subject(o_.input, enc.status());
        const std::string f = o_.out_dir + "/bench-keep" + format_number(k) + ".wvol";
        Status s = io::write_file_atomic(f, enc->bytes.data(), enc->bytes.size(), io::WriteOptions{true});
        if (!s.ok()) return with_subject(f, s);
        files_.push_back(f);
        sizes_.push_back(enc->bytes.size());
    }
    return Status::Ok();
}

// The reference (every ray on its own through the raw voxels), then a brute-force ray
// caster: no early termination, no skipping.
Entry Bench::entry(std::string name, const std::string& tfn, double keep, uint64_t bytes) const {
    Entry e{std::move(name), tfn, keep, bytes};
    e.view = view_;
    e.size = size_;
    e.threads = ro_.threads;
    return e;
}

Status Bench::reference(const std::string& tfn, const render::TransferFunction& tf, std::vector<Entry>& out) {
    log(tfn + config_tag(entry("", tfn)) + ": reference (ray order, raw)");
    render::RenderOptions rr = ro_;
    rr.method = render::Method::kRayOrder;
    Entry ref = entry("reference (ray order, raw)", tfn);
    auto t0 = now();
    auto refimg = render::render(vol_.view(), cam_, tf, rr, &ref.stats);
    if (!refimg.ok()) return with_subject(o_.input, refimg.status());
    ref.frames.push_back(seconds_since(t0));
    ref.first_s = ref.frames[0];
    ref.psnr = INFINITY;
    ref.image = save(*refimg, "reference-" + tfn + config_tag(ref));
    ref_ = std::move(refimg).value();
    out.push_back(std::move(ref));
    return Status::Ok();
}

// One renderer per contender for all its frames, as a viewer keeps one (VTK's mapper
// keeps its state between frames too). Per frame: the TF table and the tiles. The first
// image counts from the open (the raw source's min-max scan, what a .wvol file carries in
// its headers, and a .wvol file's cell ranges) and the octree, as VTK's set-up is.
Status Bench::first_image(Contender& c, const render::TransferFunction& tf) const {
    log(c.e.tf + config_tag(c.e) + ": " + c.e.name);
    const auto t = now();
    if (c.file.empty()) {
        c.renderer = std::make_unique<render::VolumeRenderer>(vol_.view());
    } else {
        OpenOptions oo;
        oo.threads = o_.render.threads;
        auto cv = CompressedVolume::open(c.file, oo);
        if (!cv.ok()) return with_subject(c.file, cv.status());
        c.volume = std::make_unique<CompressedVolume>(std::move(cv).value());
        c.renderer = std::make_unique<render::VolumeRenderer>(*c.volume);
    }
    auto im = c.renderer->render(cam_, tf, ro_, &c.e.stats);
    if (!im.ok()) return with_subject(c.file.empty() ? o_.input : c.file, im.status());
    c.e.first_s = seconds_since(t);
    c.e.psnr = render::image_psnr(*ref_, *im);
    c.e.image = save(*im, c.image + "-" + c.e.tf + config_tag(c.e));
    return Status::Ok();
}

Status Bench::next_frame(Contender& c, const render::TransferFunction& tf) const {
    auto im = c.renderer->render(cam_, tf, ro_, &c.e.stats);
    if (!im.ok()) return with_subject(c.file.empty() ? o_.input : c.file, im.status());
    c.e.frames.push_back(c.e.stats.seconds_octree + c.e.stats.seconds_render);
    return Status::Ok();
}

// bench/vtk_render.py with the same camera and settings; its times, or no frames when it
// could not run.
Entry Bench::vtk(const std::string& tfn) const {
    Entry e = entry("VTK vtkFixedPointVolumeRayCastMapper", tfn);
    if (o_.vtk_script.empty()) return e;
    const std::string stem = o_.out_dir + "/vtk-" + tfn + config_tag(e);
    const std::string png = stem + ".png", js = stem + ".json";
    const render::RenderOptions& ro = ro_;
    std::string env;
    std::error_code ec;
    if (!o_.vtk_prefix.empty() && std::filesystem::is_directory(o_.vtk_prefix, ec))
        env = "env PYTHONPATH=" + shell_quote(o_.vtk_prefix + "/usr/lib/python3/dist-packages") +
              " LD_LIBRARY_PATH=" + shell_quote(o_.vtk_prefix + "/usr/lib/x86_64-linux-gnu") + " ";
    const std::string cmd = env + "/usr/bin/python3 " + shell_quote(o_.vtk_script) + " " +
                            shell_quote(o_.input) + " --preset " + tfn + " --width " +
                            std::to_string(ro.width) + " --height " + std::to_string(ro.height) +
                            " -f --threads " + std::to_string(ro.threads) + " --frames " +
                            std::to_string(std::max(o_.frames, 5)) + " --eye=" + vec(cam_.eye) +
                            " --at=" + vec(cam_.at) + " --up=" + vec(cam_.up) + " --fov " +
                            fmt(cam_.fov_deg, "%g") + " --out " + shell_quote(png) + " > " + shell_quote(js);
    log(tfn + ": " + cmd);
    if (std::system(cmd.c_str()) != 0) {
        log("VTK run failed (install with scripts/install-deps.sh vtk); column left empty");
        return e;
    }
    auto text = io::read_file(js);
    if (!text.ok()) return e;
    try {
        auto j = nlohmann::json::parse(text->begin(), text->end());
        e.first_s = j.at("first_frame_s").get<double>();
        e.frames = j.at("frame_s").get<std::vector<double>>();
        e.name = "VTK " + j.value("vtk_version", std::string("?")) + " vtkFixedPointVolumeRayCastMapper";
        e.image = png;
    } catch (const std::exception& ex) {
        log(js + ": unreadable VTK result: " + ex.what());
    }
    return e;
}

Status Bench::write_csv(const std::vector<Entry>& entries) const {
    std::string name = std::filesystem::path(o_.input).stem().string();
    std::string csv =
        "dataset,method,setting,tolerance,bytes,ratio,bits_per_voxel,rmse,psnr_db,snr_db,max_abs_error,"
        "encode_mbps_1t,encode_mbps_all,decode_mbps_1t,decode_mbps_all\n";
    for (const Entry& e : entries) {
        if (e.keep == 0 || e.frames.empty()) continue;
        csv += name + "-" + e.tf + config_tag(e) + ",render,keep=" + format_number(e.keep) + ",," +
               std::to_string(e.bytes) + ",,,," + fmt(e.psnr, "%.4f") + ",,,,," +
               fmt(1000 * median(e.frames), "%.2f") + ",\n";
    }
    const std::string path = o_.out_dir + "/render-" + name + ".csv";
    return with_subject(path, io::write_file_atomic(path, csv.data(), csv.size(), io::WriteOptions{true}));
}

Status Bench::run_config(const std::string& tfn, const render::TransferFunction& tf, bool brute,
                         std::vector<Entry>& entries) {
    WVOL_RETURN_IF_ERROR(reference(tfn, tf, entries));
    if (brute) {  // its samples only: the count does not depend on the renderer's speed
        render::RenderOptions bf = ro_;
        bf.method = render::Method::kRayOrder;
        bf.ert_threshold = 2;
        Entry e = entry("brute force (no ERT, no skipping)", tfn);
        auto img = render::render(vol_.view(), cam_, tf, bf, &e.stats);
        if (!img.ok()) return with_subject(o_.input, img.status());
        entries.push_back(std::move(e));
    }
    // The frames in turns, raw and every keep one after another, so that the machine's
    // changing load falls on all of them alike and their ratios hold.
    std::vector<Contender> cs;
    cs.push_back({entry("wvol object order, raw", tfn, 0, vol_.data.size()), "", "raw", nullptr, nullptr});
    for (size_t i = 0; i < files_.size(); ++i)
        cs.push_back({entry("wvol keep " + format_number(o_.keeps[i]), tfn, o_.keeps[i], sizes_[i]),
                      files_[i], "keep" + format_number(o_.keeps[i]), nullptr, nullptr});
    for (Contender& c : cs) WVOL_RETURN_IF_ERROR(first_image(c, tf));
    for (int f = 0; f < o_.frames; ++f)
        for (Contender& c : cs) WVOL_RETURN_IF_ERROR(next_frame(c, tf));
    for (Contender& c : cs) entries.push_back(std::move(c.e));
    Entry v = vtk(tfn);
    if (!v.frames.empty()) entries.push_back(std::move(v));
    return Status::Ok();
}

Status Bench::run(std::vector<Entry>& entries) {
    WVOL_RETURN_IF_ERROR(write_files());
    bool first = true;
    for (const RenderBenchSize& sz : o_.sizes)
        for (const std::string& view : o_.views) {
            auto cam = bench_camera(vol_.view(), view);
            if (!cam.ok()) return with_subject(view, cam.status());
            cam_ = *cam;
            view_ = view;
            size_ = std::to_string(sz.width) + "x" + std::to_string(sz.height);
            ro_ = o_.render;
            ro_.width = sz.width;
            ro_.height = sz.height;
            for (const std::string& tfn : o_.tfs) {
                auto tf = render::transfer_function_preset(tfn);
                if (!tf.ok()) return with_subject(tfn, tf.status());
                WVOL_RETURN_IF_ERROR(run_config(tfn, *tf, first, entries));
            }
            first = false;
        }
    std::error_code ec;
    for (const std::string& f : files_) std::filesystem::remove(f, ec);  // scratch, not results
    return write_csv(entries);
}

}  // namespace

Result<render::Camera> bench_camera(const render::VolumeGeometry& geometry, const std::string& view) {
    if (view == "oblique") return render::camera_orbit(geometry, 35, 25);
    if (view == "front") return render::camera_view(geometry, "front");
    return Status(ErrorCode::kInvalidArgument, "unknown view (front or oblique)");
}

Result<std::vector<RenderBenchEntry>> run_render_bench(const io::Volume& volume,
                                                       const RenderBenchOptions& options) {
    std::vector<Entry> entries;
    Bench b(volume, options);
    WVOL_RETURN_IF_ERROR(b.run(entries));
    return entries;
}

namespace {

double median_or_nan(const Entry& e) {
    return e.frames.empty() ? NAN : median(e.frames);
}

// The median frame of the entry named `prefix...` in e's size, view and preset; NaN if none.
double peer_median(const std::vector<Entry>& all, const Entry& e, const std::string& prefix) {
    for (const Entry& o : all)
        if (o.tf == e.tf && o.view == e.view && o.size == e.size && o.name.rfind(prefix, 0) == 0)
            return median_or_nan(o);
    return NAN;
}

// Samples per second per render thread, millions; NaN where the contender has no samples.
double msamples_per_core(const Entry& e) {
    const double t = median_or_nan(e);
    return e.stats.samples && t > 0 ? double(e.stats.samples) / (t * e.threads) / 1e6 : NAN;
}

}  // namespace

nlohmann::json render_bench_json(const std::vector<RenderBenchEntry>& entries) {
    nlohmann::json j = nlohmann::json::array();
    for (const Entry& e : entries) {
        nlohmann::json o;
        o["name"] = e.name;
        o["tf"] = e.tf;
        o["view"] = e.view;
        o["size"] = e.size;
        o["threads"] = e.threads;
        if (e.keep != 0) o["keep"] = e.keep;
        if (e.bytes) o["bytes"] = e.bytes;
        o["frames_s"] = e.frames;
        o["median_frame_s"] = json_number(median_or_nan(e));
        o["vs_vtk"] = json_number(median_or_nan(e) / peer_median(entries, e, "VTK"));
        o["vs_raw"] = json_number(median_or_nan(e) / peer_median(entries, e, "wvol object order, raw"));
        o["first_image_s"] = json_number(e.first_s);
        o["image_psnr_db"] = json_number(e.psnr);
        o["samples"] = e.stats.samples;
        o["samples_shaded"] = e.stats.samples_shaded;
        o["msamples_per_s_per_core"] = json_number(msamples_per_core(e));
        o["kernel"] = e.stats.simd ? "avx2" : "scalar";
        o["blocks_decoded"] = e.stats.blocks_decoded;
        o["cells_decoded"] = e.stats.cells_decoded;
        o["rays_terminated"] = e.stats.rays_terminated;
        o["image"] = e.image;
        j.push_back(o);
    }
    return j;
}

std::string render_bench_table(const std::vector<RenderBenchEntry>& entries) {
    std::string o =
        "| size | view | tf | renderer | bytes | median frame s | × VTK | × raw | first image s | image PSNR "
        "dB "
        "| samples | shaded | M samples/s/core | cells decoded |\n"
        "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for (const Entry& e : entries) {
        const double t = median_or_nan(e);
        o += strf("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %llu | %llu | %s | %llu |\n",
                  e.size.c_str(), e.view.c_str(), e.tf.c_str(), e.name.c_str(),
                  e.bytes ? std::to_string(e.bytes).c_str() : "", e.frames.empty() ? "-" : fmt(t).c_str(),
                  fmt(t / peer_median(entries, e, "VTK"), "%.2f").c_str(),
                  fmt(t / peer_median(entries, e, "wvol object order, raw"), "%.2f").c_str(),
                  fmt(e.first_s).c_str(), fmt(e.psnr, "%.2f").c_str(), (unsigned long long)e.stats.samples,
                  (unsigned long long)e.stats.samples_shaded, fmt(msamples_per_core(e), "%.1f").c_str(),
                  (unsigned long long)e.stats.cells_decoded);
    }
    return o;
}

}  // namespace wvol::eval
