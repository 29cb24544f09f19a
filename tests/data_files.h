// Real volumes from ../shared/data for the "data" test suite.
//
// A test that needs a missing file records why and returns; the test main then ends the
// run with exit code 77, which ctest reports as "skipped", never as "passed".
#pragma once

#include <optional>
#include <string>

namespace wvol::test {

// The path of `name` in the data directory, or nullopt after recording a skip.
std::optional<std::string> data_file(const std::string& name);
int skipped_data_tests();

}  // namespace wvol::test
