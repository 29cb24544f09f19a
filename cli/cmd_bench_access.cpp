// `wvol bench access`: the random-access benchmark of wvol/eval/bench_access.h.
#include <iostream>

#include "app.h"
#include "commands.h"
#include "wvol/eval/bench_access.h"

namespace wvol::cli {

int cmd_bench_access(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{
        "Random-access benchmark (the paper's Table 2): raw array, wvol at each keep, zfp at equal RMSE.",
        tool};
    std::string input, keeps = "3,5,7,10";
    eval::AccessBenchOptions o;
    bool json = false;
    app.add_option("INPUT", input, "original volume (.nrrd/.nhdr)")->required();
    app.add_option("--keep", keeps, "comma-separated keep percentages (default 3,5,7,10)");
    app.add_option("--repeat", o.repeat, "repetitions, medians reported (default 5)")
        ->check(CLI::Range(1, 100));
    app.add_option("--iso", o.iso, "threshold that 'skin' cells cross (default -500 HU)");
    app.add_option("--fetches", o.fetches, "random voxel fetches per run (default 1000000)")
        ->check(CLI::Range(1, 100000000));
    app.add_flag("--json", json, "print JSON instead of a table");
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    auto k = parse_number_list(keeps);
    if (!k) return report_error(tool, "", "--keep takes numbers separated by commas"), kExitUsage;
    o.keeps = *k;
    auto vol = io::read_volume(input, std::nullopt);
    if (!vol.ok()) return report_error(tool, input, vol.status());
    auto bench = eval::run_access_bench(*vol, input, o);
    if (!bench.ok()) return report_error(tool, input, bench.status());
    if (json)
        std::cout << eval::access_bench_json(*bench).dump(2) << std::endl;
    else
        std::fputs(eval::access_bench_table(*bench).c_str(), stdout);
    return kExitOk;
}

}  // namespace wvol::cli
