// `wvol bench scene`: the scene-aware encoding benchmark of wvol/eval/bench_scene.h.
#include "app.h"
#include "commands.h"
#include "scene.h"
#include "wvol/eval/bench_scene.h"

namespace wvol::cli {

int cmd_bench_scene(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{
        "Scene-aware encoding benchmark: a normal and a --scene encode at one keep, their sizes, and each\n"
        "file's image PSNR against the reference render of the original.",
        tool};
    std::string input, scene_tfs = "skin,bone", render_tfs = "skin,bone", size = "512x1024";
    eval::SceneBenchOptions o;
    int threads = 2;
    app.add_option("INPUT", input, "original volume")->required();
    app.add_option("--keep", o.keep, "keep of both files (default 7)");
    app.add_option("--scene", scene_tfs,
                   "the scene's transfer functions, comma-separated (default skin,bone)");
    app.add_option("--tf", render_tfs, "transfer functions to render with (default skin,bone)");
    app.add_option("--size", size, "image WIDTHxHEIGHT (default 512x1024)");
    app.add_option("-T,--threads", threads, "threads (default 2)")->check(CLI::Range(1, 1024));
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    render::RenderOptions& ro = o.render;
    if (!parse_size(size, ro.width, ro.height) || ro.width == 0 || ro.height == 0)
        return report_error(tool, size, "--size takes WIDTHxHEIGHT"), kExitUsage;
    ro.threads = threads;

    auto vol = io::read_volume(input, std::nullopt);
    if (!vol.ok()) return report_error(tool, input, vol.status());
    std::vector<eval::NamedTransferFunction> scene_list;
    if (!resolve_transfer_functions(tool, scene_tfs, scene_list)) return kExitData;
    std::vector<render::TransferFunction> scene_only;
    for (const auto& named : scene_list) scene_only.push_back(named.second);
    o.scene = make_scene(scene_only);
    o.scene_label = scene_tfs;
    o.scene_names = split_list(scene_tfs);
    if (!resolve_transfer_functions(tool, render_tfs, o.tfs)) return kExitData;
    o.warns = [](const CompressedVolume& cv, const render::TransferFunction& tf) {
        return scene_warning(cv, tf).has_value();
    };
    o.out = print_now;
    Status s = eval::run_scene_bench(*vol, input, o);
    return s.ok() ? kExitOk : report_error(tool, "", s);
}

}  // namespace wvol::cli
