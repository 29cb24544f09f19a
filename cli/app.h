// CLI11 glue: parse errors are usage errors (exit 2); --help exits 0.
#pragma once

#include <CLI/CLI.hpp>

#include <optional>
#include <string>
#include <vector>

#include "common.h"
#include "wvol/volume_io.h"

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

// Shared options --dims, --type, --endian: the layout of a headerless raw input.
struct RawInputOptions {
    std::vector<uint32_t> dims;
    std::string type, endian = "little";

    // `what` names the input in the help text ("input", "INPUT", "ORIGINAL").
    void add(CLI::App& app, const std::string& what) {
        app.add_option("--dims", dims, "raw " + what + ": X Y Z (x fastest)")->expected(3);
        app.add_option("--type", type, "raw " + what + ": u8|i16|u16|f32");
        app.add_option("--endian", endian, "raw " + what + " byte order")->check(CLI::IsMember({"little", "big"}));
    }
    bool given() const { return !dims.empty() || !type.empty(); }
    // The layout when both --dims and --type are given; nullopt when they are incomplete.
    std::optional<io::RawLayout> layout() const {
        auto t = parse_voxel_type(type);
        if (dims.size() != 3 || !t) return std::nullopt;
        return io::RawLayout{{dims[0], dims[1], dims[2]}, *t, endian == "big"};
    }
    static constexpr const char* kIncomplete = "raw input needs --dims X Y Z and --type u8|i16|u16|f32";
};

// Shared option: --max-voxels, the guard against absurd headers.
inline constexpr uint64_t kDefaultMaxVoxels = uint64_t(1) << 34;

}  // namespace wvol::cli
