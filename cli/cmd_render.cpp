// `wvol render IN -o OUT.png|OUT.exr`: direct volume rendering of a .wvol file (the
// paper's object-order ray caster), or of an original volume (the baseline/reference).
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <optional>

#include "commands.h"
#include "render_args.h"
#include "render_output.h"
#include "wvol/distributed.h"
#include "wvol/eval/timing.h"
#include "wvol/image_io.h"
#include "wvol/render.h"
#include "wvol/scene.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::cli {
namespace {

using eval::seconds_since;

// Under MPI every rank checks the same arguments; only rank 0 says what is wrong with them.
class QuietStderr {
public:
    explicit QuietStderr(bool quiet) {
        if (!quiet) return;
        std::fflush(stderr);
        saved_ = dup(2);
        const int null = open("/dev/null", O_WRONLY);
        if (null >= 0) dup2(null, 2), close(null);
    }
    ~QuietStderr() { restore(); }
    void restore() {
        if (saved_ < 0) return;
        std::fflush(stderr);
        dup2(saved_, 2);
        close(saved_);
        saved_ = -1;
    }

private:
    int saved_ = -1;
};

// The input, opened on every rank: a .wvol (replicated as --replicate says) or a volume.
struct Input {
    std::optional<CompressedVolume> cv;
    io::Volume raw;
    render::VolumeGeometry geometry;  // the patient frame the camera is given in
    double open_s = 0, replicate_s = 0;
};

bool open_wvol(const RenderArgs& a, render::Distributed& dist, QuietStderr& quiet, Input& in) {
    OpenOptions oo;  // with cell ranges (eager only): the renderer skips cells by them
    oo.threads = a.threads;
    oo.max_voxels = a.max_voxels;
    oo.lazy = a.cache_bytes > 0;
    if (oo.lazy) oo.cache_bytes = a.cache_bytes;
    Result<CompressedVolume> v = Status(ErrorCode::kIo, "not opened");
    const auto t_rep = std::chrono::steady_clock::now();
    if (dist.active() && a.replicate == "broadcast") {
        // The paper's replication: the compressed bytes go to every rank's memory.
        quiet.restore();
        std::vector<uint8_t> bytes;
        if (!dist.broadcast_file(a.input, bytes, a.tool)) return false;
        in.replicate_s = seconds_since(t_rep);
        v = CompressedVolume::from_bytes(bytes.data(), bytes.size(), oo);
    } else {
        v = CompressedVolume::open(a.input, oo);
        in.replicate_s = seconds_since(t_rep);
    }
    quiet.restore();
    if (!dist.agree(v.ok(), v.ok() ? "" : a.tool + ": " + a.input + ": " + v.status().message()))
        return false;
    in.cv.emplace(std::move(v).value());
    in.geometry = in.cv->info();
    return true;
}

// -1 when the input is open on every rank, else the exit code.
int open_input(const RenderArgs& a, render::Distributed& dist, QuietStderr& quiet, const render::TransferFunction& tf,
               Input& in) {
    const auto t_open = std::chrono::steady_clock::now();
    if (ends_with(a.input, ".wvol")) {
        if (!open_wvol(a, dist, quiet, in)) return kExitData;
        if (dist.rank() == 0)
            if (auto warning = render::scene_warning(*in.cv, tf))
                std::fprintf(stderr, "%s: %s: warning: %s\n", a.tool.c_str(), a.input.c_str(),
                             warning->c_str());
    } else {
        const std::optional<io::RawLayout> layout = a.raw_opts.layout();
        if (a.raw_opts.given() && !layout)
            return report_error(a.tool, "", RawInputOptions::kIncomplete), kExitUsage;
        auto v = io::read_volume(a.input, layout, io::ReadLimits{a.max_voxels});
        quiet.restore();
        if (!dist.agree(v.ok(), v.ok() ? "" : a.tool + ": " + a.input + ": " + v.status().message()))
            return kExitData;
        in.raw = std::move(v).value();
        in.geometry = in.raw.view();
    }
    in.open_s = seconds_since(t_open);
    return -1;
}

// Every rank's counters of the first frame added up (each rank counted its own tiles).
void sum_over_ranks(render::Distributed& dist, render::RenderStats& st) {
    auto total = [&](uint64_t v) {
        double t = 0;
        for (double x : dist.gather(double(v))) t += x;
        return uint64_t(t);
    };
    for (uint64_t* c : {&st.blocks_listed, &st.blocks_skipped_tf, &st.blocks_skipped_opaque,
                        &st.blocks_decoded, &st.cells_decoded, &st.coefficients_decoded})
        *c = total(*c);
    for (int l = 0; l < 3; ++l) {
        st.cells_at_level[l] = total(st.cells_at_level[l]);
        st.blocks_at_level[l] = total(st.blocks_at_level[l]);
        st.samples_at_level[l] = total(st.samples_at_level[l]);
    }
    double fp = 0;
    for (double x : dist.gather(st.lod_footprint_px)) fp = std::max(fp, x);
    st.lod_footprint_px = fp;
    for (uint64_t* c : {&st.samples, &st.rays_terminated, &st.tiles_stopped_opaque, &st.tiles})
        *c = total(*c);
}

// Frames on every rank from one renderer. A frame's time runs from a barrier to rank 0
// holding every tile.
struct Frames {
    render::Distributed& dist;
    render::VolumeRenderer& renderer;
    const render::Camera& cam;
    const render::TransferFunction& tf;
    const render::RenderOptions& ro;
    std::unique_ptr<render::TilePool> pool;
    std::string error_prefix;  // "tool: input: "
    bool first = true;

    // An error is reported (once, by the lowest failing rank) before it returns.
    Result<render::Image> frame(render::RenderStats& fs, double& comm_s, double& wall_s) {
        if (!first) dist.reset_pool();  // ends with a barrier
        first = false;
        const auto t0 = std::chrono::steady_clock::now();
        auto im = renderer.render(cam, tf, ro, &fs, pool.get());
        if (!dist.agree(im.ok(), im.ok() ? "" : error_prefix + im.status().message()))
            return Status(ErrorCode::kInvalidArgument, "");  // reported
        const auto t_gather = std::chrono::steady_clock::now();
        dist.gather_tiles(*im, ro.tile, fs.tile_times);
        comm_s = dist.pool_seconds() + seconds_since(t_gather);
        wall_s = seconds_since(t0);
        return im;
    }
};

// The first frame, then `more` frames with the same renderer: their median is the
// per-frame time, and the last one's tiles, render and communication times are reported
// (free of the first frame's allocations). Fills r's timings, stats and per-rank figures.
Result<render::Image> render_all(int more, Frames& frames, RenderReport& r) {
    double comm_s = 0;
    auto img = frames.frame(r.stats, comm_s, r.first_frame_s);
    if (!img.ok()) return img;
    std::vector<double> frame_s;
    r.last_tile_times = r.stats.tile_times;
    double last_tiles = double(r.stats.tiles), last_render_s = r.stats.seconds_render, last_comm_s = comm_s;
    for (int f = 0; f < more; ++f) {
        render::RenderStats fs;
        double fc = 0, fw = 0;
        auto again = frames.frame(fs, fc, fw);
        if (!again.ok()) return again;
        frame_s.push_back(fw);
        r.last_tile_times = std::move(fs.tile_times);
        last_tiles = double(fs.tiles);
        last_render_s = fs.seconds_render;
        last_comm_s = fc;
    }
    render::Distributed& dist = frames.dist;
    r.rank_tiles = dist.gather(last_tiles);
    r.rank_render_s = dist.gather(last_render_s);
    r.rank_comm_s = dist.gather(last_comm_s);
    sum_over_ranks(dist, r.stats);
    std::sort(frame_s.begin(), frame_s.end());
    r.frame_median_s = frame_s.empty() ? 0.0 : frame_s[frame_s.size() / 2];
    return img;
}

}  // namespace

int cmd_render(int argc, char** argv) {
    reuse_freed_frames();
    render::Distributed dist;  // MPI when started by mpirun/mpiexec; else one rank
    QuietStderr quiet(dist.active() && dist.rank() != 0);
    RenderArgs a;
    a.tool = argv[0];
    CLI::App app{
        "Render a volume with the paper's object-order ray caster: tiles from a dynamic pool, a\n"
        "min-max octree listed front to back, and an image-space quadtree for early ray termination.",
        a.tool};
    add_render_flags(app, a);
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    const std::string& tool = a.tool;

    render::RenderOptions ro;
    if (int rc = render_options(a, ro); rc >= 0) return rc;
    // Each rank would coarsen by its own clock, and ranks must sample one field.
    if (ro.budget_ms > 0 && dist.size() > 1)
        return report_error(tool, "", "--budget-ms is for one process (not under mpirun)"), kExitUsage;
    if (!ends_with(a.output, ".png") && !ends_with(a.output, ".exr"))
        return report_error(tool, a.output, "output must end in .png or .exr");
    // Rank 0 writes the image, so its view of the output decides, for every rank.
    if (!dist.agree(dist.rank() != 0 || a.force || !path_exists(a.output),
                    tool + ": " + a.output + ": already exists (use -f to overwrite)"))
        return kExitData;

    // Transfer function: a preset name, else a file.
    auto resolved = render::resolve_transfer_function(a.tf_arg, a.tf_name);
    if (!resolved.ok()) return report_error(tool, a.tf_arg, resolved.status());
    render::TransferFunction tf = std::move(resolved).value();
    if (a.shading == "off") tf.shade = false;
    Input in;
    if (int rc = open_input(a, dist, quiet, tf, in); rc >= 0) return rc;
    render::Camera cam;
    if (int rc = make_camera(a, app, in.geometry, cam); rc >= 0) return rc;
    if (a.verbose && dist.rank() == 0) print_parameters(a, dist.size(), in.geometry, tf, ro, cam);

    install_signal_handlers();
    auto renderer = in.cv ? render::VolumeRenderer(*in.cv) : render::VolumeRenderer(in.raw.view());
    // Every rank renders the tiles it takes from one pool; rank 0 collects them.
    const int all_threads = dist.sum(eval::resolve_threads(a.threads));
    Frames frames{dist,
                  renderer,
                  cam,
                  tf,
                  ro,
                  dist.active() ? dist.make_pool(all_threads) : nullptr,
                  tool + ": " + a.input + ": "};
    RenderReport r;
    auto img = render_all(a.frames, frames, r);
    if (!img.ok()) return kExitData;
    if (dist.rank() != 0) return kExitOk;
    Status ws =
        io::write_rgba_image(a.output, img->width, img->height, img->rgba.data(), a.force, a.exr_float);
    if (!ws.ok()) return report_error(tool, a.output, ws);

    r.input = a.input;
    r.output = a.output;
    r.method = a.method;
    r.lod = a.lod;
    r.replicate = a.replicate;
    r.image = &*img;
    r.options = ro;
    r.open_s = in.open_s;
    r.replicate_s = in.replicate_s;
    r.frames = a.frames;
    r.ranks = dist.size();
    if (in.cv && in.cv->info().lazy) r.lazy = true, r.cache = in.cv->cache_stats();
    if (a.json)
        print_render_json(r);
    else if (a.stats)
        print_render_stats(r);
    return kExitOk;
}

}  // namespace wvol::cli
