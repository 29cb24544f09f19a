// Small helpers shared by the benchmarks.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace wvol::cli {

inline std::chrono::steady_clock::time_point now() { return std::chrono::steady_clock::now(); }

inline double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(now() - t0).count();
}

inline double median(std::vector<double> v) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// "3,5,7.5" -> {3, 5, 7.5}; nullopt on anything that is not a number.
inline std::optional<std::vector<double>> parse_number_list(const std::string& s) {
    std::vector<double> out;
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, ',')) {
        if (item.empty()) continue;
        size_t used = 0;
        try {
            out.push_back(std::stod(item, &used));
        } catch (const std::exception&) {
            return std::nullopt;
        }
        if (used != item.size()) return std::nullopt;
    }
    return out;
}

// 7 -> "7", 7.5 -> "7.5": for JSON keys such as wvol_7.
// A table cell: `v` by the printf format `f`; "-" for NaN (not measured), "inf" for an infinity.
inline std::string format_cell(double v, const char* f) {
    if (std::isnan(v)) return "-";
    if (std::isinf(v)) return "inf";
    char b[48];
    std::snprintf(b, sizeof b, f, v);
    return b;
}

inline std::string format_number(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", v);
    return b;
}

}  // namespace wvol::cli
