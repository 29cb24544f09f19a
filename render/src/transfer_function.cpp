// Transfer functions: the built-in CT presets, ParaView JSON and 3D Slicer presets.xml
// readers, and the renderer's lookup table (tf_table.h).
#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>
#include <tinyxml2.h>

#include "tf_table.h"
#include "wvol/render.h"

namespace wvol::render {
namespace {

// ---------------------------------------------------------------------------------
// VTK's midpoint/sharpness curve
// ---------------------------------------------------------------------------------

// A node as vtkPiecewiseFunction (K = 1) and vtkColorTransferFunction (K = 3, RGB space)
// hold it: the midpoint and sharpness shape the segment from this node to the next.
template <size_t K>
struct Node {
    double x;
    std::array<double, K> y;
    double midpoint = 0.5, sharpness = 0;
};

template <size_t K>
struct Point {
    double x;
    std::array<double, K> y;
};

// The value between nodes a and b at u = (x - a.x) / (b.x - a.x) in [0, 1], as VTK's
// GetTable computes it: u is first remapped piecewise linearly so that the midpoint goes
// to 0.5; sharpness 0 then interpolates linearly, sharpness 1 steps at the midpoint, and
// in between a Hermite curve (both end slopes (1 - sharpness) * (y2 - y1)) runs on a
// parameter pushed towards 0 and 1 by the power 1 + 10 * sharpness. It passes through
// (y1 + y2) / 2 at the midpoint and is monotonic, so VTK's final clamp to [y1, y2] (to
// [0, 1] for colour) never acts; it is kept for fidelity.
template <size_t K>
std::array<double, K> vtk_curve(const Node<K>& a, const Node<K>& b, double u) {
    const double mid = std::clamp(a.midpoint, 0.00001, 0.99999);
    const double sharp = a.sharpness;
    double s = u < mid ? 0.5 * u / mid : 0.5 + 0.5 * (u - mid) / (1.0 - mid);
    if (sharp > 0.99) return s < 0.5 ? a.y : b.y;
    std::array<double, K> out;
    if (sharp < 0.01) {
        for (size_t j = 0; j < K; ++j) out[j] = (1 - s) * a.y[j] + s * b.y[j];
        return out;
    }
    if (s < 0.5) {
        s = 0.5 * std::pow(s * 2, 1.0 + 10 * sharp);
    } else if (s > 0.5) {
        s = 1.0 - 0.5 * std::pow((1.0 - s) * 2, 1.0 + 10 * sharp);
    }
    const double ss = s * s, sss = ss * s;
    const double h1 = 2 * sss - 3 * ss + 1;
    const double h2 = -2 * sss + 3 * ss;
    const double h3 = sss - 2 * ss + s;
    const double h4 = sss - ss;
    for (size_t j = 0; j < K; ++j) {
        const double t = (1.0 - sharp) * (b.y[j] - a.y[j]);
        const double v = h1 * a.y[j] + h2 * b.y[j] + h3 * t + h4 * t;
        out[j] = std::clamp(v, std::min(a.y[j], b.y[j]), std::max(a.y[j], b.y[j]));
    }
    return out;
}

// VTK's function at x (constant beyond the end nodes).
template <size_t K>
std::array<double, K> vtk_value(const std::vector<Node<K>>& nodes, double x) {
    if (x <= nodes.front().x) return nodes.front().y;
    for (size_t i = 1; i < nodes.size(); ++i) {
        if (x <= nodes[i].x) {
            const Node<K>& a = nodes[i - 1];
            const Node<K>& b = nodes[i];
            return b.x > a.x ? vtk_curve(a, b, (x - a.x) / (b.x - a.x)) : b.y;
        }
    }
    return nodes.back().y;
}

// Piecewise-linear approximation of a VTK function. The midpoint is always a break
// (the remap has a kink there, and sharpness 1 steps there: two points at one x); each
// half of a curved segment starts as 8 pieces, and a piece is halved while the curve
// strays more than kTolerance from its chord at 1/4, 1/2 or 3/4 of it. The curve is
// smooth within each half, so this keeps the error near kTolerance (the tests check
// < 2e-4 against VTK's formula on a dense grid).
constexpr double kTolerance = 1e-4;
constexpr int kMaxDepth = 8;  // at most 2 * 8 * 256 pieces per segment

template <size_t K>
class Expander {
public:
    std::vector<Point<K>> run(const std::vector<Node<K>>& nodes) {
        out_.clear();
        push(nodes.front().x, nodes.front().y);
        for (size_t i = 0; i + 1 < nodes.size(); ++i) segment(nodes[i], nodes[i + 1]);
        return std::move(out_);
    }

private:
    void push(double x, const std::array<double, K>& y) {
        if (!out_.empty() && out_.back().x == x && out_.back().y == y) return;
        out_.push_back({x, y});
    }

    void segment(const Node<K>& a, const Node<K>& b) {
        if (b.x == a.x || a.y == b.y) {  // a jump, or flat whatever the shape
            push(b.x, b.y);
            return;
        }
        a_ = &a;
        b_ = &b;
        const double mid = std::clamp(a.midpoint, 0.00001, 0.99999);
        if (a.sharpness > 0.99) {
            push(x_at(mid), a.y);
            push(x_at(mid), b.y);
        } else if (a.sharpness < 0.01) {
            if (mid != 0.5) push(x_at(mid), vtk_curve(a, b, mid));
        } else {
            const double bounds[3] = {0.0, mid, 1.0};
            for (int h = 0; h < 2; ++h) {
                const double u0 = bounds[h], u1 = bounds[h + 1];
                // The end nodes' own values, not the formula's rounding of them.
                std::array<double, K> f0 = h == 0 ? a.y : vtk_curve(a, b, u0);
                for (int j = 1; j <= 8; ++j) {
                    const double uj = j == 8 ? u1 : u0 + (u1 - u0) * j / 8.0;
                    const std::array<double, K> fj = h == 1 && j == 8 ? b.y : vtk_curve(a, b, uj);
                    refine(u0 + (u1 - u0) * (j - 1) / 8.0, f0, uj, fj, 0);
                    f0 = fj;
                }
            }
        }
        push(b.x, b.y);
    }

    void refine(double u0, const std::array<double, K>& f0, double u1, const std::array<double, K>& f1,
                int depth) {
        bool fine = true;
        if (depth < kMaxDepth) {
            for (double q : {0.25, 0.5, 0.75}) {
                const std::array<double, K> f = vtk_curve(*a_, *b_, u0 + q * (u1 - u0));
                for (size_t j = 0; j < K; ++j) {
                    if (std::abs(f[j] - (f0[j] + q * (f1[j] - f0[j]))) > kTolerance) fine = false;
                }
            }
        }
        if (fine) {
            push(x_at(u1), f1);
            return;
        }
        const double um = 0.5 * (u0 + u1);
        const std::array<double, K> fm = vtk_curve(*a_, *b_, um);
        refine(u0, f0, um, fm, depth + 1);
        refine(um, fm, u1, f1, depth + 1);
    }

    double x_at(double u) const { return u >= 1.0 ? b_->x : a_->x + u * (b_->x - a_->x); }

    const Node<K>* a_ = nullptr;
    const Node<K>* b_ = nullptr;
    std::vector<Point<K>> out_;
};

// ---------------------------------------------------------------------------------
// Building a TransferFunction from nodes
// ---------------------------------------------------------------------------------

Status invalid(std::string message) { return Status(ErrorCode::kInvalidArgument, std::move(message)); }
Status corrupt(std::string message) { return Status(ErrorCode::kCorrupt, std::move(message)); }

std::string num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    return buf;
}

// Checks nodes read from a file; `where` names the preset and field.
template <size_t K>
Status check_nodes(const std::vector<Node<K>>& nodes, const std::string& where, const char* value_name) {
    if (nodes.empty()) return corrupt(where + ": no points");
    for (size_t i = 0; i < nodes.size(); ++i) {
        const Node<K>& n = nodes[i];
        const std::string at = where + ": point " + std::to_string(i + 1) + " (x = " + num(n.x) + ")";
        if (!std::isfinite(n.x)) return corrupt(where + ": point " + std::to_string(i + 1) + ": x is not finite");
        for (double y : n.y) {
            if (!std::isfinite(y)) return corrupt(at + ": " + value_name + " is not finite");
            if (y < 0 || y > 1) return corrupt(at + ": " + value_name + " " + num(y) + " is outside [0, 1]");
        }
        if (!std::isfinite(n.midpoint) || n.midpoint < 0 || n.midpoint > 1) {
            return corrupt(at + ": midpoint " + num(n.midpoint) + " is outside [0, 1]");
        }
        if (!std::isfinite(n.sharpness) || n.sharpness < 0 || n.sharpness > 1) {
            return corrupt(at + ": sharpness " + num(n.sharpness) + " is outside [0, 1]");
        }
        if (i > 0 && n.x < nodes[i - 1].x) {
            return corrupt(where + ": points are not sorted by x (point " + std::to_string(i + 1) + " at " +
                           num(n.x) + " follows " + num(nodes[i - 1].x) + ")");
        }
    }
    return Status::Ok();
}

void set_color(TransferFunction& tf, const std::vector<Node<3>>& nodes) {
    tf.color.clear();
    for (const Point<3>& p : Expander<3>().run(nodes)) tf.color.push_back({p.x, p.y[0], p.y[1], p.y[2]});
}

void set_opacity(TransferFunction& tf, const std::vector<Node<1>>& nodes) {
    tf.opacity.clear();
    for (const Point<1>& p : Expander<1>().run(nodes)) tf.opacity.push_back({p.x, p.y[0]});
}

// ---------------------------------------------------------------------------------
// Built-in presets
// ---------------------------------------------------------------------------------

// VTK's FixedPointVolumeRayCastMapperCT example, node for node (x, value, midpoint,
// sharpness), colour included.
const std::vector<Node<1>> kSkinOpacity = {
    {-3024, {0}, 0.5, 0.0}, {-1000, {0}, 0.5, 0.0}, {-500, {1.0}, 0.33, 0.45}, {3071, {1.0}, 0.5, 0.0}};
const std::vector<Node<3>> kSkinColor = {{-3024, {0, 0, 0}, 0.5, 0.0},
                                         {-1000, {.62, .36, .18}, 0.5, 0.0},
                                         {-500, {.88, .60, .29}, 0.33, 0.45},
                                         {3071, {.83, .66, 1}, 0.5, 0.0}};
const std::vector<Node<1>> kBoneOpacity = {
    {-3024, {0}, 0.5, 0.0}, {-16, {0}, .49, .61}, {641, {.72}, .5, 0.0}, {3071, {.71}, 0.5, 0.0}};
const std::vector<Node<3>> kBoneColor = {{-3024, {0, 0, 0}, 0.5, 0.0},
                                         {-16, {0.73, 0.25, 0.30}, 0.49, .61},
                                         {641, {.90, .82, .56}, .5, 0.0},
                                         {3071, {1, 1, 1}, .5, 0.0}};
const std::vector<Node<1>> kMuscleOpacity = {{-3024, {0}, 0.5, 0.0},
                                             {-155, {0}, 0.5, 0.92},
                                             {217, {.68}, 0.33, 0.45},
                                             {420, {.83}, 0.5, 0.0},
                                             {3071, {.80}, 0.5, 0.0}};
const std::vector<Node<3>> kMuscleColor = {{-3024, {0, 0, 0}, 0.5, 0.0},
                                           {-155, {.55, .25, .15}, 0.5, .92},
                                           {217, {.88, .60, .29}, 0.33, 0.45},
                                           {420, {1, .94, .95}, 0.5, 0.0},
                                           {3071, {.83, .66, 1}, 0.5, 0.0}};

// VTK's CT_Skin opacity rises linearly from 0 at -1000 HU (its midpoint and sharpness
// sit on the -500 node, so they shape the flat segment above it): 0.2 at -900 HU, where
// CT noise around air (-1000 HU) then renders as fog. The preset keeps VTK's function
// from -800 HU up and is 0 below, a jump from 0 to VTK's 0.4 there.
constexpr double kSkinOpacityFloor = -800;

TransferFunction ct_preset(std::string name, const std::vector<Node<3>>& color,
                           const std::vector<Node<1>>& opacity) {
    TransferFunction tf;
    tf.name = std::move(name);
    set_color(tf, color);
    set_opacity(tf, opacity);
    tf.opacity_unit_distance = 0.8919;
    tf.shade = true;
    tf.ambient = 0.1;
    tf.diffuse = 0.9;
    tf.specular = 0.2;
    tf.specular_power = 10;
    return tf;
}

void apply_opacity_floor(TransferFunction& tf, const std::vector<Node<1>>& nodes, double floor_x) {
    std::vector<TransferFunction::OpacityPoint> out;
    out.push_back({std::min(tf.opacity.front().x, floor_x), 0.0});
    out.push_back({floor_x, 0.0});
    const double at_floor = vtk_value(nodes, floor_x)[0];
    if (at_floor != 0) out.push_back({floor_x, at_floor});
    for (const auto& p : tf.opacity) {
        if (p.x > floor_x) out.push_back(p);
    }
    tf.opacity = std::move(out);
}

// ---------------------------------------------------------------------------------
// Files
// ---------------------------------------------------------------------------------

constexpr size_t kMaxFileBytes = size_t(16) << 20;
constexpr size_t kMaxPoints = 65536;  // per function, as read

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
    if (std::ferror(f.get())) return Status(ErrorCode::kIo, std::string("read failed: ") + std::strerror(errno));
    return text;
}

std::string quoted(const std::string& s) { return "'" + s + "'"; }

// "no preset named 'x' (the file holds: a, b, c)".
Status not_found(const std::string& name, const std::vector<std::string>& names) {
    std::string list;
    size_t shown = 0;
    for (const std::string& n : names) {
        if (n.empty()) continue;
        if (shown == 20) {
            list += ", ...";
            break;
        }
        list += (shown++ ? ", " : "") + n;
    }
    return invalid("no preset named " + quoted(name) +
                   (list.empty() ? " (the file's presets have no names)" : " (the file holds: " + list + ")"));
}

std::string label(const std::string& name, size_t index) {
    return name.empty() ? "preset " + std::to_string(index + 1) : "preset " + quoted(name);
}

// The checks of validate_transfer_function(), messages without the name.
Status check_transfer_function(const TransferFunction& tf) {
    if (tf.color.empty()) return invalid("no colour points");
    if (tf.opacity.empty()) return invalid("no opacity points");
    auto check01 = [](double v) { return std::isfinite(v) && v >= 0 && v <= 1; };
    for (size_t i = 0; i < tf.color.size(); ++i) {
        const auto& p = tf.color[i];
        const std::string at = "colour point " + std::to_string(i + 1);
        if (!std::isfinite(p.x)) return invalid(at + ": x is not finite");
        if (i > 0 && p.x < tf.color[i - 1].x) return invalid(at + ": not sorted by x");
        if (!check01(p.r) || !check01(p.g) || !check01(p.b)) return invalid(at + ": r, g, b must be in [0, 1]");
    }
    for (size_t i = 0; i < tf.opacity.size(); ++i) {
        const auto& p = tf.opacity[i];
        const std::string at = "opacity point " + std::to_string(i + 1);
        if (!std::isfinite(p.x)) return invalid(at + ": x is not finite");
        if (i > 0 && p.x < tf.opacity[i - 1].x) return invalid(at + ": not sorted by x");
        if (!check01(p.a)) return invalid(at + ": opacity must be in [0, 1]");
    }
    if (!std::isfinite(tf.opacity_unit_distance) || tf.opacity_unit_distance <= 0) {
        return invalid("opacity unit distance must be positive");
    }
    // vtkVolumeProperty's ranges.
    if (!check01(tf.ambient)) return invalid("ambient " + num(tf.ambient) + " is outside [0, 1]");
    if (!check01(tf.diffuse)) return invalid("diffuse " + num(tf.diffuse) + " is outside [0, 1]");
    if (!check01(tf.specular)) return invalid("specular " + num(tf.specular) + " is outside [0, 1]");
    if (!std::isfinite(tf.specular_power) || tf.specular_power < 0 || tf.specular_power > 128) {
        return invalid("specular power " + num(tf.specular_power) + " is outside [0, 128]");
    }
    return Status::Ok();
}

// The last check of both readers (it catches shading terms out of range).
Result<TransferFunction> finish(TransferFunction tf, const std::string& where) {
    Status st = check_transfer_function(tf);
    if (!st.ok()) return corrupt(where + ": " + st.message());
    return tf;
}

// ParaView JSON ------------------------------------------------------------------

Status json_numbers(const nlohmann::json& j, const std::string& where, size_t group, const char* layout,
                    std::vector<double>& out) {
    if (!j.is_array()) return corrupt(where + " is not an array");
    if (j.empty()) return corrupt(where + " is empty");
    if (j.size() % group != 0) {
        return corrupt(where + " holds " + std::to_string(j.size()) + " numbers, not a multiple of " +
                       std::to_string(group) + " " + layout);
    }
    if (j.size() / group > kMaxPoints) {
        return Status(ErrorCode::kTooLarge, where + " holds more than " + std::to_string(kMaxPoints) + " points");
    }
    out.clear();
    for (size_t i = 0; i < j.size(); ++i) {
        if (!j[i].is_number()) return corrupt(where + "[" + std::to_string(i) + "] is not a number");
        const double v = j[i].get<double>();
        if (!std::isfinite(v)) return corrupt(where + "[" + std::to_string(i) + "] is not finite");
        out.push_back(v);
    }
    return Status::Ok();
}

Result<TransferFunction> paraview_preset(const nlohmann::json& p, size_t index) {
    TransferFunction tf;
    if (p.contains("Name")) {
        if (!p["Name"].is_string()) return corrupt(label("", index) + ": Name is not a string");
        tf.name = p["Name"].get<std::string>();
    }
    const std::string where = label(tf.name, index);
    if (!p.contains("RGBPoints")) return corrupt(where + ": no RGBPoints");
    std::vector<double> v;
    WVOL_RETURN_IF_ERROR(json_numbers(p["RGBPoints"], where + ": RGBPoints", 4, "(x, r, g, b)", v));
    std::vector<Node<3>> color;
    for (size_t i = 0; i < v.size(); i += 4) color.push_back({v[i], {v[i + 1], v[i + 2], v[i + 3]}, 0.5, 0.0});
    WVOL_RETURN_IF_ERROR(check_nodes(color, where + ": RGBPoints", "colour"));

    std::vector<Node<1>> opacity;
    if (p.contains("Points")) {
        WVOL_RETURN_IF_ERROR(
            json_numbers(p["Points"], where + ": Points", 4, "(x, alpha, midpoint, sharpness)", v));
        for (size_t i = 0; i < v.size(); i += 4) opacity.push_back({v[i], {v[i + 1]}, v[i + 2], v[i + 3]});
        WVOL_RETURN_IF_ERROR(check_nodes(opacity, where + ": Points", "alpha"));
    } else {
        // ParaView keeps its default opacity, a ramp from 0 to 1 over the colour range.
        opacity = {{color.front().x, {0.0}, 0.5, 0.0}, {color.back().x, {1.0}, 0.5, 0.0}};
    }
    set_color(tf, color);
    set_opacity(tf, opacity);
    return finish(std::move(tf), where);
}

// nlohmann's what() starts with "[json.exception.parse_error.101] ".
std::string json_error(const std::exception& e) {
    std::string s = e.what();
    const size_t p = s.find("] ");
    return p == std::string::npos ? s : s.substr(p + 2);
}

// A preset is two levels deep. Checked before parsing: 16 MiB of '[' would otherwise
// become 16 million nested arrays (about a gigabyte) before the parser gives up.
constexpr int kMaxJsonDepth = 32;

bool json_too_deep(const std::string& text) {
    int depth = 0;
    bool in_string = false;
    for (size_t i = 0; i < text.size(); ++i) {
        const char c = text[i];
        if (in_string) {
            if (c == '\\') {
                ++i;
            } else if (c == '"') {
                in_string = false;
            }
        } else if (c == '"') {
            in_string = true;
        } else if (c == '[' || c == '{') {
            if (++depth > kMaxJsonDepth) return true;
        } else if (c == ']' || c == '}') {
            --depth;
        }
    }
    return false;
}

Result<TransferFunction> load_paraview(const std::string& text, const std::string& name) {
    if (json_too_deep(text)) {
        return corrupt("JSON is nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    }
    nlohmann::json doc;
    try {
        doc = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
        return corrupt("invalid JSON: " + json_error(e));
    }
    try {
        std::vector<const nlohmann::json*> presets;
        if (doc.is_object()) {
            presets.push_back(&doc);
        } else if (doc.is_array()) {
            for (size_t i = 0; i < doc.size(); ++i) {
                if (!doc[i].is_object()) return corrupt(label("", i) + " is not a JSON object");
                presets.push_back(&doc[i]);
            }
        } else {
            return corrupt("JSON is neither a preset object nor an array of presets");
        }
        if (presets.empty()) return corrupt("the JSON array holds no presets");
        if (name.empty()) return paraview_preset(*presets[0], 0);
        std::vector<std::string> names;
        for (size_t i = 0; i < presets.size(); ++i) {
            const nlohmann::json& p = *presets[i];
            const auto it = p.find("Name");
            if (it == p.end() || !it->is_string()) continue;
            if (it->get<std::string>() == name) return paraview_preset(p, i);
            names.push_back(it->get<std::string>());
        }
        return not_found(name, names);
    } catch (const nlohmann::json::exception& e) {  // not expected: types are checked first
        return corrupt("unexpected JSON content: " + json_error(e));
    }
}

// 3D Slicer presets.xml --------------------------------------------------------------

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

// A Slicer string: a count, then that many numbers.
Status counted_numbers(const char* attr, const std::string& where, size_t group, const char* layout,
                       std::vector<double>& out) {
    out.clear();
    std::string_view s(attr);
    std::vector<double> all;
    size_t i = 0;
    while (i < s.size()) {
        while (i < s.size() && is_space(s[i])) ++i;
        if (i == s.size()) break;
        size_t j = i;
        while (j < s.size() && !is_space(s[j])) ++j;
        double v = 0;
        const auto r = std::from_chars(s.data() + i, s.data() + j, v);
        if (r.ec != std::errc() || r.ptr != s.data() + j) {
            return corrupt(where + ": " + quoted(std::string(s.substr(i, std::min<size_t>(j - i, 40)))) +
                           " is not a number");
        }
        if (all.size() > kMaxPoints * group) {
            return Status(ErrorCode::kTooLarge,
                          where + " holds more than " + std::to_string(kMaxPoints) + " points");
        }
        all.push_back(v);
        i = j;
    }
    if (all.empty()) return corrupt(where + " is empty");
    const double count = all[0];
    if (!(count >= 0) || count != std::floor(count) || count > double(kMaxPoints * group)) {
        return corrupt(where + ": the count " + num(count) + " is not a valid number of values");
    }
    if (size_t(count) != all.size() - 1) {
        return corrupt(where + " declares " + num(count) + " numbers but holds " + std::to_string(all.size() - 1));
    }
    if (count == 0) return corrupt(where + ": no points");
    if (size_t(count) % group != 0) {
        return corrupt(where + ": " + num(count) + " numbers are not a multiple of " + std::to_string(group) +
                       " " + layout);
    }
    for (size_t k = 1; k < all.size(); ++k) {
        if (!std::isfinite(all[k])) return corrupt(where + ": value " + std::to_string(k) + " is not finite");
    }
    out.assign(all.begin() + 1, all.end());
    return Status::Ok();
}

Status optional_number(const tinyxml2::XMLElement& e, const char* attr, const std::string& where, double& v) {
    const char* s = e.Attribute(attr);
    if (s == nullptr) return Status::Ok();
    std::string_view t(s);
    while (!t.empty() && is_space(t.front())) t.remove_prefix(1);
    while (!t.empty() && is_space(t.back())) t.remove_suffix(1);
    const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
    if (t.empty() || r.ec != std::errc() || r.ptr != t.data() + t.size() || !std::isfinite(v)) {
        return corrupt(where + ": " + attr + " " + quoted(std::string(t.substr(0, 40))) +
                       " is not a finite number");
    }
    return Status::Ok();
}

Result<TransferFunction> slicer_preset(const tinyxml2::XMLElement& e, size_t index) {
    TransferFunction tf;
    if (const char* n = e.Attribute("name")) tf.name = n;
    const std::string where = label(tf.name, index);
    const char* opacity_s = e.Attribute("scalarOpacity");
    const char* color_s = e.Attribute("colorTransfer");
    if (opacity_s == nullptr) return corrupt(where + ": no scalarOpacity");
    if (color_s == nullptr) return corrupt(where + ": no colorTransfer");
    std::vector<double> v;
    WVOL_RETURN_IF_ERROR(counted_numbers(opacity_s, where + ": scalarOpacity", 2, "(x, alpha)", v));
    std::vector<Node<1>> opacity;
    for (size_t i = 0; i < v.size(); i += 2) opacity.push_back({v[i], {v[i + 1]}, 0.5, 0.0});
    WVOL_RETURN_IF_ERROR(check_nodes(opacity, where + ": scalarOpacity", "alpha"));
    WVOL_RETURN_IF_ERROR(counted_numbers(color_s, where + ": colorTransfer", 4, "(x, r, g, b)", v));
    std::vector<Node<3>> color;
    for (size_t i = 0; i < v.size(); i += 4) color.push_back({v[i], {v[i + 1], v[i + 2], v[i + 3]}, 0.5, 0.0});
    WVOL_RETURN_IF_ERROR(check_nodes(color, where + ": colorTransfer", "colour"));
    // Gradient opacity has no place in TransferFunction; it is checked, not used (in
    // Slicer's own presets it is 1 everywhere).
    if (const char* g = e.Attribute("gradientOpacity")) {
        WVOL_RETURN_IF_ERROR(counted_numbers(g, where + ": gradientOpacity", 2, "(gradient, alpha)", v));
    }
    double shade = tf.shade ? 1 : 0;
    WVOL_RETURN_IF_ERROR(optional_number(e, "shade", where, shade));
    tf.shade = shade != 0;
    WVOL_RETURN_IF_ERROR(optional_number(e, "ambient", where, tf.ambient));
    WVOL_RETURN_IF_ERROR(optional_number(e, "diffuse", where, tf.diffuse));
    WVOL_RETURN_IF_ERROR(optional_number(e, "specular", where, tf.specular));
    WVOL_RETURN_IF_ERROR(optional_number(e, "specularPower", where, tf.specular_power));
    set_color(tf, color);
    set_opacity(tf, opacity);
    return finish(std::move(tf), where);
}

Result<TransferFunction> load_slicer(const std::string& text, const std::string& name) {
    tinyxml2::XMLDocument doc;
    if (doc.Parse(text.data(), text.size()) != tinyxml2::XML_SUCCESS) {
        return corrupt("invalid XML at line " + std::to_string(doc.ErrorLineNum()) + " (" +
                       tinyxml2::XMLDocument::ErrorIDToName(doc.ErrorID()) + ")");
    }
    // Every VolumeProperty element, in document order, wherever it sits (Slicer's root is
    // <MRML>); walked without recursion.
    std::vector<const tinyxml2::XMLElement*> presets;
    std::vector<const tinyxml2::XMLElement*> stack;
    for (const auto* e = doc.LastChildElement(); e; e = e->PreviousSiblingElement()) stack.push_back(e);
    while (!stack.empty()) {
        const tinyxml2::XMLElement* e = stack.back();
        stack.pop_back();
        if (std::strcmp(e->Name(), "VolumeProperty") == 0) presets.push_back(e);
        for (const auto* c = e->LastChildElement(); c; c = c->PreviousSiblingElement()) stack.push_back(c);
    }
    if (presets.empty()) return corrupt("the XML holds no VolumeProperty element");
    if (name.empty()) return slicer_preset(*presets[0], 0);
    std::vector<std::string> names;
    for (size_t i = 0; i < presets.size(); ++i) {
        const char* n = presets[i]->Attribute("name");
        if (n == nullptr) continue;
        if (name == n) return slicer_preset(*presets[i], i);
        names.emplace_back(n);
    }
    return not_found(name, names);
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

// ---------------------------------------------------------------------------------
// Public API
// ---------------------------------------------------------------------------------

std::vector<std::string> transfer_function_preset_names() { return {"skin", "bone", "muscle"}; }

Result<TransferFunction> transfer_function_preset(std::string_view name) {
    if (name == "skin") {
        TransferFunction tf = ct_preset("skin", kSkinColor, kSkinOpacity);
        apply_opacity_floor(tf, kSkinOpacity, kSkinOpacityFloor);
        return tf;
    }
    if (name == "bone") return ct_preset("bone", kBoneColor, kBoneOpacity);
    if (name == "muscle") return ct_preset("muscle", kMuscleColor, kMuscleOpacity);
    std::string valid;
    for (const std::string& n : transfer_function_preset_names()) valid += (valid.empty() ? "" : ", ") + n;
    return invalid("unknown transfer function preset " + quoted(std::string(name)) + " (valid: " + valid + ")");
}

Result<TransferFunction> load_transfer_function(const std::string& path, const std::string& name) {
    auto text = read_file_capped(path);
    if (!text.ok()) return text.status();
    const std::string& s = *text;
    size_t i = 0;
    if (s.compare(0, 3, "\xEF\xBB\xBF") == 0) i = 3;  // UTF-8 byte order mark
    while (i < s.size() && is_space(s[i])) ++i;
    if (i == s.size()) return corrupt("transfer function file is empty");
    if (s[i] == '<') return load_slicer(s, name);
    if (s[i] == '[' || s[i] == '{') return load_paraview(s, name);
    const unsigned char c = static_cast<unsigned char>(s[i]);
    char shown[16];
    if (c >= 0x20 && c < 0x7f) {
        std::snprintf(shown, sizeof shown, "'%c'", c);
    } else {
        std::snprintf(shown, sizeof shown, "byte 0x%02x", c);
    }
    return corrupt(std::string("not a ParaView JSON preset nor a 3D Slicer presets.xml (it starts with ") + shown +
                   ")");
}

// ---------------------------------------------------------------------------------
// tf_table.h
// ---------------------------------------------------------------------------------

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

Result<TfTable> TfTable::build(const TransferFunction& tf, double lo, double hi, uint32_t n) {
    WVOL_RETURN_IF_ERROR(validate_transfer_function(tf));
    if (!std::isfinite(lo) || !std::isfinite(hi) || lo > hi) {
        return invalid("transfer function table: the value range [" + num(lo) + ", " + num(hi) + "] is not valid");
    }
    if (n < 1 || n > (uint32_t(1) << 24)) {
        return invalid("transfer function table: " + std::to_string(n) + " entries (1 to 2^24 allowed)");
    }
    double scale = n > 1 && hi > lo ? double(n - 1) / (hi - lo) : 0.0;
    if (!std::isfinite(scale) || scale > double(std::numeric_limits<float>::max())) scale = 0;
    if (scale == 0) n = 1;

    TfTable t;
    t.n_ = n;
    t.lo_d_ = lo;
    t.hi_d_ = hi;
    t.scale_d_ = scale;
    t.lo_ = float(lo);
    t.scale_ = float(scale);
    t.last_ = float(n - 1);
    t.unit_ = tf.opacity_unit_distance;

    const double h = n > 1 ? (hi - lo) / double(n - 1) : 0.0;
    std::vector<float> bin_max(n);
    t.entries_.resize(size_t(n) + 1);
    t.nonzero_prefix_.assign(size_t(n) + 1, 0);
    for (uint32_t i = 0; i < n; ++i) {
        const double x = i + 1 == n ? hi : lo + i * h;
        double rgb[3];
        tf_color(tf, x, rgb);
        // The points' colours are sRGB-encoded (as ParaView's, Slicer's and VTK's presets
        // are); light adds up in linear values, so the table holds those.
        t.entries_[i] = {float(srgb_to_linear(rgb[0])), float(srgb_to_linear(rgb[1])), float(srgb_to_linear(rgb[2])),
                         float(tf_opacity(tf, x))};
        // The end bins stop at lo and hi: the table spans the data's range, lookups clamp
        // to the end entries, so opacity beyond it can never be sampled.
        const double b0 = i == 0 ? lo : x - 0.5 * h;
        const double b1 = i + 1 == n ? hi : x + 0.5 * h;
        const double m = tf_max_opacity(tf, b0, b1);
        // Rounding to float must not turn a tiny opacity into 0.
        bin_max[i] = m > 0 ? std::max(float(m), std::numeric_limits<float>::denorm_min()) : 0.0f;
        t.nonzero_prefix_[i + 1] = t.nonzero_prefix_[i] + (m > 0 ? 1 : 0);
    }
    t.entries_[n] = t.entries_[n - 1];

    const uint32_t levels = uint32_t(std::bit_width(n));
    t.sparse_max_.assign(size_t(levels) * n, 0.0f);
    std::copy(bin_max.begin(), bin_max.end(), t.sparse_max_.begin());
    for (uint32_t k = 1; k < levels; ++k) {
        const float* prev = t.sparse_max_.data() + size_t(k - 1) * n;
        float* cur = t.sparse_max_.data() + size_t(k) * n;
        const uint32_t half = uint32_t(1) << (k - 1);
        for (uint32_t i = 0; i + 2 * half <= n; ++i) cur[i] = std::max(prev[i], prev[i + half]);
    }
    return t;
}

Result<TfTable> TfTable::for_step(double step_mm) const {
    if (!std::isfinite(step_mm) || step_mm <= 0) {
        return invalid("transfer function table: step " + num(step_mm) + " mm is not positive");
    }
    if (step_mm_ != 0) return invalid("transfer function table: opacity is already corrected for a step");
    TfTable t = *this;
    t.step_mm_ = step_mm;
    const double e = step_mm / unit_;
    auto correct = [e](float a) { return float(1.0 - std::pow(1.0 - double(a), e)); };
    for (Entry& en : t.entries_) en.a = correct(en.a);
    for (float& m : t.sparse_max_) {
        if (m > 0) m = std::max(correct(m), std::numeric_limits<float>::denorm_min());
    }
    return t;
}

}  // namespace detail
}  // namespace wvol::render
