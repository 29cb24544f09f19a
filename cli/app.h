// CLI11 glue: parse errors are usage errors (exit 2); --help exits 0. And the pieces of
// flag parsing and printing the commands share.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "common.h"
#include "wvol/eval/log.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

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
        app.add_option("--endian", endian, "raw " + what + " byte order")
            ->check(CLI::IsMember({"little", "big"}));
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
inline void add_max_voxels_option(CLI::App& app, uint64_t& max_voxels) {
    app.add_option("--max-voxels", max_voxels, "refuse volumes with more voxels (default 2^34)");
}

// Shared option: --cache, a lazy open (OpenOptions::lazy) with a chunk cache of that size
// (0: eager, the default).
inline void add_cache_option(CLI::App& app, uint64_t& cache_bytes) {
    app.add_option("--cache", cache_bytes,
                   "open lazily, holding at most SIZE of expanded chunks (e.g. 1G; suffixes k, M, G = 1000^n, "
                   "Ki, Mi, Gi = 1024^n): for files whose in-memory form does not fit; 0 = expand all at open")
        ->transform(CLI::AsSizeValue(true));
}

// How the commands open a .wvol whose cells they do not query one by one: without the
// cell ranges' extra decode pass at open; lazily with a cache of cache_bytes when nonzero.
inline OpenOptions open_options(uint64_t max_voxels, int threads = 0, uint64_t cache_bytes = 0) {
    OpenOptions oo;
    oo.cell_ranges = false;
    oo.max_voxels = max_voxels;
    oo.threads = threads;
    oo.lazy = cache_bytes > 0;
    if (oo.lazy) oo.cache_bytes = cache_bytes;
    return oo;
}

// "3,5,7.5" -> {3, 5, 7.5} (empty items skipped); nullopt on anything that is not a number.
std::optional<std::vector<double>> parse_number_list(const std::string& s);

// "skin,bone" -> {"skin", "bone"} (empty items skipped).
std::vector<std::string> split_list(const std::string& s, char sep = ',');

// "512x1024" (or 512X1024) -> width and height; false on anything else.
bool parse_size(const std::string& s, uint32_t& width, uint32_t& height);

// "[lo, hi] [lo, hi]": a scene's visible values, as the commands print them.
std::string format_intervals(const std::vector<ValueInterval>& intervals);

// An engine's progress lines on stderr as "tool: line" (none when `quiet`).
eval::Log stderr_log(const std::string& tool, bool quiet = false);

// An engine's output on stdout as it comes, flushed at once.
inline void print_now(const std::string& text) {
    std::fputs(text.c_str(), stdout);
    std::fflush(stdout);
}

}  // namespace wvol::cli
