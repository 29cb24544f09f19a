#include "wvol/eval/bench_scene.h"

#include <optional>

#include "wvol/eval/format.h"

namespace wvol::eval {
namespace {

Result<Encoded> encode_for(const io::Volume& v, double keep, const Scene* scene, bool spend) {
    EncodeOptions eo;
    eo.keep_percent = keep;
    if (scene) eo.scene = *scene;
    eo.spend_on_visible = spend;
    return encode(v.view(), eo);
}

Result<CompressedVolume> open_bytes(const Encoded& e) {
    return CompressedVolume::from_bytes(e.bytes.data(), e.bytes.size());
}

}  // namespace

struct SceneBench::State {
    double keep = 0;
    std::string input;
    Encoded normal, aware, spent;
    std::optional<CompressedVolume> cn, ca, cs;
    std::optional<render::VolumeRenderer> rr, rn, ra, rs;
    render::Camera cam;
};

SceneBench::SceneBench(std::unique_ptr<State> state) : state_(std::move(state)) {}
SceneBench::SceneBench(SceneBench&&) noexcept = default;
SceneBench::~SceneBench() = default;

Result<SceneBench> SceneBench::open(const io::Volume& vol, const std::string& input, double keep,
                                    const Scene& scene) {
    auto s = std::make_unique<State>();
    s->keep = keep;
    s->input = input;
    auto normal = encode_for(vol, keep, nullptr, false);
    if (!normal.ok()) return with_subject(input, normal.status());
    auto aware = encode_for(vol, keep, &scene, false);
    if (!aware.ok()) return with_subject(input, aware.status());
    auto spent = encode_for(vol, keep, &scene, true);
    if (!spent.ok()) return with_subject(input, spent.status());
    s->normal = std::move(normal).value();
    s->aware = std::move(aware).value();
    s->spent = std::move(spent).value();
    auto cn = open_bytes(s->normal), ca = open_bytes(s->aware), cs = open_bytes(s->spent);
    if (!cn.ok() || !ca.ok() || !cs.ok())
        return Status(ErrorCode::kCorrupt, input + ": a file written here does not open");
    auto cam = render::camera_view(vol.view(), "front");
    if (!cam.ok()) return with_subject(input, cam.status());
    s->cam = *cam;
    s->cn.emplace(std::move(cn).value());
    s->ca.emplace(std::move(ca).value());
    s->cs.emplace(std::move(cs).value());
    s->rr.emplace(vol.view());
    s->rn.emplace(*s->cn);
    s->ra.emplace(*s->ca);
    s->rs.emplace(*s->cs);
    return SceneBench(std::move(s));
}

std::string SceneBench::summary(const std::string& scene_label) const {
    const State& s = *state_;
    const double smaller = 100.0 * (1 - double(s.aware.bytes.size()) / double(s.normal.bytes.size()));
    return strf(
               "keep %s, scene %s: normal %s bytes, scene-aware %s bytes (%.1f%% smaller); %s of %s blocks "
               "hidden, %s details dropped\n\n",
               format_number(s.keep).c_str(), scene_label.c_str(), with_commas(s.normal.bytes.size()).c_str(),
               with_commas(s.aware.bytes.size()).c_str(), smaller,
               with_commas(s.aware.stats.hidden_blocks).c_str(), with_commas(s.cn->info().blocks).c_str(),
               with_commas(s.aware.stats.dropped_details).c_str()) +
           strf(
               "with --scene-spend (as many details as the normal file, on the visible blocks): %s bytes\n\n",
               with_commas(s.spent.bytes.size()).c_str()) +
           "| rendered with | in the scene | normal PSNR dB | scene-aware PSNR dB | --scene-spend PSNR dB | "
           "warning "
           "|\n|---|---|---:|---:|---:|---|\n";
}

Result<std::string> SceneBench::row(const NamedTransferFunction& tf, const render::RenderOptions& o,
                                    bool in_scene, bool warning) {
    State& s = *state_;
    auto ref = s.rr->render(s.cam, tf.second, o);
    auto in = s.rn->render(s.cam, tf.second, o);
    auto ia = s.ra->render(s.cam, tf.second, o);
    auto is = s.rs->render(s.cam, tf.second, o);
    if (!ref.ok() || !in.ok() || !ia.ok() || !is.ok())
        return Status(ErrorCode::kInvalidArgument, s.input + ": render failed");
    return strf("| %s | %s | %s | %s | %s | %s |\n", tf.first.c_str(), in_scene ? "yes" : "no",
                cell2(render::image_psnr(*ref, *in)).c_str(), cell2(render::image_psnr(*ref, *ia)).c_str(),
                cell2(render::image_psnr(*ref, *is)).c_str(), warning ? "yes" : "no");
}

const CompressedVolume& SceneBench::scene_aware() const {
    return *state_->ca;
}

}  // namespace wvol::eval
