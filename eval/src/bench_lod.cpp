#include "wvol/eval/bench_lod.h"

#include <cmath>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "wvol/eval/format.h"
#include "wvol/eval/timing.h"
#include "wvol/wvol.h"

namespace wvol::eval {
namespace {

constexpr const char* kLodCsvHeader =
    "tf,width,height,lod,frame_s,psnr_db,psnr_vs_level0_db,cells0,cells1,cells2,coefficients,"
    "blocks0,blocks1,blocks2,footprint_px,psnr_supersampled_db,supersample,lod_error_px,samples0,samples1,"
    "samples2\n";

constexpr const char* kLodTableHeader =
    "| tf | size | lod | frame s | vs level 0 | image PSNR dB | PSNR against level 0 dB | PSNR against "
    "supersampled dB | blocks at 0/1/2 | samples at 0/1/2 | cells decoded at 0/1/2 | coefficients |\n"
    "|---|---|---|---:|---:|---:|---:|---:|---|---|---|---:|\n";

// One row of the table: a level (or auto at a pixel budget), its first frame's image and
// counters, and the times of the frames after it.
struct Contender {
    std::string lod;
    render::RenderOptions options;
    render::Image image;
    render::RenderStats stats;
    std::vector<double> seconds;
};

// Each contender's first frame, then `frames` rounds of one frame each, in turns: a change
// of load or clock during the run hits all of them alike.
Status time_in_turns(render::VolumeRenderer& r, const render::Camera& cam, const render::TransferFunction& tf,
                     int frames, std::vector<Contender>& all) {
    for (Contender& c : all) {
        auto im = r.render(cam, tf, c.options, &c.stats);
        if (!im.ok()) return im.status();
        c.image = std::move(im).value();
    }
    for (int i = 0; i < frames; ++i)
        for (Contender& c : all) {
            const auto t0 = now();
            auto im = r.render(cam, tf, c.options);
            if (!im.ok()) return im.status();
            c.seconds.push_back(seconds_since(t0));
        }
    return Status::Ok();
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
                out.rgba[(size_t(y / k) * out.width + x / k) * 4 + size_t(c)] +=
                    w * big.rgba[(size_t(y) * big.width + x) * 4 + size_t(c)];
    return out;
}

// What each level is compared with at one transfer function and image size.
struct References {
    render::Image full;                   // the original at level 0
    std::optional<render::Image> fine;    // the original at k times the size, box-filtered down
    uint32_t k = 4;                       // 1: no supersampled reference
    std::optional<render::Image> level0;  // the .wvol at level 0
    double level0_s = 0;
};

std::string csv_line(const std::string& tfn, const render::RenderOptions& o, const std::string& lod,
                     double frame_s, double psnr, double vs0, double vss, uint32_t k, const render::RenderStats& st) {
    return strf("%s,%u,%u,%s,%.6f,%.4f,%.4f,%llu,%llu,%llu,%llu,%llu,%llu,%llu,%.4f,%.4f,%u,%.4f,%llu,%llu,%llu\n",
                tfn.c_str(),
                o.width, o.height, lod.c_str(), frame_s, std::isinf(psnr) ? 999.0 : psnr,
                std::isinf(vs0) ? 999.0 : vs0, (unsigned long long)st.cells_at_level[0],
                (unsigned long long)st.cells_at_level[1], (unsigned long long)st.cells_at_level[2],
                (unsigned long long)st.coefficients_decoded, (unsigned long long)st.blocks_at_level[0],
                (unsigned long long)st.blocks_at_level[1], (unsigned long long)st.blocks_at_level[2],
                st.lod_footprint_px, vss, k, st.lod_error_px, (unsigned long long)st.samples_at_level[0],
                (unsigned long long)st.samples_at_level[1], (unsigned long long)st.samples_at_level[2]);
}

std::string table_row(const std::string& tfn, const std::string& size, const std::string& lod, double frame_s,
                      const References& refs, double psnr, double vs0, double vss,
                      const render::RenderStats& st) {
    return strf("| %s | %s | %s | %.4f | %.2f× | %s | %s | %s | %s/%s/%s | %s/%s/%s | %s/%s/%s | %s |\n",
                tfn.c_str(), size.c_str(), lod.c_str(), frame_s, frame_s / refs.level0_s, cell2(psnr).c_str(),
                cell2(vs0).c_str(), refs.fine ? (cell2(vss) + " (" + std::to_string(refs.k) + "×)").c_str() : "-",
                with_commas(st.blocks_at_level[0]).c_str(), with_commas(st.blocks_at_level[1]).c_str(),
                with_commas(st.blocks_at_level[2]).c_str(), with_commas(st.samples_at_level[0]).c_str(),
                with_commas(st.samples_at_level[1]).c_str(), with_commas(st.samples_at_level[2]).c_str(),
                with_commas(st.cells_at_level[0]).c_str(),
                with_commas(st.cells_at_level[1]).c_str(), with_commas(st.cells_at_level[2]).c_str(),
                with_commas(st.coefficients_decoded).c_str());
}

}  // namespace

struct LodBench::State {
    State(const io::Volume& vol, CompressedVolume compressed, const render::Camera& camera, std::string in)
        : cv(std::move(compressed)), raw(vol.view()), wvol(cv), cam(camera), input(std::move(in)) {}

    // The original at the image size, and rendered at k times the size (up to 16.8 M pixels)
    // and box-filtered down; k = 1 leaves the supersampled column out.
    Status references(const render::TransferFunction& tf, const render::RenderOptions& o, References& refs) {
        auto full = raw.render(cam, tf, o);
        if (!full.ok()) return full.status();
        refs.full = std::move(full).value();
        while (refs.k > 1 && uint64_t(o.width) * refs.k * o.height * refs.k > (uint64_t(1) << 24))
            refs.k /= 2;
        if (refs.k > 1) {
            render::RenderOptions so = o;
            so.width *= refs.k;
            so.height *= refs.k;
            auto big = raw.render(cam, tf, so);
            if (!big.ok()) return big.status();
            refs.fine = box_down(*big, refs.k);
        }
        return Status::Ok();
    }

    CompressedVolume cv;
    render::VolumeRenderer raw, wvol;
    render::Camera cam;
    std::string input;
};

LodBench::LodBench(std::unique_ptr<State> state) : state_(std::move(state)) {}
LodBench::LodBench(LodBench&&) noexcept = default;
LodBench::~LodBench() = default;

Result<LodBench> LodBench::open(const io::Volume& volume, const std::string& input, double keep) {
    EncodeOptions eo;
    eo.keep_percent = keep;
    auto enc = encode(volume.view(), eo);
    if (!enc.ok()) return with_subject(input, enc.status());
    auto cv = CompressedVolume::from_bytes(enc->bytes.data(), enc->bytes.size());
    if (!cv.ok()) return with_subject(input, cv.status());
    auto cam = render::camera_view(volume.view(), "front");
    if (!cam.ok()) return with_subject(input, cam.status());
    return LodBench(std::make_unique<State>(volume, std::move(cv).value(), *cam, input));
}

const char* LodBench::table_header() {
    return kLodTableHeader;
}

const char* LodBench::csv_header() {
    return kLodCsvHeader;
}

Status LodBench::run(const NamedTransferFunction& tf, const ImageSize& size, const LodBenchOptions& opt,
                     std::string& csv) {
    State& s = *state_;
    render::RenderOptions o;
    o.width = size.width;
    o.height = size.height;
    o.threads = opt.threads;
    if (opt.log) opt.log(tf.first + " " + size.text);
    References refs;
    if (Status st = s.references(tf.second, o, refs); !st.ok()) return with_subject(s.input, st);
    // Levels 0, 1 and 2, then auto at each pixel budget ("auto" at 1, "auto@E" else).
    std::vector<Contender> all;
    auto add = [&](std::string lod, int level, double error) {
        Contender c;
        c.lod = std::move(lod);
        c.options = o;
        c.options.lod = level;
        c.options.lod_error = error;
        all.push_back(std::move(c));
    };
    for (int l = 0; l <= 2; ++l) add(std::to_string(l), l, 1);
    for (double e : opt.lod_errors) add(e == 1 ? std::string("auto") : "auto@" + format_number(e), render::kLodAuto, e);
    if (Status st = time_in_turns(s.wvol, s.cam, tf.second, opt.frames, all); !st.ok())
        return with_subject(s.input, st);
    refs.level0 = all[0].image;
    refs.level0_s = median(all[0].seconds);
    for (const Contender& c : all) {
        const double frame_s = median(c.seconds);
        const double psnr = render::image_psnr(refs.full, c.image), vs0 = render::image_psnr(*refs.level0, c.image);
        const double vss = refs.fine ? render::image_psnr(*refs.fine, c.image) : NAN;
        csv += csv_line(tf.first, o, c.lod, frame_s, psnr, vs0, vss, refs.k, c.stats);
        if (opt.out) opt.out(table_row(tf.first, size.text, c.lod, frame_s, refs, psnr, vs0, vss, c.stats));
    }
    return Status::Ok();
}

}  // namespace wvol::eval
