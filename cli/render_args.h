// `wvol render`'s flags, its camera from them, and the echo of every effective parameter.
#pragma once

#include <string>

#include "app.h"
#include "wvol/render.h"

namespace wvol::cli {

struct RenderArgs {
    std::string tool, input, output, tf_arg = "skin", tf_name, size = "512x1024", view = "front", eye_s, at_s,
                                     up_s, shading = "on", method = "object", replicate = "broadcast",
                                     lod = "0", kernel = "auto";
    double azimuth = 0, elevation = 0, fov = 30, step = 1, ert = 0.99, lod_error = 1, budget_ms = 0;
    double ortho_scale = 0;  // --ortho-scale; 0: the named views' half height
    bool ortho = false, stats = false, json = false, verbose = false, force = false, exr_float = false;
    uint32_t tile = 32;
    int threads = 0, frames = 0;
    RawInputOptions raw_opts;
    uint64_t max_voxels = kDefaultMaxVoxels;
    uint64_t cache_bytes = 0;  // --cache: a lazy open
};

void add_render_flags(CLI::App& app, RenderArgs& a);

// The renderer's options from the flags; -1 when they are good, else the exit code.
int render_options(const RenderArgs& a, render::RenderOptions& ro);

bool ends_with(const std::string& s, const char* suffix);

// -1 with the camera of --eye/--at/--up, --azimuth/--elevation or --view (and
// --ortho-scale) for a volume placed as `geometry`, in its patient frame, else the exit code.
int make_camera(const RenderArgs& a, const CLI::App& app, const render::VolumeGeometry& geometry,
                render::Camera& cam);

// -v: every effective parameter on stderr (`ranks` > 1 under mpirun); the camera's numbers
// exactly (shortest round-trip), so --eye --at --up --fov or --ortho-scale repeat it.
void print_parameters(const RenderArgs& a, int ranks, const render::VolumeGeometry& geometry,
                      const render::TransferFunction& tf, const render::RenderOptions& ro,
                      const render::Camera& cam);

}  // namespace wvol::cli
