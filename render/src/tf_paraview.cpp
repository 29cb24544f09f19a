// ParaView JSON presets: RGBPoints, and opacity Points with VTK's midpoint and sharpness.
#include <exception>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "tf_util.h"

namespace wvol::render::detail {
namespace {

Status json_numbers(const nlohmann::json& j, const std::string& where, size_t group, const char* layout,
                    std::vector<double>& out) {
    if (!j.is_array()) return Status::Corrupt(where + " is not an array");
    if (j.empty()) return Status::Corrupt(where + " is empty");
    if (j.size() % group != 0) {
        return Status::Corrupt(where + " holds " + std::to_string(j.size()) + " numbers, not a multiple of " +
                       std::to_string(group) + " " + layout);
    }
    if (j.size() / group > kMaxPoints) {
        return Status(ErrorCode::kTooLarge,
                      where + " holds more than " + std::to_string(kMaxPoints) + " points");
    }
    out.clear();
    for (size_t i = 0; i < j.size(); ++i) {
        if (!j[i].is_number()) return Status::Corrupt(where + "[" + std::to_string(i) + "] is not a number");
        const double v = j[i].get<double>();
        if (!std::isfinite(v)) return Status::Corrupt(where + "[" + std::to_string(i) + "] is not finite");
        out.push_back(v);
    }
    return Status::Ok();
}

Result<TransferFunction> paraview_preset(const nlohmann::json& p, size_t index) {
    TransferFunction tf;
    if (p.contains("Name")) {
        if (!p["Name"].is_string()) return Status::Corrupt(label("", index) + ": Name is not a string");
        tf.name = p["Name"].get<std::string>();
    }
    const std::string where = label(tf.name, index);
    if (!p.contains("RGBPoints")) return Status::Corrupt(where + ": no RGBPoints");
    std::vector<double> v;
    WVOL_RETURN_IF_ERROR(json_numbers(p["RGBPoints"], where + ": RGBPoints", 4, "(x, r, g, b)", v));
    std::vector<Node<3>> color;
    for (size_t i = 0; i < v.size(); i += 4)
        color.push_back({v[i], {v[i + 1], v[i + 2], v[i + 3]}, 0.5, 0.0});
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

bool json_too_deep(std::string_view text) {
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

}  // namespace

Result<TransferFunction> load_paraview(std::string_view text, const std::string& name) {
    if (json_too_deep(text)) {
        return Status::Corrupt("JSON is nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    }
    nlohmann::json doc;
    try {
        doc = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
        return Status::Corrupt("invalid JSON: " + json_error(e));
    }
    try {
        std::vector<const nlohmann::json*> presets;
        if (doc.is_object()) {
            presets.push_back(&doc);
        } else if (doc.is_array()) {
            for (size_t i = 0; i < doc.size(); ++i) {
                if (!doc[i].is_object()) return Status::Corrupt(label("", i) + " is not a JSON object");
                presets.push_back(&doc[i]);
            }
        } else {
            return Status::Corrupt("JSON is neither a preset object nor an array of presets");
        }
        if (presets.empty()) return Status::Corrupt("the JSON array holds no presets");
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
        return Status::Corrupt("unexpected JSON content: " + json_error(e));
    }
}

}  // namespace wvol::render::detail
