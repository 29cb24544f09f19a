#include "wvol/scene.h"

#include <sys/stat.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include "wvol/block_grid.h"

namespace wvol::render {

Result<TransferFunction> resolve_transfer_function(const std::string& arg, const std::string& name) {
    auto preset = transfer_function_preset(arg);
    if (preset.ok()) return preset;
    struct stat st;
    if (::stat(arg.c_str(), &st) == 0) return load_transfer_function(arg, name);
    return Status(ErrorCode::kInvalidArgument, "is neither a preset (skin, bone, muscle) nor a readable file");
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Sorts and joins intervals that overlap or touch (they are closed).
std::vector<ValueInterval> merged(std::vector<ValueInterval> v) {
    std::sort(v.begin(), v.end(), [](const ValueInterval& a, const ValueInterval& b) { return a.lo < b.lo; });
    std::vector<ValueInterval> out;
    for (const ValueInterval& i : v) {
        if (!out.empty() && i.lo <= out.back().hi)
            out.back().hi = std::max(out.back().hi, i.hi);
        else
            out.push_back(i);
    }
    return out;
}

// The scene's names, "skin, bone", or a stand-in when the description is not ours.
std::string names_joined(const std::string& description) {
    std::string out;
    for (const std::string& n : scene_names(description)) out += (out.empty() ? "" : ", ") + n;
    return out.empty() ? "(unnamed)" : out;
}

// 6 significant digits, so that the description (informational) stays small: the
// expanded VTK presets have over a hundred points.
double short_number(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.6g", v);
    return std::strtod(b, nullptr);
}

}  // namespace

std::vector<ValueInterval> visible_intervals(const TransferFunction& tf) {
    const auto& p = tf.opacity;
    std::vector<ValueInterval> v;
    if (p.empty()) return v;
    if (p.front().a > 0) v.push_back({-kInf, p.front().x});
    // Linear between points: a segment with opacity above 0 at either end is above 0
    // everywhere inside it (a point where it reaches 0 is kept: conservative).
    for (size_t i = 0; i + 1 < p.size(); ++i)
        if (p[i].a > 0 || p[i + 1].a > 0) v.push_back({p[i].x, p[i + 1].x});
    if (p.back().a > 0) v.push_back({p.back().x, kInf});
    return merged(std::move(v));
}

Scene make_scene(const std::vector<TransferFunction>& tfs) {
    Scene scene;
    nlohmann::json list = nlohmann::json::array();
    std::vector<ValueInterval> all;
    for (const TransferFunction& tf : tfs) {
        for (const ValueInterval& i : visible_intervals(tf)) all.push_back(i);
        nlohmann::json points = nlohmann::json::array();
        for (const auto& o : tf.opacity) points.push_back({short_number(o.x), short_number(o.a)});
        list.push_back({{"name", tf.name}, {"opacity", std::move(points)}});
    }
    scene.visible = merged(std::move(all));
    scene.description = nlohmann::json{{"transfer_functions", list}}.dump();
    // A file's scene holds at most 64 KiB: past that, the names alone.
    if (12 + 16 * scene.visible.size() + scene.description.size() > 65536) {
        for (auto& tf : list) tf.erase("opacity");
        scene.description = nlohmann::json{{"transfer_functions", std::move(list)}}.dump();
    }
    return scene;
}

std::vector<std::string> scene_names(const std::string& description) {
    std::vector<std::string> names;
    // The text is the encoder's: parse it without trusting it.
    const nlohmann::json j = nlohmann::json::parse(description, nullptr, false);
    if (!j.is_object() || !j.contains("transfer_functions") || !j["transfer_functions"].is_array()) return names;
    for (const auto& tf : j["transfer_functions"])
        if (tf.is_object() && tf.contains("name") && tf["name"].is_string()) names.push_back(tf["name"].get<std::string>());
    return names;
}

std::vector<uint8_t> hidden_blocks(const CompressedVolume& cv) {
    const VolumeInfo& info = cv.info();
    if (info.scene_visible.empty()) return {};
    const BlockGrid g(info.dims);
    std::vector<uint8_t> hidden(info.blocks);
    auto meets = [&](float mn, float mx) {
        for (const ValueInterval& v : info.scene_visible)
            if (double(mn) <= v.hi && v.lo <= double(mx)) return true;
        return false;
    };
    for (uint32_t bz = 0; bz < g.nz; ++bz)
        for (uint32_t by = 0; by < g.ny; ++by)
            for (uint32_t bx = 0; bx < g.nx; ++bx) {
                float mn = std::numeric_limits<float>::infinity(), mx = -mn;
                for (uint32_t z = bz ? bz - 1 : 0; z <= std::min(bz + 1, g.nz - 1); ++z)
                    for (uint32_t y = by ? by - 1 : 0; y <= std::min(by + 1, g.ny - 1); ++y)
                        for (uint32_t x = bx ? bx - 1 : 0; x <= std::min(bx + 1, g.nx - 1); ++x) {
                            // A block of NaN only has NaN for both: fmin/fmax leave it out.
                            mn = std::fmin(mn, cv.block_min(x, y, z));
                            mx = std::fmax(mx, cv.block_max(x, y, z));
                        }
                hidden[g.id(bx, by, bz)] = !meets(mn, mx);
            }
    return hidden;
}

std::optional<std::string> scene_warning(const CompressedVolume& cv, const TransferFunction& tf) {
    const std::vector<uint8_t> hidden = hidden_blocks(cv);
    if (hidden.empty()) return std::nullopt;
    const std::vector<ValueInterval> shown = visible_intervals(tf);
    const BlockGrid g(cv.info().dims);
    uint64_t blocks = 0;
    double lo = kInf, hi = -kInf;  // the values tf shows in those blocks
    for (uint64_t b = 0; b < hidden.size(); ++b) {
        if (!hidden[b]) continue;
        const GridCoord at = g.coords(b);
        const double mn = cv.block_min(at.x, at.y, at.z), mx = cv.block_max(at.x, at.y, at.z);
        bool any = false;
        for (const ValueInterval& v : shown) {
            const double a = std::max(mn, v.lo), c = std::min(mx, v.hi);
            if (!(a <= c)) continue;  // NaN ranges fail too
            any = true;
            lo = std::min(lo, a);
            hi = std::max(hi, c);
        }
        blocks += any;
    }
    if (!blocks) return std::nullopt;
    auto num = [](double v) {
        char b[32];
        std::snprintf(b, sizeof b, "%g", v);
        return std::string(b);
    };
    return "transfer function '" + tf.name + "' shows values (" + num(lo) + " .. " + num(hi) + ") in " +
           std::to_string(blocks) + " blocks whose details were dropped: this file was encoded for the scene " +
           names_joined(cv.info().scene_description) + "; re-encode without --scene to see them in full";
}

}  // namespace wvol::render
