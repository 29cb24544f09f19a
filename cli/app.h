// CLI11 glue: parse errors are usage errors (exit 2); --help exits 0.
#pragma once

#include <CLI/CLI.hpp>

#include "common.h"

namespace wvol::cli {

// Returns -1 when parsing succeeded and the command should run, else the exit code.
inline int parse_args(CLI::App& app, int argc, char** argv) {
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        app.exit(e);
        return kExitOk;
    } catch (const CLI::CallForAllHelp& e) {
        app.exit(e);
        return kExitOk;
    } catch (const CLI::CallForVersion& e) {
        app.exit(e);
        return kExitOk;
    } catch (const CLI::ParseError& e) {
        app.exit(e);
        return kExitUsage;
    }
    return -1;
}

// Shared option: --max-voxels, the guard against absurd headers.
inline constexpr uint64_t kDefaultMaxVoxels = uint64_t(1) << 34;

}  // namespace wvol::cli
