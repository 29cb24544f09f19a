#include "app.h"

#include <sstream>

namespace wvol::cli {

std::optional<std::vector<double>> parse_number_list(const std::string& s) {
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

std::vector<std::string> split_list(const std::string& s, char sep) {
    std::vector<std::string> out;
    std::string item;
    for (char c : s + sep) {
        if (c == sep) {
            if (!item.empty()) out.push_back(item);
            item.clear();
        } else {
            item += c;
        }
    }
    return out;
}

bool parse_size(const std::string& s, uint32_t& width, uint32_t& height) {
    char x, tail;
    return std::sscanf(s.c_str(), "%u%c%u%c", &width, &x, &height, &tail) == 3 && (x == 'x' || x == 'X');
}

std::string format_intervals(const std::vector<ValueInterval>& intervals) {
    std::string out;
    for (const ValueInterval& v : intervals)
        out += eval::strf("%s[%g, %g]", out.empty() ? "" : " ", v.lo, v.hi);
    return out;
}

eval::Log stderr_log(const std::string& tool, bool quiet) {
    if (quiet) return nullptr;
    return [tool](const std::string& line) { std::fprintf(stderr, "%s: %s\n", tool.c_str(), line.c_str()); };
}

}  // namespace wvol::cli
