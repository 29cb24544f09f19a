// The TransferFunction itself: reading one from a file (tf_parse.cpp tells the format),
// its checks, and its exact evaluation (tf_table.h).
#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "tf_table.h"
#include "tf_util.h"
#include "wvol/render.h"

namespace wvol::render {
namespace {

constexpr size_t kMaxFileBytes = size_t(16) << 20;

Result<std::string> read_file_capped(const std::string& path) {
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
    if (!f) return Status(ErrorCode::kIo, std::string("cannot open: ") + std::strerror(errno));
    struct stat st {};
    if (::fstat(::fileno(f.get()), &st) != 0) {
        return Status(ErrorCode::kIo, std::string("cannot stat: ") + std::strerror(errno));
    }
    if (S_ISDIR(st.st_mode)) return Status(ErrorCode::kIo, "is a directory");
    const std::string too_large = "transfer function file is larger than " +
                                  std::to_string(kMaxFileBytes >> 20) + " MiB";
    if (S_ISREG(st.st_mode) && uint64_t(st.st_size) > kMaxFileBytes) {
        return Status(ErrorCode::kTooLarge, too_large + " (" + std::to_string(st.st_size) + " bytes)");
    }
    std::string text;
    char buf[65536];
    for (;;) {  // also bounds pipes and files that grow while read
        const size_t got = std::fread(buf, 1, sizeof buf, f.get());
        text.append(buf, got);
        if (text.size() > kMaxFileBytes) return Status(ErrorCode::kTooLarge, too_large);
        if (got < sizeof buf) break;
    }
    if (std::ferror(f.get()))
        return Status(ErrorCode::kIo, std::string("read failed: ") + std::strerror(errno));
    return text;
}

// Piecewise-linear evaluation over points sorted by x (repeats allowed).
template <class P, class F>
auto interpolate(const std::vector<P>& p, double v, F value) {
    auto it = std::upper_bound(p.begin(), p.end(), v, [](double x, const P& q) { return x < q.x; });
    if (it == p.begin()) return value(p.front(), p.front(), 0.0);
    if (it == p.end()) return value(p.back(), p.back(), 0.0);
    const P& q1 = *(it - 1);
    const P& q2 = *it;  // q2.x > v >= q1.x
    return value(q1, q2, (v - q1.x) / (q2.x - q1.x));
}

}  // namespace

Result<TransferFunction> load_transfer_function(const std::string& path, const std::string& name) {
    auto text = read_file_capped(path);
    if (!text.ok()) return text.status();
    return detail::parse_any(*text, name);
}

namespace detail {

double tf_opacity(const TransferFunction& tf, double v) {
    if (tf.opacity.empty()) return 0;
    using P = TransferFunction::OpacityPoint;
    return interpolate(tf.opacity, v, [](const P& a, const P& b, double t) { return a.a + t * (b.a - a.a); });
}

double srgb_to_linear(double c) {
    return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

void tf_color(const TransferFunction& tf, double v, double rgb[3]) {
    if (tf.color.empty()) {
        rgb[0] = rgb[1] = rgb[2] = 0;
        return;
    }
    using P = TransferFunction::ColorPoint;
    const auto c = interpolate(tf.color, v, [](const P& a, const P& b, double t) {
        return std::array<double, 3>{a.r + t * (b.r - a.r), a.g + t * (b.g - a.g), a.b + t * (b.b - a.b)};
    });
    rgb[0] = c[0];
    rgb[1] = c[1];
    rgb[2] = c[2];
}

double tf_max_opacity(const TransferFunction& tf, double a, double b) {
    if (tf.opacity.empty()) return 0;
    double m = std::max(tf_opacity(tf, a), tf_opacity(tf, b));
    using P = TransferFunction::OpacityPoint;
    auto it = std::lower_bound(tf.opacity.begin(), tf.opacity.end(), a,
                               [](const P& q, double x) { return q.x < x; });
    for (; it != tf.opacity.end() && it->x <= b; ++it) m = std::max(m, it->a);
    return m;
}

Status validate_transfer_function(const TransferFunction& tf) {
    Status st = check_transfer_function(tf);
    if (st.ok()) return st;
    return invalid((tf.name.empty() ? "transfer function: " : "transfer function " + quoted(tf.name) + ": ") +
                   st.message());
}

}  // namespace detail
}  // namespace wvol::render
