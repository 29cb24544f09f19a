#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>

#include <cstdio>
#include <filesystem>
#include <mutex>
#include <set>

#include "data_files.h"

namespace wvol::test {
namespace {
std::mutex g_mu;
std::set<std::string> g_missing;
}  // namespace

std::optional<std::string> data_file(const std::string& name) {
    const std::filesystem::path p = std::filesystem::path(WVOL_DATA_DIR) / name;
    if (std::filesystem::exists(p)) return p.string();
    std::lock_guard<std::mutex> lock(g_mu);
    g_missing.insert(p.string());
    MESSAGE("skipping: " << p.string() << " not found");
    return std::nullopt;
}

int skipped_data_tests() {
    std::lock_guard<std::mutex> lock(g_mu);
    return int(g_missing.size());
}

}  // namespace wvol::test

int main(int argc, char** argv) {
    doctest::Context ctx(argc, argv);
    int rc = ctx.run();
    if (ctx.shouldExit() || rc != 0) return rc;
    if (int n = wvol::test::skipped_data_tests()) {
        std::fprintf(stderr, "SKIPPED: %d data file(s) missing; see the messages above\n", n);
        return 77;
    }
    return rc;
}
