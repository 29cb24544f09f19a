// `wvol bench render`: the render benchmark of wvol/eval/bench_render.h.
#include <cstdio>
#include <filesystem>

#include "app.h"
#include "commands.h"
#include "wvol/eval/bench_render.h"

namespace wvol::cli {

int cmd_bench_render(int argc, char** argv) {
    reuse_freed_frames();
    const std::string tool = argv[0];
    CLI::App app{
        "Render benchmark: wvol from .wvol at each keep, from raw, the ray-order reference, and VTK.", tool};
    std::string input, keeps = "3,7,10", tfs = "skin,bone", sizes = "512x1024", views = "front", vtk_script;
    eval::RenderBenchOptions o;
    o.out_dir = "bench/images";
    int threads = 2;
    uint32_t tile = 32;
    bool json = false, no_vtk = false, force = false;
    app.add_option("INPUT", input, "original volume (.nrrd/.nhdr)")->required();
    app.add_option("--keep", keeps, "keeps to render from (default 3,7,10)");
    app.add_option("--tf", tfs, "presets, comma-separated (default skin,bone)");
    app.add_option("--size", sizes, "image sizes WIDTHxHEIGHT, comma-separated (default 512x1024)");
    app.add_option("--view", views,
                   "views, comma-separated: front, oblique (35 degrees round, 25 up; default front)");
    app.add_option("--frames", o.frames, "frames per contender after the first; medians (default 5)")
        ->check(CLI::Range(1, 100));
    app.add_option("-T,--threads", threads, "render threads (default 2)")->check(CLI::Range(1, 1024));
    app.add_option("--tile", tile, "tile size (default 32)")->check(CLI::IsMember({16u, 32u}));
    app.add_option("--out", o.out_dir, "folder for the images (default bench/images)");
    app.add_option("--vtk-script", vtk_script, "path of vtk_render.py (default: bench/vtk_render.py)");
    app.add_option(
        "--vtk-prefix", o.vtk_prefix,
        "a VTK unpacked beside the system's (default /opt/wvol-vtk9.1, from scripts/install-vtk91.sh,\n"
        "where it exists; else the system's VTK)");
    app.add_flag("--no-vtk", no_vtk, "leave VTK out");
    app.add_flag("--json", json, "print JSON instead of a Markdown table");
    app.add_flag("-f,--force", force, "overwrite images");
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;

    o.sizes.clear();
    for (const std::string& one : split_list(sizes)) {
        eval::RenderBenchSize sz{};
        if (!parse_size(one, sz.width, sz.height) || sz.width == 0 || sz.height == 0)
            return report_error(tool, "", "--size takes WIDTHxHEIGHT, comma-separated"), kExitUsage;
        o.sizes.push_back(sz);
    }
    o.views = split_list(views);
    for (const std::string& v : o.views)
        if (v != "front" && v != "oblique")
            return report_error(tool, "", "--view takes front and oblique, comma-separated"), kExitUsage;
    if (o.vtk_prefix.empty()) o.vtk_prefix = "/opt/wvol-vtk9.1";
    o.render.threads = threads;
    o.render.tile = tile;
    auto keep_list = parse_number_list(keeps);
    if (!keep_list) return report_error(tool, "", "--keep takes numbers separated by commas"), kExitUsage;
    o.keeps = *keep_list;
    o.tfs = split_list(tfs);
    o.input = input;
    o.vtk_script = no_vtk ? "" : vtk_script.empty() ? "bench/vtk_render.py" : vtk_script;
    o.log = stderr_log(tool);
    std::error_code ec;
    std::filesystem::create_directories(o.out_dir, ec);
    if (ec) return report_error(tool, o.out_dir, "cannot create the folder: " + ec.message());

    auto vol = io::read_volume(input, std::nullopt);
    if (!vol.ok()) return report_error(tool, input, vol.status());
    auto entries = eval::run_render_bench(*vol, o);
    if (!entries.ok()) return report_error(tool, "", entries.status());
    if (json)
        std::printf("%s\n", eval::render_bench_json(*entries).dump(1).c_str());
    else
        std::fputs(eval::render_bench_table(*entries).c_str(), stdout);
    return kExitOk;
}

}  // namespace wvol::cli
