// Runs a fuzz target over files and folders without libFuzzer (any compiler): ctest replays
// each target's corpus and its saved crashes on every build.
// Usage: TARGET_replay PATH...   (a missing folder is skipped with a note)
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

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
}  // namespace

int main(int argc, char** argv) {
    size_t runs = 0;
    bool ok = true;
    for (int i = 1; i < argc; ++i) {
        const std::filesystem::path p(argv[i]);
        std::error_code ec;
        if (std::filesystem::is_directory(p, ec)) {
            std::vector<std::filesystem::path> files;
            for (const auto& e : std::filesystem::directory_iterator(p, ec))
                if (e.is_regular_file() && e.path().filename().string()[0] != '.') files.push_back(e.path());
            std::sort(files.begin(), files.end());
            for (const auto& f : files) ok = run_file(f) && ok, ++runs;
        } else if (std::filesystem::exists(p, ec)) {
            ok = run_file(p) && ok;
            ++runs;
        } else {
            std::fprintf(stderr, "replay: %s: not there, skipped\n", argv[i]);
        }
    }
    std::printf("replay: %zu inputs, no invariant broken\n", runs);
    return ok ? 0 : 1;
}
