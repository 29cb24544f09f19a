#include "wvol/eval/bench_scene.h"

#include "wvol/eval/format.h"

namespace wvol::eval {
namespace {

std::string num(double v) {
    return format_cell(v, "%.2f");
}

Result<Encoded> encode_for(const io::Volume& v, double keep, const Scene* scene, bool spend) {
    EncodeOptions eo;
    eo.keep_percent = keep;
    if (scene) eo.scene = *scene;
    eo.spend_on_visible = spend;
    return encode(v.view(), eo);
}

// The three files: normal, scene-aware, and scene-aware with the hidden blocks' details
// spent on the visible ones.
struct Files {
    Encoded normal, aware, spent;
};

Result<Files> encode_files(const io::Volume& vol, const SceneBenchOptions& o) {
    auto normal = encode_for(vol, o.keep, nullptr, false);
    if (!normal.ok()) return normal.status();
    auto aware = encode_for(vol, o.keep, &o.scene, false);
    if (!aware.ok()) return aware.status();
    auto spent = encode_for(vol, o.keep, &o.scene, true);
    if (!spent.ok()) return spent.status();
    return Files{std::move(normal).value(), std::move(aware).value(), std::move(spent).value()};
}

std::string summary(const SceneBenchOptions& o, const Files& f, uint64_t blocks) {
    const double smaller = 100.0 * (1 - double(f.aware.bytes.size()) / double(f.normal.bytes.size()));
    return strf(
               "keep %s, scene %s: normal %s bytes, scene-aware %s bytes (%.1f%% smaller); %s of %s blocks "
               "hidden, "
               "%s details dropped\n\n",
               format_number(o.keep).c_str(), o.scene_label.c_str(),
               with_commas(f.normal.bytes.size()).c_str(), with_commas(f.aware.bytes.size()).c_str(), smaller,
               with_commas(f.aware.stats.hidden_blocks).c_str(), with_commas(blocks).c_str(),
               with_commas(f.aware.stats.dropped_details).c_str()) +
           strf(
               "with --scene-spend (as many details as the normal file, on the visible blocks): %s bytes\n\n",
               with_commas(f.spent.bytes.size()).c_str()) +
           "| rendered with | in the scene | normal PSNR dB | scene-aware PSNR dB | --scene-spend PSNR dB | "
           "warning |\n"
           "|---|---|---:|---:|---:|---|\n";
}

Result<CompressedVolume> open(const Encoded& e) {
    return CompressedVolume::from_bytes(e.bytes.data(), e.bytes.size());
}

}  // namespace

Status run_scene_bench(const io::Volume& vol, const std::string& input, const SceneBenchOptions& o) {
    auto files = encode_files(vol, o);
    if (!files.ok()) return with_subject(input, files.status());
    auto cn = open(files->normal), ca = open(files->aware), cs = open(files->spent);
    if (!cn.ok() || !ca.ok() || !cs.ok())
        return Status(ErrorCode::kCorrupt, input + ": a file written here does not open");
    auto cam = render::camera_view(vol.dims, vol.spacing, "front");
    if (!cam.ok()) return with_subject(input, cam.status());
    if (o.out) o.out(summary(o, *files, cn->info().blocks));
    render::VolumeRenderer rr(vol.view()), rn(*cn), ra(*ca), rs(*cs);
    for (const NamedTransferFunction& tf : o.tfs) {
        auto ref = rr.render(*cam, tf.second, o.render);
        auto in = rn.render(*cam, tf.second, o.render);
        auto ia = ra.render(*cam, tf.second, o.render);
        auto is = rs.render(*cam, tf.second, o.render);
        if (!ref.ok() || !in.ok() || !ia.ok() || !is.ok())
            return Status(ErrorCode::kInvalidArgument, input + ": render failed");
        bool member = false;
        for (const std::string& s : o.scene_names) member = member || s == tf.first;
        const bool warning = o.warns && o.warns(*ca, tf.second);
        if (o.out)
            o.out(strf("| %s | %s | %s | %s | %s | %s |\n", tf.first.c_str(), member ? "yes" : "no",
                       num(render::image_psnr(*ref, *in)).c_str(), num(render::image_psnr(*ref, *ia)).c_str(),
                       num(render::image_psnr(*ref, *is)).c_str(), warning ? "yes" : "no"));
    }
    return Status::Ok();
}

}  // namespace wvol::eval
