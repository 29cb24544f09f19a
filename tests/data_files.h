// Skips that are reported as skips: real volumes from ../shared/data, and anything else a
// test needs that this machine or build may lack (zfp, GDCM, an unsanitized allocator).
//
// A test that cannot run records why and returns; the test main then ends the run with
// exit code 77, which ctest reports as "skipped", never as "passed". Tests that may skip
// sit in a doctest suite with a ctest entry of its own, so that one skip does not hide
// the rest of the suite's result.
#pragma once

#include <optional>
#include <string>

namespace wvol::test {

// The path of `name` in the data directory, or nullopt after recording a skip.
std::optional<std::string> data_file(const std::string& name);

// Records that the current test could not run, and why (printed once per reason).
void skip(const std::string& why);
int skipped_tests();

}  // namespace wvol::test
