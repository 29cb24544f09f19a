// `wvol bench codec`: the codec benchmark of wvol/eval/bench_codec.h.
#include <iostream>

#include "app.h"
#include "commands.h"
#include "wvol/eval/bench_codec.h"

namespace wvol::cli {

int cmd_bench_codec(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{"Measure ratio, quality and encode/decode speed of wvol on a volume.", tool};
    std::string input, keeps = "3,5,7,10", threads_list = "1,2";
    int repeat = 5;
    bool lossless = true, json = false;
    std::vector<std::string> entropies = {"model"};
    app.add_option("INPUT", input, "original volume (.nrrd/.nhdr)")->required();
    app.add_option("--keep", keeps, "comma-separated keep percentages (default 3,5,7,10)");
    app.add_option("--threads", threads_list, "comma-separated thread counts (default 1,2)");
    app.add_option("--repeat", repeat, "repetitions; medians are reported (default 5)")
        ->check(CLI::Range(1, 100));
    app.add_flag("!--no-lossless", lossless, "leave out the lossless row");
    app.add_option("--entropy", entropies,
                   "entropy stages, each run for every keep: model, zstd, or model,zstd (default model)")
        ->delimiter(',')
        ->check(CLI::IsMember({"model", "zstd"}));
    app.add_flag("--json", json, "print JSON instead of a Markdown table");
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;

    auto vol = io::read_volume(input, std::nullopt);
    if (!vol.ok()) return report_error(tool, input, vol.status());
    auto keep_list = parse_number_list(keeps);
    auto thread_list = parse_number_list(threads_list);
    if (!keep_list || !thread_list)
        return report_error(tool, "", "--keep and --threads take numbers separated by commas"), kExitUsage;
    eval::CodecBenchOptions o;
    o.keeps = *keep_list;
    if (lossless) o.keeps.push_back(0);
    for (double t : *thread_list) o.threads.push_back(int(t));
    if (o.threads.empty() || o.threads.size() > 2)
        return report_error(tool, "", "--threads takes one or two counts"), kExitUsage;
    o.repeat = repeat;
    o.entropies.clear();
    for (const std::string& e : entropies)
        o.entropies.push_back(e == "zstd" ? EntropyStage::kZstd : EntropyStage::kModel);

    auto bench = eval::run_codec_bench(*vol, input, o);
    if (!bench.ok()) return report_error(tool, input, bench.status());
    if (json)
        std::cout << eval::codec_bench_json(*bench).dump(2) << std::endl;
    else
        std::fputs(eval::codec_bench_table(*bench).c_str(), stdout);
    return kExitOk;
}

}  // namespace wvol::cli
