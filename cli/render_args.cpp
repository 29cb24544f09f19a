#include "render_args.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>

namespace wvol::cli {

namespace {

std::optional<render::Vec3> parse_vec3(const std::string& s) {
    render::Vec3 v;
    char tail;
    if (std::sscanf(s.c_str(), "%lf,%lf,%lf%c", &v.x, &v.y, &v.z, &tail) != 3) return std::nullopt;
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) return std::nullopt;
    return v;
}

// The shortest text that reads back as the same double.
std::string exact(double v) {
    char b[32];
    const auto r = std::to_chars(b, b + sizeof b, v);
    return std::string(b, r.ptr);
}

std::string vec3_text(const render::Vec3& v) { return exact(v.x) + "," + exact(v.y) + "," + exact(v.z); }

}  // namespace

bool ends_with(const std::string& s, const char* suffix) {
    const size_t n = std::strlen(suffix);
    return s.size() >= n && s.compare(s.size() - n, n, suffix) == 0;
}

void add_render_flags(CLI::App& app, RenderArgs& a) {
    app.add_option("INPUT", a.input,
                   ".wvol file, or an original volume: .nrrd, .nhdr, .mha, .mhd, .nii, .nii.gz, a directory "
                   "of DICOM slices, or raw with --dims and --type")
        ->required();
    app.add_option("-o,--output", a.output, "image: .png (sRGB, 8-bit) or .exr (linear, premultiplied)")
        ->required();
    app.add_option("--tf", a.tf_arg,
                   "transfer function: skin, bone, muscle, or a ParaView JSON / Slicer XML file");
    app.add_option("--tf-name", a.tf_name, "preset name inside a --tf file holding several");
    app.add_option("--size", a.size, "image WIDTHxHEIGHT (default 512x1024)");
    app.add_option("--view", a.view, "front, back, left, right, top, bottom (default front)");
    app.add_option("--azimuth", a.azimuth, "orbit from the front view about +z, degrees");
    app.add_option("--elevation", a.elevation, "orbit: tilt towards +z, degrees");
    app.add_option("--eye", a.eye_s,
                   "camera position X,Y,Z in mm, in the patient frame (LPS, as the file's origin and\n"
                   "direction place the volume), with --at and --up");
    app.add_option("--at", a.at_s, "camera target X,Y,Z in mm (patient frame)");
    app.add_option("--up", a.up_s, "camera up vector X,Y,Z (patient frame)");
    app.add_option("--fov", a.fov, "vertical field of view, degrees (default 30)");
    app.add_flag("--ortho", a.ortho, "orthographic projection");
    app.add_option("--ortho-scale", a.ortho_scale,
                   "--ortho: half the view's height in mm (VTK's ParallelScale; default: the radius\n"
                   "of the volume's bounding sphere, as the named views use)")
        ->check(CLI::Range(1e-9, 1e12));
    app.add_option("--step", a.step, "sample distance in voxels (default 1)");
    app.add_option("--shading", a.shading, "on|off (default on)")->check(CLI::IsMember({"on", "off"}));
    app.add_option("--ert", a.ert, "early ray termination opacity (default 0.99; 1 disables)");
    app.add_option("--tile", a.tile, "tile size 16 or 32 (default 32)")->check(CLI::IsMember({16u, 32u}));
    app.add_option("-T,--threads", a.threads, "render threads, 0 = all cores")->check(CLI::Range(0, 1024));
    app.add_option("--method", a.method, "object (the paper's) or ray (the reference)")
        ->check(CLI::IsMember({"object", "ray"}));
    app.add_option("--kernel", a.kernel,
                   "object order's sampling loop: avx2 (eight rays at a time), scalar, or auto: avx2 where\n"
                   "the CPU has it (the same image to the bit either way; default auto)")
        ->check(CLI::IsMember({"auto", "scalar", "avx2"}));
    app.add_option(
           "--lod", a.lod,
           "level of detail: 0 (voxels), 1 (2^3 averages), 2 (4^3 cell averages), or auto: per block the\n"
           "coarsest level whose averaged voxel stays within --lod-error pixels on screen (default 0)")
        ->check(CLI::IsMember({"0", "1", "2", "auto"}));
    app.add_option("--lod-error", a.lod_error,
                   "--lod auto: largest on-screen size of an averaged voxel, pixels (default 1)")
        ->check(CLI::Range(1e-6, 1e6));
    app.add_option("--budget-ms", a.budget_ms,
                   "--lod auto over --frames: a frame time to keep within; later frames coarsen (the\n"
                   "smallest blocks on screen first) while frames run over it (default 0: none)")
        ->check(CLI::Range(0.0, 1e7));
    app.add_option("--frames", a.frames,
                   "render N more frames with the same renderer and report their median time")
        ->check(CLI::Range(0, 1000));
    app.add_flag("--stats", a.stats, "print timings and counters");
    app.add_flag("--json", a.json, "print the statistics as one JSON object");
    app.add_flag("-v,--verbose", a.verbose, "echo every effective parameter");
    app.add_flag("-f,--force", a.force, "overwrite an existing output");
    app.add_flag("--exr-float", a.exr_float, "EXR with 32-bit float channels (default half)");
    a.raw_opts.add(app, "INPUT");
    add_max_voxels_option(app, a.max_voxels);
    add_cache_option(app, a.cache_bytes);
    app.add_option("--replicate", a.replicate,
                   "under mpirun: broadcast (rank 0 reads the .wvol and sends its bytes) or read (every rank "
                   "reads it)")
        ->check(CLI::IsMember({"broadcast", "read"}));
}

int render_options(const RenderArgs& a, render::RenderOptions& ro) {
    if (!parse_size(a.size, ro.width, ro.height))
        return report_error(a.tool, "", "--size takes WIDTHxHEIGHT, e.g. 512x1024"), kExitUsage;
    ro.tile = a.tile;
    ro.threads = a.threads;
    ro.step = a.step;
    ro.ert_threshold = a.ert;
    ro.method = a.method == "ray" ? render::Method::kRayOrder : render::Method::kObjectOrder;
    ro.kernel = a.kernel == "avx2"     ? render::Kernel::kAvx2
                : a.kernel == "scalar" ? render::Kernel::kScalar
                                       : render::Kernel::kAuto;
    if (!render::kernel_available(ro.kernel))
        return report_error(a.tool, "", "--kernel avx2: this CPU or build has no AVX2 kernel"), kExitUsage;
    ro.lod = a.lod == "auto" ? render::kLodAuto : std::stoi(a.lod);
    ro.lod_error = a.lod_error;
    ro.budget_ms = a.budget_ms;
    if (ro.budget_ms > 0 && ro.lod != render::kLodAuto)
        return report_error(a.tool, "", "--budget-ms needs --lod auto"), kExitUsage;
    if (ro.lod != 0 && ro.method == render::Method::kRayOrder)
        return report_error(a.tool, "",
                            "--lod needs --method object (the ray-order reference renders voxels only)"),
               kExitUsage;
    return -1;
}

int make_camera(const RenderArgs& a, const CLI::App& app, const render::VolumeGeometry& geometry,
                render::Camera& cam) {
    if (app.count("--ortho-scale") && !a.ortho)
        return report_error(a.tool, "", "--ortho-scale needs --ortho"), kExitUsage;
    if (!a.eye_s.empty() || !a.at_s.empty() || !a.up_s.empty()) {
        auto e = parse_vec3(a.eye_s), at = parse_vec3(a.at_s), u = parse_vec3(a.up_s);
        if (!e || !at || !u)
            return report_error(a.tool, "", "--eye, --at and --up each take X,Y,Z, all three"), kExitUsage;
        cam.eye = *e;
        cam.at = *at;
        cam.up = *u;
        cam.fov_deg = a.fov;
        cam.orthographic = a.ortho;
        // Frame the volume as the named views do.
        if (a.ortho)
            cam.ortho_half_height = render::camera_view(geometry, "front", a.fov, true)->ortho_half_height;
    } else if (app.count("--azimuth") || app.count("--elevation")) {
        cam = render::camera_orbit(geometry, a.azimuth, a.elevation, a.fov, a.ortho);
    } else {
        auto c = render::camera_view(geometry, a.view, a.fov, a.ortho);
        if (!c.ok()) return report_error(a.tool, "", c.status().message()), kExitUsage;
        cam = *c;
    }
    if (app.count("--ortho-scale")) cam.ortho_half_height = a.ortho_scale;
    return -1;
}

void print_parameters(const RenderArgs& a, int ranks, const render::VolumeGeometry& g,
                      const render::TransferFunction& tf, const render::RenderOptions& ro,
                      const render::Camera& cam) {
    const char* t = a.tool.c_str();
    if (ranks > 1) std::fprintf(stderr, "%s: %d ranks, replicate %s\n", t, ranks, a.replicate.c_str());
    std::string placement;  // only where the file places the volume
    if (!is_default_placement(g.origin, g.direction)) {
        const double* d = g.direction;
        placement = eval::strf(", origin %g %g %g, direction %g %g %g %g %g %g %g %g %g", g.origin[0],
                               g.origin[1], g.origin[2], d[0], d[1], d[2], d[3], d[4], d[5], d[6], d[7],
                               d[8]);
    }
    std::fprintf(stderr,
                 "%s: input %s (%ux%ux%u, spacing %g %g %g%s), output %s\n"
                 "%s: tf %s (shading %s, unit distance %g), size %ux%u, tile %u, threads %d, method %s\n"
                 "%s: camera eye %s at %s up %s, %s %s, step %g voxels, ert %g\n",
                 t, a.input.c_str(), g.dims.x, g.dims.y, g.dims.z, g.spacing[0], g.spacing[1], g.spacing[2],
                 placement.c_str(), a.output.c_str(), t, tf.name.c_str(), tf.shade ? "on" : "off",
                 tf.opacity_unit_distance, ro.width, ro.height, ro.tile, ro.threads, a.method.c_str(), t,
                 vec3_text(cam.eye).c_str(), vec3_text(cam.at).c_str(), vec3_text(cam.up).c_str(),
                 cam.orthographic ? "ortho half height" : "fov",
                 exact(cam.orthographic ? cam.ortho_half_height : cam.fov_deg).c_str(), ro.step,
                 ro.ert_threshold);
    std::fprintf(stderr, "%s: lod %s, lod error %g px, budget %g ms\n", t, a.lod.c_str(), a.lod_error,
                 a.budget_ms);
}

}  // namespace wvol::cli
