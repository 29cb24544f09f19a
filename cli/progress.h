// A terminal progress bar on stderr, drawn only when stderr is a terminal.
#pragma once

#include <chrono>
#include <string>

namespace wvol::cli {

class ProgressBar {
public:
    ProgressBar(std::string label, bool enabled);
    ~ProgressBar();  // clears the line
    // fraction in [0, 1]; redraws at most every 100 ms.
    void update(double fraction);
    void finish();

private:
    std::string label_;
    bool enabled_;
    bool drawn_ = false;
    int last_permille_ = -1;
    std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace wvol::cli
