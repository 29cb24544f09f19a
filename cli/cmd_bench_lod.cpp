// `wvol bench lod`: the level-of-detail benchmark of wvol/eval/bench_lod.h, its CSV and charts.
#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "app.h"
#include "commands.h"
#include "wvol/eval/bench_lod.h"
#include "wvol/eval/gnuplot.h"
#include "wvol/scene.h"

namespace wvol::cli {

int cmd_bench_lod(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{
        "Level-of-detail benchmark: render time against image PSNR of --lod 0, 1, 2 and auto per image size.",
        tool};
    std::string input, tfs = "skin,bone", sizes = "128x128,256x256,512x1024,2048x2048",
                       csv_path = "bench/results/lod-vhm_head.csv", charts_dir = "bench/charts",
                       script = "bench/lod.gp", title = "vhm_head";
    eval::LodBenchOptions o;
    double keep = 7;
    bool force = false;
    app.add_option("INPUT", input, "original volume (.nrrd/.nhdr, any format wvol-encode reads)")->required();
    app.add_option("--keep", keep, "keep of the .wvol rendered (default 7)");
    app.add_option("--tf", tfs, "transfer functions, comma-separated (default skin,bone)");
    app.add_option("--sizes", sizes,
                   "image sizes WxH, comma-separated (default 128x128,256x256,512x1024,2048x2048)");
    std::string errors = "1,2";
    app.add_option("--lod-error", errors, "pixel budgets of --lod auto, a row each, comma-separated (default 1,2)");
    app.add_option("--frames", o.frames, "frames per contender after the first; medians (default 5)")
        ->check(CLI::Range(1, 100));
    app.add_option("-T,--threads", o.threads, "render threads (default 2)")->check(CLI::Range(1, 1024));
    app.add_option("--csv", csv_path, "CSV for the charts (default bench/results/lod-vhm_head.csv)");
    app.add_option("--charts", charts_dir, "folder for the charts (default bench/charts; '' for none)");
    app.add_option("--script", script, "gnuplot script (default bench/lod.gp)");
    app.add_option("--title", title, "data set name in the charts (default vhm_head)");
    std::string old_csv = "bench/results/lod-vhm_head-expanded.csv";
    app.add_option("--old", old_csv,
                   "CSV of an earlier design to chart beside (default bench/results/lod-vhm_head-expanded.csv)");
    app.add_flag("-f,--force", force, "overwrite the CSV");
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    const auto budgets = parse_number_list(errors);
    if (!budgets || budgets->empty() ||
        std::any_of(budgets->begin(), budgets->end(), [](double v) { return !(v > 0 && v <= 1e6); }))
        return report_error(tool, errors, "--lod-error takes pixel budgets in (0, 1e6]"), kExitUsage;
    o.lod_errors = *budgets;
    if (!force && path_exists(csv_path))
        return report_error(tool, csv_path, "already exists (use -f to overwrite)");

    auto vol = io::read_volume(input, std::nullopt);
    if (!vol.ok()) return report_error(tool, input, vol.status());
    auto bench = eval::LodBench::open(*vol, input, keep);
    if (!bench.ok()) return report_error(tool, "", bench.status());
    std::string csv = eval::LodBench::csv_header();
    print_now(eval::LodBench::table_header());
    o.log = stderr_log(tool);
    o.out = print_now;
    for (const std::string& tfn : split_list(tfs)) {
        auto tf = render::resolve_transfer_function(tfn);
        if (!tf.ok()) return report_error(tool, tfn, tf.status());
        const eval::NamedTransferFunction named{tfn, std::move(tf).value()};
        for (const std::string& sz : split_list(sizes)) {
            eval::ImageSize size{sz};
            if (!parse_size(sz, size.width, size.height) || size.width == 0 || size.height == 0)
                return report_error(tool, sz, "sizes are WIDTHxHEIGHT"), kExitUsage;
            Status s = bench->run(named, size, o, csv);
            if (!s.ok()) return report_error(tool, "", s);
        }
    }

    std::error_code ec;
    if (auto parent = std::filesystem::path(csv_path).parent_path(); !parent.empty())
        std::filesystem::create_directories(parent, ec);
    Status ws = io::write_file_atomic(csv_path, reinterpret_cast<const uint8_t*>(csv.data()), csv.size(),
                                      io::WriteOptions{true});
    if (!ws.ok()) return report_error(tool, csv_path, ws);
    if (charts_dir.empty()) return kExitOk;
    const std::string vars = "csv=" + eval::gnuplot_quote(csv_path) +
                             "; outdir=" + eval::gnuplot_quote(charts_dir) +
                             "; dataset=" + eval::gnuplot_quote(title) +
                             "; keep=" + eval::gnuplot_quote(eval::format_number(keep)) +
                             (path_exists(old_csv) ? "; old=" + eval::gnuplot_quote(old_csv) : std::string());
    Status cs = eval::draw_charts(script, charts_dir, vars, stderr_log(tool));
    return cs.ok() ? kExitOk : report_error(tool, "", cs);
}

}  // namespace wvol::cli
