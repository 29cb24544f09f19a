#include "wvol/eval/bench_render.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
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

// One benchmark run: the scratch .wvol files and what every transfer function adds.
class Bench {
public:
    Bench(const io::Volume& v, const RenderBenchOptions& o) : vol_(v), o_(o) {}

    Status run(std::vector<Entry>& entries);

private:
    void log(const std::string& line) const {
        if (o_.log) o_.log(line);
    }
    std::string save(const render::Image& im, const std::string& name) const;
    Status write_files();
    Status reference(const std::string& tfn, const render::TransferFunction& tf, std::vector<Entry>& out);
    Status raw(const std::string& tfn, const render::TransferFunction& tf, Entry& e) const;
    Status from_file(size_t i, const std::string& tfn, const render::TransferFunction& tf, Entry& e) const;
    Entry vtk(const std::string& tfn) const;
    Status write_csv(const std::vector<Entry>& entries) const;

    const io::Volume& vol_;
    const RenderBenchOptions& o_;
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
Status Bench::reference(const std::string& tfn, const render::TransferFunction& tf, std::vector<Entry>& out) {
    log(tfn + ": reference (ray order, raw)");
    render::RenderOptions rr = o_.render;
    rr.method = render::Method::kRayOrder;
    Entry ref{"reference (ray order, raw)", tfn};
    auto t0 = now();
    auto refimg = render::render(vol_.view(), cam_, tf, rr, &ref.stats);
    if (!refimg.ok()) return with_subject(o_.input, refimg.status());
    ref.frames.push_back(seconds_since(t0));
    ref.first_s = ref.frames[0];
    ref.psnr = INFINITY;
    ref.image = save(*refimg, "reference-" + tfn);
    ref_ = std::move(refimg).value();
    render::RenderOptions bf = rr;
    bf.ert_threshold = 2;
    Entry brute{"brute force (no ERT, no skipping)", tfn};
    auto bimg = render::render(vol_.view(), cam_, tf, bf, &brute.stats);
    if (!bimg.ok()) return with_subject(o_.input, bimg.status());
    out.push_back(std::move(ref));
    out.push_back(std::move(brute));
    return Status::Ok();
}

// One renderer per contender for all its frames, as a viewer keeps one (VTK's mapper
// keeps its state between frames too). Per frame: the TF table and the tiles. The raw
// source's min-max scan (what a .wvol file carries in its headers) and the octree are
// built once, in the first image, as VTK's set-up is.
Status Bench::raw(const std::string& tfn, const render::TransferFunction& tf, Entry& e) const {
    log(tfn + ": wvol object order on raw");
    e.bytes = vol_.data.size();
    auto t_raw = now();
    render::VolumeRenderer renderer(vol_.view());
    for (int f = 0; f <= o_.frames; ++f) {
        auto im = renderer.render(cam_, tf, o_.render, &e.stats);
        if (!im.ok()) return with_subject(o_.input, im.status());
        const double s = e.stats.seconds_octree + e.stats.seconds_render;
        if (f == 0) {
            e.first_s = seconds_since(t_raw);
            e.psnr = render::image_psnr(*ref_, *im);
            e.image = save(*im, "raw-" + tfn);
        } else {
            e.frames.push_back(s);
        }
    }
    return Status::Ok();
}

// Cell ranges (one decode pass at open) let the renderer decode only the cells that can
// show; the pass counts in the first image.
Status Bench::from_file(size_t i, const std::string& tfn, const render::TransferFunction& tf,
                        Entry& e) const {
    log(tfn + ": wvol keep " + format_number(o_.keeps[i]));
    auto t = now();
    OpenOptions oo;
    oo.threads = o_.render.threads;
    auto cv = CompressedVolume::open(files_[i], oo);
    if (!cv.ok()) return with_subject(files_[i], cv.status());
    render::VolumeRenderer renderer(*cv);
    for (int f = 0; f <= o_.frames; ++f) {
        auto im = renderer.render(cam_, tf, o_.render, &e.stats);
        if (!im.ok()) return with_subject(files_[i], im.status());
        const double s = e.stats.seconds_octree + e.stats.seconds_render;
        if (f == 0) {
            e.first_s = seconds_since(t);
            e.psnr = render::image_psnr(*ref_, *im);
            e.image = save(*im, "keep" + format_number(o_.keeps[i]) + "-" + tfn);
        } else {
            e.frames.push_back(s);
        }
    }
    return Status::Ok();
}

// bench/vtk_render.py with the same camera and settings; its times, or no frames when it
// could not run.
Entry Bench::vtk(const std::string& tfn) const {
    Entry e{"VTK vtkFixedPointVolumeRayCastMapper", tfn};
    if (o_.vtk_script.empty()) return e;
    const std::string png = o_.out_dir + "/vtk-" + tfn + ".png", js = o_.out_dir + "/vtk-" + tfn + ".json";
    const render::RenderOptions& ro = o_.render;
    const std::string cmd = "/usr/bin/python3 " + shell_quote(o_.vtk_script) + " " + shell_quote(o_.input) +
                            " --preset " + tfn + " --width " + std::to_string(ro.width) + " --height " +
                            std::to_string(ro.height) + " -f --threads " + std::to_string(ro.threads) +
                            " --frames " + std::to_string(o_.frames) + " --eye " + vec(cam_.eye) + " --at " +
                            vec(cam_.at) + " --up " + vec(cam_.up) + " --fov " + fmt(cam_.fov_deg, "%g") +
                            " --out " + shell_quote(png) + " > " + shell_quote(js);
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
        csv += name + "-" + e.tf + ",render,keep=" + format_number(e.keep) + ",," + std::to_string(e.bytes) +
               ",,,," + fmt(e.psnr, "%.4f") + ",,,,," + fmt(1000 * median(e.frames), "%.2f") + ",\n";
    }
    const std::string path = o_.out_dir + "/render-" + name + ".csv";
    return with_subject(path, io::write_file_atomic(path, csv.data(), csv.size(), io::WriteOptions{true}));
}

Status Bench::run(std::vector<Entry>& entries) {
    auto cam = render::camera_view(vol_.view(), "front");
    if (!cam.ok()) return with_subject(o_.input, cam.status());
    cam_ = *cam;
    WVOL_RETURN_IF_ERROR(write_files());
    for (const std::string& tfn : o_.tfs) {
        auto tf = render::transfer_function_preset(tfn);
        if (!tf.ok()) return with_subject(tfn, tf.status());
        WVOL_RETURN_IF_ERROR(reference(tfn, *tf, entries));
        Entry raw_entry{"wvol object order, raw", tfn};
        WVOL_RETURN_IF_ERROR(raw(tfn, *tf, raw_entry));
        entries.push_back(std::move(raw_entry));
        for (size_t i = 0; i < files_.size(); ++i) {
            Entry e{"wvol keep " + format_number(o_.keeps[i]), tfn, o_.keeps[i], sizes_[i]};
            WVOL_RETURN_IF_ERROR(from_file(i, tfn, *tf, e));
            entries.push_back(std::move(e));
        }
        Entry v = vtk(tfn);
        if (!v.frames.empty()) entries.push_back(std::move(v));
    }
    std::error_code ec;
    for (const std::string& f : files_) std::filesystem::remove(f, ec);  // scratch, not results
    return write_csv(entries);
}

}  // namespace

Result<std::vector<RenderBenchEntry>> run_render_bench(const io::Volume& volume,
                                                       const RenderBenchOptions& options) {
    std::vector<Entry> entries;
    Bench b(volume, options);
    WVOL_RETURN_IF_ERROR(b.run(entries));
    return entries;
}

nlohmann::json render_bench_json(const std::vector<RenderBenchEntry>& entries) {
    nlohmann::json j = nlohmann::json::array();
    for (const Entry& e : entries) {
        nlohmann::json o;
        o["name"] = e.name;
        o["tf"] = e.tf;
        if (e.keep != 0) o["keep"] = e.keep;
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
    return j;
}

std::string render_bench_table(const std::vector<RenderBenchEntry>& entries) {
    std::string o =
        "| tf | renderer | bytes | median frame s | first image s | image PSNR dB | samples | blocks decoded "
        "|\n"
        "|---|---|---:|---:|---:|---:|---:|---:|\n";
    for (const Entry& e : entries)
        o += strf("| %s | %s | %s | %s | %s | %s | %llu | %llu |\n", e.tf.c_str(), e.name.c_str(),
                  e.bytes ? std::to_string(e.bytes).c_str() : "",
                  e.frames.empty() ? "-" : fmt(median(e.frames)).c_str(), fmt(e.first_s).c_str(),
                  fmt(e.psnr, "%.2f").c_str(), (unsigned long long)e.stats.samples,
                  (unsigned long long)e.stats.blocks_decoded);
    return o;
}

}  // namespace wvol::eval
