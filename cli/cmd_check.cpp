// `wvol check FILES...`: every file validated completely; one line per broken file.
#include <cstdio>

#include "app.h"
#include "commands.h"
#include "wvol/wvol.h"

namespace wvol::cli {

int cmd_check(int argc, char** argv) {
    const std::string tool = argv[0];
    CLI::App app{"Validate .wvol files completely: checksums, offsets and every block record.", tool};
    std::vector<std::string> files;
    bool quiet = false;
    uint64_t max_voxels = kDefaultMaxVoxels;
    app.add_option("FILES", files, ".wvol files")->required();
    app.add_flag("-q,--quiet", quiet, "print nothing for valid files");
    add_max_voxels_option(app, max_voxels);
    if (int rc = parse_args(app, argc, argv); rc >= 0) return rc;
    int rc = kExitOk;
    for (const auto& f : files) {
        auto vol = CompressedVolume::open(f, open_options(max_voxels));
        Status s = vol.ok() ? vol->verify_headers() : vol.status();
        if (!s.ok()) {
            rc = report_error(tool, f, s);
            continue;
        }
        if (!quiet) std::printf("%s: ok\n", f.c_str());
    }
    return rc;
}

}  // namespace wvol::cli
