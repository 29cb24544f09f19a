// `wvol bench scene`: the scene-aware encoding benchmark of wvol/eval/bench_scene.h.
#include <algorithm>

#include "app.h"
#include "commands.h"
#include "wvol/eval/bench_scene.h"
#include "wvol/scene.h"

namespace wvol::cli {

int cmd_bench_scene(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{
        "Scene-aware encoding benchmark: a normal and a --scene encode at one keep, their sizes, and each\n"
        "file's image PSNR against the reference render of the original.",
        tool};
    std::string input, scene_tfs = "skin,bone", render_tfs = "skin,bone", size = "512x1024";
    double keep = 7;
    int threads = 2;
    app.add_option("INPUT", input, "original volume")->required();
    app.add_option("--keep", keep, "keep of both files (default 7)");
    app.add_option("--scene", scene_tfs,
                   "the scene's transfer functions, comma-separated (default skin,bone)");
    app.add_option("--tf", render_tfs, "transfer functions to render with (default skin,bone)");
    app.add_option("--size", size, "image WIDTHxHEIGHT (default 512x1024)");
    app.add_option("-T,--threads", threads, "threads (default 2)")->check(CLI::Range(1, 1024));
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    render::RenderOptions o;
    if (!parse_size(size, o.width, o.height) || o.width == 0 || o.height == 0)
        return report_error(tool, size, "--size takes WIDTHxHEIGHT"), kExitUsage;
    o.threads = threads;

    auto vol = io::read_volume(input, std::nullopt);
    if (!vol.ok()) return report_error(tool, input, vol.status());
    const std::vector<std::string> scene_names = split_list(scene_tfs);
    std::vector<render::TransferFunction> scene_list;
    for (const std::string& n : scene_names) {
        auto tf = render::resolve_transfer_function(n);
        if (!tf.ok()) return report_error(tool, n, tf.status());
        scene_list.push_back(std::move(tf).value());
    }
    auto bench = eval::SceneBench::open(*vol, input, keep, render::make_scene(scene_list));
    if (!bench.ok()) return report_error(tool, "", bench.status());
    print_now(bench->summary(scene_tfs));
    for (const std::string& n : split_list(render_tfs)) {
        auto tf = render::resolve_transfer_function(n);
        if (!tf.ok()) return report_error(tool, n, tf.status());
        const bool in_scene = std::find(scene_names.begin(), scene_names.end(), n) != scene_names.end();
        const bool warning = render::scene_warning(bench->scene_aware(), *tf).has_value();
        auto row = bench->row({n, std::move(tf).value()}, o, in_scene, warning);
        if (!row.ok()) return report_error(tool, "", row.status());
        print_now(*row);
    }
    return kExitOk;
}

}  // namespace wvol::cli
