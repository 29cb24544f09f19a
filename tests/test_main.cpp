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
std::set<std::string> g_skips;

// Remembers how many test cases passed the filters: a filter that matches nothing (a
// renamed case, a typo in a ctest entry) must fail the run, not pass it with no test.
unsigned g_cases_run = 0;
struct CountCases : doctest::IReporter {
    explicit CountCases(const doctest::ContextOptions&) {}
    void report_query(const doctest::QueryData&) override {}
    void test_run_start() override {}
    void test_run_end(const doctest::TestRunStats& s) override { g_cases_run = s.numTestCasesPassingFilters; }
    void test_case_start(const doctest::TestCaseData&) override {}
    void test_case_reenter(const doctest::TestCaseData&) override {}
    void test_case_end(const doctest::CurrentTestCaseStats&) override {}
    void test_case_exception(const doctest::TestCaseException&) override {}
    void subcase_start(const doctest::SubcaseSignature&) override {}
    void subcase_end() override {}
    void log_assert(const doctest::AssertData&) override {}
    void log_message(const doctest::MessageData&) override {}
    void test_case_skipped(const doctest::TestCaseData&) override {}
};
REGISTER_LISTENER("count_cases", 1, CountCases);
}  // namespace

void skip(const std::string& why) {
    std::lock_guard<std::mutex> lock(g_mu);
    if (g_skips.insert(why).second) MESSAGE("skipping: " << why);
}

std::optional<std::string> data_file(const std::string& name) {
    const std::filesystem::path p = std::filesystem::path(WVOL_DATA_DIR) / name;
    if (std::filesystem::exists(p)) return p.string();
    skip(p.string() + " not found");
    return std::nullopt;
}

int skipped_tests() {
    std::lock_guard<std::mutex> lock(g_mu);
    return int(g_skips.size());
}

}  // namespace wvol::test

int main(int argc, char** argv) {
    doctest::Context ctx(argc, argv);
    int rc = ctx.run();
    if (ctx.shouldExit() || rc != 0) return rc;
    if (wvol::test::g_cases_run == 0) {
        std::fprintf(stderr, "FAILED: no test case matches the filters: nothing was tested\n");
        return 1;
    }
    if (int n = wvol::test::skipped_tests()) {
        std::fprintf(stderr, "SKIPPED: %d reason(s) a test could not run; see the messages above\n", n);
        return 77;
    }
    return rc;
}
