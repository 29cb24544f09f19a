#include "progress.h"

#include <algorithm>
#include <cstdio>

namespace wvol::cli {

ProgressBar::ProgressBar(std::string label, bool enabled)
    : label_(std::move(label)), enabled_(enabled), start_(std::chrono::steady_clock::now()) {}

ProgressBar::~ProgressBar() { finish(); }

void ProgressBar::update(double fraction) {
    if (!enabled_) return;
    fraction = std::clamp(fraction, 0.0, 1.0);
    auto now = std::chrono::steady_clock::now();
    int permille = int(fraction * 1000);
    if (permille == last_permille_) return;
    if (drawn_ && now - last_draw_ < std::chrono::milliseconds(100) && permille < 1000) return;
    last_permille_ = permille;
    last_draw_ = now;
    constexpr int kWidth = 30;
    int filled = int(fraction * kWidth);
    char bar[kWidth + 1];
    for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '#' : '.';
    bar[kWidth] = 0;
    double elapsed = std::chrono::duration<double>(now - start_).count();
    std::fprintf(stderr, "\r%s [%s] %3d%% %5.1fs", label_.c_str(), bar, permille / 10, elapsed);
    std::fflush(stderr);
    drawn_ = true;
}

void ProgressBar::finish() {
    if (!enabled_ || !drawn_) return;
    // Erase the bar so the summary line starts clean.
    std::fprintf(stderr, "\r\033[K");
    std::fflush(stderr);
    drawn_ = false;
}

}  // namespace wvol::cli
