// Runs a fuzz target over files and folders without libFuzzer (any compiler): ctest replays
// each target's corpus and its saved crashes on every build.
// Usage: TARGET_replay PATH...
// Fails when a path is missing, when no input was found, or when no input got past the
// target's first check (fuzz_util.h, accepted()): a replay must never pass having tested
// nothing.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace {
bool run_file(const std::filesystem::path& p) {
    std::ifstream f(p, std::ios::binary);
    if (!f) {
        std::fprintf(stderr, "replay: %s: cannot read\n", p.c_str());
        return false;
    }
    std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    LLVMFuzzerTestOneInput(bytes.data(), bytes.size());
    return true;
}

// The files a path names: itself, or a folder's visible regular files in name order.
std::vector<std::filesystem::path> inputs_of(const std::filesystem::path& p, bool& ok) {
    std::error_code ec;
    std::vector<std::filesystem::path> files;
    if (std::filesystem::is_directory(p, ec)) {
        for (const auto& e : std::filesystem::directory_iterator(p, ec))
            if (e.is_regular_file() && e.path().filename().string()[0] != '.') files.push_back(e.path());
        std::sort(files.begin(), files.end());
        if (files.empty()) std::fprintf(stderr, "replay: %s: folder holds no input\n", p.c_str()), ok = false;
    } else if (std::filesystem::exists(p, ec)) {
        files.push_back(p);
    } else {
        std::fprintf(stderr, "replay: %s: not there\n", p.c_str());
        ok = false;
    }
    return files;
}
}  // namespace

int main(int argc, char** argv) {
    size_t runs = 0;
    bool ok = true;
    for (int i = 1; i < argc; ++i)
        for (const auto& f : inputs_of(argv[i], ok)) ok = run_file(f) && ok, ++runs;
    const size_t accepted = wvol::fuzz::accepted_inputs();
    if (runs == 0 || accepted == 0) {
        std::fprintf(stderr, "replay: FAILED: %zu inputs, %zu got past the target's first check\n", runs, accepted);
        return 1;
    }
    std::printf("replay: %zu inputs (%zu past the first check), no invariant broken\n", runs, accepted);
    return ok ? 0 : 1;
}
