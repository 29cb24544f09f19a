// `wvol render IN -o OUT.png|OUT.exr`: direct volume rendering of a .wvol file (the
// paper's object-order ray caster), or of an original volume (the baseline/reference).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>
#include <thread>

#include <fcntl.h>
#include <unistd.h>

#include "app.h"
#include "commands.h"
#include "wvol/distributed.h"
#include "wvol/image_io.h"
#include "wvol/render.h"
#include "wvol/scene.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::cli {
namespace {

bool ends_with(const std::string& s, const char* suffix) {
    const size_t n = std::strlen(suffix);
    return s.size() >= n && s.compare(s.size() - n, n, suffix) == 0;
}

bool is_wvol(const std::string& path) { return ends_with(path, ".wvol"); }

std::optional<render::Vec3> parse_vec3(const std::string& s) {
    render::Vec3 v;
    char tail;
    if (std::sscanf(s.c_str(), "%lf,%lf,%lf%c", &v.x, &v.y, &v.z, &tail) != 3) return std::nullopt;
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) return std::nullopt;
    return v;
}

std::string vec3_text(const render::Vec3& v) {
    char b[96];
    std::snprintf(b, sizeof b, "%g,%g,%g", v.x, v.y, v.z);
    return b;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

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

}  // namespace

int cmd_render(int argc, char** argv) {
    const std::string tool = argv[0];
    render::Distributed dist;  // MPI when started by mpirun/mpiexec; else one rank
    QuietStderr quiet(dist.active() && dist.rank() != 0);
    CLI::App app{"Render a volume with the paper's object-order ray caster: tiles from a dynamic pool, a\n"
                 "min-max octree listed front to back, and an image-space quadtree for early ray termination.",
                 tool};
    std::string input, output, tf_arg = "skin", tf_name, size = "512x1024", view = "front", eye_s, at_s, up_s,
                                 shading = "on", method = "object", replicate = "broadcast", lod = "0";
    double azimuth = 0, elevation = 0, fov = 30, step = 1, ert = 0.99, lod_error = 1;
    bool ortho = false, stats = false, json = false, verbose = false, force = false, exr_float = false;
    uint32_t tile = 32;
    int threads = 0, frames = 0;
    RawInputOptions raw_opts;
    uint64_t max_voxels = kDefaultMaxVoxels;
    app.add_option("INPUT", input, ".wvol file, or an original volume (.nrrd, .nhdr, raw with --dims/--type)")->required();
    app.add_option("-o,--output", output, "image: .png (sRGB, 8-bit) or .exr (linear, premultiplied)")->required();
    app.add_option("--tf", tf_arg, "transfer function: skin, bone, muscle, or a ParaView JSON / Slicer XML file");
    app.add_option("--tf-name", tf_name, "preset name inside a --tf file holding several");
    app.add_option("--size", size, "image WIDTHxHEIGHT (default 512x1024)");
    app.add_option("--view", view, "front, back, left, right, top, bottom (default front)");
    app.add_option("--azimuth", azimuth, "orbit from the front view about +z, degrees");
    app.add_option("--elevation", elevation, "orbit: tilt towards +z, degrees");
    app.add_option("--eye", eye_s, "camera position X,Y,Z in mm (with --at and --up)");
    app.add_option("--at", at_s, "camera target X,Y,Z in mm");
    app.add_option("--up", up_s, "camera up vector X,Y,Z");
    app.add_option("--fov", fov, "vertical field of view, degrees (default 30)");
    app.add_flag("--ortho", ortho, "orthographic projection");
    app.add_option("--step", step, "sample distance in voxels (default 1)");
    app.add_option("--shading", shading, "on|off (default on)")->check(CLI::IsMember({"on", "off"}));
    app.add_option("--ert", ert, "early ray termination opacity (default 0.99; 1 disables)");
    app.add_option("--tile", tile, "tile size 16 or 32 (default 32)")->check(CLI::IsMember({16u, 32u}));
    app.add_option("-T,--threads", threads, "render threads, 0 = all cores")->check(CLI::Range(0, 1024));
    app.add_option("--method", method, "object (the paper's) or ray (the reference)")
        ->check(CLI::IsMember({"object", "ray"}));
    app.add_option("--lod", lod,
                   "level of detail: 0 (voxels), 1 (2^3 averages), 2 (4^3 cell averages), or auto: per block the\n"
                   "level 2 where its 4-voxel averages stay within --lod-error pixels on screen, else 0 (default 0)")
        ->check(CLI::IsMember({"0", "1", "2", "auto"}));
    app.add_option("--lod-error", lod_error, "--lod auto: largest on-screen size of an averaged voxel, pixels (default 1)")
        ->check(CLI::Range(1e-6, 1e6));
    app.add_option("--frames", frames, "render N more frames with the same renderer and report their median time")
        ->check(CLI::Range(0, 1000));
    app.add_flag("--stats", stats, "print timings and counters");
    app.add_flag("--json", json, "print the statistics as one JSON object");
    app.add_flag("-v,--verbose", verbose, "echo every effective parameter");
    app.add_flag("-f,--force", force, "overwrite an existing output");
    app.add_flag("--exr-float", exr_float, "EXR with 32-bit float channels (default half)");
    raw_opts.add(app, "INPUT");
    app.add_option("--max-voxels", max_voxels, "refuse volumes with more voxels (default 2^34)");
    app.add_option("--replicate", replicate,
                   "under mpirun: broadcast (rank 0 reads the .wvol and sends its bytes) or read (every rank reads it)")
        ->check(CLI::IsMember({"broadcast", "read"}));
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;

    render::RenderOptions ro;
    {
        char x, tail;
        if (std::sscanf(size.c_str(), "%u%c%u%c", &ro.width, &x, &ro.height, &tail) != 3 || (x != 'x' && x != 'X'))
            return report_error(tool, "", "--size takes WIDTHxHEIGHT, e.g. 512x1024"), kExitUsage;
    }
    ro.tile = tile;
    ro.threads = threads;
    ro.step = step;
    ro.ert_threshold = ert;
    ro.method = method == "ray" ? render::Method::kRayOrder : render::Method::kObjectOrder;
    ro.lod = lod == "auto" ? render::kLodAuto : std::stoi(lod);
    ro.lod_error = lod_error;
    if (ro.lod != 0 && ro.method == render::Method::kRayOrder)
        return report_error(tool, "", "--lod needs --method object (the ray-order reference renders voxels only)"), kExitUsage;
    if (!ends_with(output, ".png") && !ends_with(output, ".exr"))
        return report_error(tool, output, "output must end in .png or .exr");
    // Rank 0 writes the image, so its view of the output decides, for every rank.
    if (!dist.agree(dist.rank() != 0 || force || !path_exists(output), tool + ": " + output + ": already exists (use -f to overwrite)"))
        return kExitData;

    // Transfer function: a preset name, else a file.
    auto resolved = render::resolve_transfer_function(tf_arg, tf_name);
    if (!resolved.ok()) return report_error(tool, tf_arg, resolved.status());
    render::TransferFunction tf = std::move(resolved).value();
    if (shading == "off") tf.shade = false;

    const auto t_open = std::chrono::steady_clock::now();
    std::optional<CompressedVolume> cv;
    io::Volume raw;
    Dims d;
    double spacing[3];
    double replicate_s = 0;
    if (is_wvol(input)) {
        OpenOptions oo;
        oo.threads = threads;
        oo.max_voxels = max_voxels;
        Result<CompressedVolume> v = Status(ErrorCode::kIo, "not opened");
        if (dist.active() && replicate == "broadcast") {
            // The paper's replication: the compressed bytes go to every rank's memory.
            quiet.restore();
            std::vector<uint8_t> bytes;
            const auto t_rep = std::chrono::steady_clock::now();
            if (!dist.broadcast_file(input, bytes, tool)) return kExitData;
            replicate_s = seconds_since(t_rep);
            v = CompressedVolume::from_bytes(bytes.data(), bytes.size(), oo);
        } else {
            const auto t_rep = std::chrono::steady_clock::now();
            v = CompressedVolume::open(input, oo);
            replicate_s = seconds_since(t_rep);
        }
        quiet.restore();
        if (!dist.agree(v.ok(), v.ok() ? "" : tool + ": " + input + ": " + v.status().message())) return kExitData;
        cv.emplace(std::move(v).value());
        if (dist.rank() == 0)
            if (auto warning = scene_warning(*cv, tf)) std::fprintf(stderr, "%s: %s: warning: %s\n", tool.c_str(), input.c_str(), warning->c_str());
        d = cv->info().dims;
        for (int i = 0; i < 3; ++i) spacing[i] = cv->info().spacing[i];
    } else {
        io::ReadLimits lim;
        lim.max_voxels = max_voxels;
        const std::optional<io::RawLayout> layout = raw_opts.layout();
        if (raw_opts.given() && !layout) return report_error(tool, "", RawInputOptions::kIncomplete), kExitUsage;
        auto v = io::read_volume(input, layout, lim);
        quiet.restore();
        if (!dist.agree(v.ok(), v.ok() ? "" : tool + ": " + input + ": " + v.status().message())) return kExitData;
        raw = std::move(v).value();
        d = raw.dims;
        for (int i = 0; i < 3; ++i) spacing[i] = raw.spacing[i];
    }
    const double open_s = seconds_since(t_open);

    render::Camera cam;
    if (!eye_s.empty() || !at_s.empty() || !up_s.empty()) {
        auto e = parse_vec3(eye_s), a = parse_vec3(at_s), u = parse_vec3(up_s);
        if (!e || !a || !u) return report_error(tool, "", "--eye, --at and --up each take X,Y,Z, all three"), kExitUsage;
        cam.eye = *e;
        cam.at = *a;
        cam.up = *u;
        cam.fov_deg = fov;
        cam.orthographic = ortho;
        // Frame the volume as the named views do.
        if (ortho) cam.ortho_half_height = render::camera_view(d, spacing, "front", fov, true)->ortho_half_height;
    } else if (app.count("--azimuth") || app.count("--elevation")) {
        cam = render::camera_orbit(d, spacing, azimuth, elevation, fov, ortho);
    } else {
        auto c = render::camera_view(d, spacing, view, fov, ortho);
        if (!c.ok()) return report_error(tool, "", c.status().message()), kExitUsage;
        cam = *c;
    }
    if (verbose && dist.rank() == 0) {
        if (dist.active())
            std::fprintf(stderr, "%s: %d ranks, replicate %s\n", tool.c_str(), dist.size(), replicate.c_str());
        std::fprintf(stderr,
                     "%s: input %s (%ux%ux%u, spacing %g %g %g), output %s\n"
                     "%s: tf %s (shading %s, unit distance %g), size %ux%u, tile %u, threads %d, method %s\n"
                     "%s: camera eye %s at %s up %s, %s %g, step %g voxels, ert %g\n",
                     tool.c_str(), input.c_str(), d.x, d.y, d.z, spacing[0], spacing[1], spacing[2], output.c_str(),
                     tool.c_str(), tf.name.c_str(), tf.shade ? "on" : "off", tf.opacity_unit_distance, ro.width,
                     ro.height, ro.tile, ro.threads, method.c_str(), tool.c_str(), vec3_text(cam.eye).c_str(),
                     vec3_text(cam.at).c_str(), vec3_text(cam.up).c_str(), cam.orthographic ? "ortho half height" : "fov",
                     cam.orthographic ? cam.ortho_half_height : cam.fov_deg, ro.step, ro.ert_threshold);
        std::fprintf(stderr, "%s: lod %s, lod error %g px\n", tool.c_str(), lod.c_str(), lod_error);
    }

    install_signal_handlers();
    render::RenderStats st;
    auto renderer = cv ? render::VolumeRenderer(*cv) : render::VolumeRenderer(raw.view());
    // Every rank renders the tiles it takes from one pool; rank 0 collects them. A frame's
    // time runs from a barrier to rank 0 holding every tile.
    const int my_threads = threads > 0 ? threads : int(std::max(1u, std::thread::hardware_concurrency()));
    const int all_threads = dist.sum(my_threads);
    std::unique_ptr<render::TilePool> pool = dist.active() ? dist.make_pool(all_threads) : nullptr;
    bool first_frame = true;
    auto frame = [&](render::RenderStats& fs, double& comm_s, double& wall_s) -> Result<render::Image> {
        if (!first_frame) dist.reset_pool();  // ends with a barrier
        first_frame = false;
        const auto t0 = std::chrono::steady_clock::now();
        auto im = renderer.render(cam, tf, ro, &fs, pool.get());
        if (!dist.agree(im.ok(), im.ok() ? "" : tool + ": " + input + ": " + im.status().message()))
            return Status(ErrorCode::kInvalidArgument, "");  // reported
        const auto t_gather = std::chrono::steady_clock::now();
        dist.gather_tiles(*im, ro.tile, fs.tile_times);
        comm_s = dist.pool_seconds() + seconds_since(t_gather);
        wall_s = seconds_since(t0);
        return im;
    };
    double comm_s = 0, first_wall_s = 0;
    auto img = frame(st, comm_s, first_wall_s);
    if (!img.ok()) return kExitData;
    // Further frames reuse the renderer; their median is the per-frame time, and the last
    // one's tiles, render and communication times are reported (free of the first frame's
    // allocations).
    std::vector<double> frame_s;
    std::vector<render::RenderStats::TileTime> last_tile_times = st.tile_times;
    double last_tiles = double(st.tiles), last_render_s = st.seconds_render, last_comm_s = comm_s;
    for (int f = 0; f < frames; ++f) {
        render::RenderStats fs;
        double fc = 0, fw = 0;
        auto again = frame(fs, fc, fw);
        if (!again.ok()) return kExitData;
        frame_s.push_back(fw);
        last_tile_times = std::move(fs.tile_times);
        last_tiles = double(fs.tiles);
        last_render_s = fs.seconds_render;
        last_comm_s = fc;
    }
    const std::vector<double> rank_tiles = dist.gather(last_tiles), rank_render = dist.gather(last_render_s),
                              rank_comm = dist.gather(last_comm_s);
    // Counters over all ranks (each rank counted its own tiles).
    auto total = [&](uint64_t v) {
        double t = 0;
        for (double x : dist.gather(double(v))) t += x;
        return uint64_t(t);
    };
    st.blocks_listed = total(st.blocks_listed);
    st.blocks_skipped_tf = total(st.blocks_skipped_tf);
    st.blocks_skipped_opaque = total(st.blocks_skipped_opaque);
    st.blocks_decoded = total(st.blocks_decoded);
    st.cells_decoded = total(st.cells_decoded);
    st.coefficients_decoded = total(st.coefficients_decoded);
    for (int l = 0; l < 3; ++l) {
        st.cells_at_level[l] = total(st.cells_at_level[l]);
        st.blocks_at_level[l] = total(st.blocks_at_level[l]);
    }
    {
        double fp = 0;
        for (double x : dist.gather(st.lod_footprint_px)) fp = std::max(fp, x);
        st.lod_footprint_px = fp;
    }
    st.samples = total(st.samples);
    st.rays_terminated = total(st.rays_terminated);
    st.tiles_stopped_opaque = total(st.tiles_stopped_opaque);
    st.tiles = total(st.tiles);
    std::sort(frame_s.begin(), frame_s.end());
    const double frame_median = frame_s.empty() ? 0.0 : frame_s[frame_s.size() / 2];
    if (dist.rank() != 0) return kExitOk;
    Status ws = io::write_rgba_image(output, img->width, img->height, img->rgba.data(), force, exr_float);
    if (!ws.ok()) return report_error(tool, output, ws);

    if (json) {
        nlohmann::json j;
        j["input"] = input;
        j["output"] = output;
        j["width"] = img->width;
        j["height"] = img->height;
        j["method"] = method;
        j["tile"] = ro.tile;
        j["seconds"] = {{"open", open_s}, {"octree", st.seconds_octree}, {"render", st.seconds_render}};
        j["seconds"]["first_frame"] = first_wall_s;
        if (frames > 0) j["seconds"]["frame_median"] = frame_median, j["frames"] = frames;
        j["tiles"] = st.tiles;
        j["tiles_per_thread"] = st.tiles_per_thread;
        j["blocks_listed"] = st.blocks_listed;
        j["blocks_skipped_tf"] = st.blocks_skipped_tf;
        j["blocks_skipped_opaque"] = st.blocks_skipped_opaque;
        j["blocks_decoded"] = st.blocks_decoded;
        j["cells_decoded"] = st.cells_decoded;
        j["lod"] = lod;
        j["lod_error_px"] = lod_error;
        j["cells_at_level"] = {st.cells_at_level[0], st.cells_at_level[1], st.cells_at_level[2]};
        j["blocks_at_level"] = {st.blocks_at_level[0], st.blocks_at_level[1], st.blocks_at_level[2]};
        j["lod_footprint_px"] = st.lod_footprint_px;
        j["coefficients_decoded"] = st.coefficients_decoded;
        j["samples"] = st.samples;
        j["rays_terminated"] = st.rays_terminated;
        j["tiles_stopped_opaque"] = st.tiles_stopped_opaque;
        // Per-tile render times of this process, of the last frame (for `wvol bench
        // mpi-model`: with --frames, free of the first frame's allocations).
        // Each entry: [tile, seconds, empty], empty when all its pixels are 0 (such tiles
        // cross the network as an index alone).
        nlohmann::json tt = nlohmann::json::array();
        const uint32_t ntx = (img->width + ro.tile - 1) / ro.tile;
        for (const auto& t : last_tile_times) {
            const uint32_t x0 = uint32_t(t.tile % ntx) * ro.tile, y0 = uint32_t(t.tile / ntx) * ro.tile;
            bool empty = true;
            for (uint32_t y = y0; y < std::min(y0 + ro.tile, img->height) && empty; ++y)
                for (uint32_t x = x0; x < std::min(x0 + ro.tile, img->width) && empty; ++x)
                    for (int c = 0; c < 4; ++c) empty = empty && img->rgba[(size_t(y) * img->width + x) * 4 + c] == 0;
            tt.push_back({t.tile, t.seconds, empty});
        }
        j["tile_seconds"] = tt;
        if (dist.active()) {
            j["ranks"] = dist.size();
            j["replicate"] = replicate;
            j["seconds"]["replicate"] = replicate_s;
            j["rank_tiles"] = rank_tiles;
            j["rank_render_s"] = rank_render;
            j["rank_comm_s"] = rank_comm;
            std::vector<double> ratio;
            for (size_t r = 0; r < rank_comm.size(); ++r)
                ratio.push_back(rank_render[r] > 0 ? rank_comm[r] / rank_render[r] : 0.0);
            j["rank_comm_ratio"] = ratio;
        }
        std::printf("%s\n", j.dump(1).c_str());
    } else if (stats) {
        std::string per;
        for (uint64_t t : st.tiles_per_thread) per += (per.empty() ? "" : " ") + std::to_string(t);
        std::printf("image:        %ux%u -> %s\n", img->width, img->height, output.c_str());
        std::printf("time:         open %.3f s, octree %.3f s, render %.3f s\n", open_s, st.seconds_octree,
                    st.seconds_render);
        if (frames > 0) std::printf("frames:       %d more, median %.4f s per frame\n", frames, frame_median);
        std::printf("tiles:        %llu (per thread: %s)\n", (unsigned long long)st.tiles, per.c_str());
        std::printf("blocks:       %llu listed, %llu skipped by the TF, %llu skipped as opaque, %llu decoded\n",
                    (unsigned long long)st.blocks_listed, (unsigned long long)st.blocks_skipped_tf,
                    (unsigned long long)st.blocks_skipped_opaque, (unsigned long long)st.blocks_decoded);
        std::printf("cells:        %llu decoded (%llu coefficients)\n", (unsigned long long)st.cells_decoded,
                    (unsigned long long)st.coefficients_decoded);
        if (ro.lod != 0)
            std::printf("lod:          %s: blocks at levels 0/1/2: %llu/%llu/%llu, cells %llu/%llu/%llu; "
                        "largest averaged voxel %.2f px\n",
                        lod.c_str(), (unsigned long long)st.blocks_at_level[0], (unsigned long long)st.blocks_at_level[1],
                        (unsigned long long)st.blocks_at_level[2], (unsigned long long)st.cells_at_level[0],
                        (unsigned long long)st.cells_at_level[1], (unsigned long long)st.cells_at_level[2],
                        st.lod_footprint_px);
        std::printf("samples:      %llu, %llu rays terminated early, %llu tiles stopped opaque\n",
                    (unsigned long long)st.samples, (unsigned long long)st.rays_terminated,
                    (unsigned long long)st.tiles_stopped_opaque);
        if (dist.active()) {
            std::printf("ranks:        %d, replicate %s %.3f s\n", dist.size(), replicate.c_str(), replicate_s);
            for (size_t r = 0; r < rank_tiles.size(); ++r)
                std::printf("rank %-3zu      %.0f tiles, render %.4f s, communication %.6f s (%.2e of render)\n", r,
                            rank_tiles[r], rank_render[r], rank_comm[r],
                            rank_render[r] > 0 ? rank_comm[r] / rank_render[r] : 0.0);
        }
    }
    return kExitOk;
}

}  // namespace wvol::cli
