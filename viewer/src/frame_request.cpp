#include "frame_request.h"

#include <cmath>

namespace wvol::viewer::detail {
namespace {

using json = nlohmann::json;

Status bad(const std::string& message) { return Status(ErrorCode::kInvalidArgument, message); }

// Coordinates beyond this are no camera anyone means; they would only overflow squares.
constexpr double kMaxCoordinate = 1e7;

bool number_in(const json& j, double lo, double hi, double& out) {
    if (!j.is_number()) return false;
    out = j.get<double>();
    return std::isfinite(out) && out >= lo && out <= hi;
}

bool vec3_in(const json& j, render::Vec3& out) {
    if (!j.is_array() || j.size() != 3) return false;
    double v[3];
    for (int k = 0; k < 3; ++k)
        if (!number_in(j[k], -kMaxCoordinate, kMaxCoordinate, v[k])) return false;
    out = {v[0], v[1], v[2]};
    return true;
}

Result<render::Camera> camera_from_json(const json& j) {
    if (!j.is_object()) return bad("camera must be an object");
    render::Camera c;
    if (!j.contains("eye") || !vec3_in(j["eye"], c.eye)) return bad("camera.eye must be 3 finite numbers");
    if (!j.contains("at") || !vec3_in(j["at"], c.at)) return bad("camera.at must be 3 finite numbers");
    if (!j.contains("up") || !vec3_in(j["up"], c.up)) return bad("camera.up must be 3 finite numbers");
    c.orthographic = j.value("ortho", false);
    if (j.contains("fov") && !number_in(j["fov"], 0.01, 179, c.fov_deg)) return bad("camera.fov must be in [0.01, 179]");
    if (j.contains("scale") && !number_in(j["scale"], 1e-6, kMaxCoordinate, c.ortho_half_height))
        return bad("camera.scale must be in [1e-6, 1e7]");
    return c;
}

bool valid_tab(const std::string& t) {
    if (t.empty() || t.size() > 64) return false;
    for (char ch : t)
        if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '-' || ch == '_')) return false;
    return true;
}

}  // namespace

Result<render::TransferFunction> tf_from_json(const json& j) {
    if (!j.is_object()) return bad("tf must be an object");
    render::TransferFunction tf;
    if (j.contains("name") && j["name"].is_string()) tf.name = j["name"].get<std::string>().substr(0, 200);
    const json& color = j.contains("color") ? j["color"] : json();
    const json& opacity = j.contains("opacity") ? j["opacity"] : json();
    if (!color.is_array() || color.empty() || color.size() > 1024) return bad("tf.color must hold 1..1024 points");
    if (!opacity.is_array() || opacity.empty() || opacity.size() > 1024)
        return bad("tf.opacity must hold 1..1024 points");
    for (const json& p : color) {
        render::TransferFunction::ColorPoint q{};
        if (!p.is_array() || p.size() != 4 || !number_in(p[0], -1e30, 1e30, q.x) || !number_in(p[1], 0, 1, q.r) ||
            !number_in(p[2], 0, 1, q.g) || !number_in(p[3], 0, 1, q.b))
            return bad("tf.color points must be [x, r, g, b] with r, g, b in [0, 1]");
        if (!tf.color.empty() && !(q.x >= tf.color.back().x)) return bad("tf.color points must be in increasing x");
        tf.color.push_back(q);
    }
    for (const json& p : opacity) {
        render::TransferFunction::OpacityPoint q{};
        if (!p.is_array() || p.size() != 2 || !number_in(p[0], -1e30, 1e30, q.x) || !number_in(p[1], 0, 1, q.a))
            return bad("tf.opacity points must be [x, a] with a in [0, 1]");
        if (!tf.opacity.empty() && !(q.x >= tf.opacity.back().x))
            return bad("tf.opacity points must be in increasing x");
        tf.opacity.push_back(q);
    }
    if (j.contains("unit") && !number_in(j["unit"], 1e-6, 1e6, tf.opacity_unit_distance))
        return bad("tf.unit must be in [1e-6, 1e6]");
    tf.shade = j.value("shade", true);
    struct Term { const char* key; double* value; double hi; };
    for (const Term& t : {Term{"ambient", &tf.ambient, 1}, Term{"diffuse", &tf.diffuse, 1},
                          Term{"specular", &tf.specular, 1}, Term{"specular_power", &tf.specular_power, 1000}})
        if (j.contains(t.key) && !number_in(j[t.key], 0, t.hi, *t.value))
            return bad(std::string("tf.") + t.key + " is out of range");
    return tf;
}

json tf_to_json(const render::TransferFunction& tf) {
    json color = json::array(), opacity = json::array();
    for (const auto& p : tf.color) color.push_back({p.x, p.r, p.g, p.b});
    for (const auto& p : tf.opacity) opacity.push_back({p.x, p.a});
    return {{"name", tf.name},         {"color", color},          {"opacity", opacity},
            {"unit", tf.opacity_unit_distance}, {"shade", tf.shade}, {"ambient", tf.ambient},
            {"diffuse", tf.diffuse},   {"specular", tf.specular}, {"specular_power", tf.specular_power}};
}

Result<FrameSpec> parse_frame_request(const std::string& body, uint32_t max_side) {
    const json j = json::parse(body, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return bad("the frame request is not a JSON object");
    FrameSpec f;
    double v = 0;
    if (!j.contains("volume") || !number_in(j["volume"], 0, 1e6, v)) return bad("volume must be an index");
    f.volume = uint32_t(v);
    if (!j.contains("tab") || !j["tab"].is_string() || !valid_tab(j["tab"].get<std::string>()))
        return bad("tab must be 1..64 letters, digits, '-' or '_'");
    f.tab = j["tab"].get<std::string>();
    if (!j.contains("seq") || !number_in(j["seq"], 0, 9e15, v)) return bad("seq must be a count");
    f.seq = uint64_t(v);
    const std::string quality = j.value("quality", std::string("still"));
    if (quality != "still" && quality != "moving") return bad("quality must be still or moving");
    f.quality = quality == "still" ? Quality::kStill : Quality::kMoving;
    double w = 0, h = 0;
    if (!j.contains("width") || !number_in(j["width"], 1, max_side, w) || !j.contains("height") ||
        !number_in(j["height"], 1, max_side, h))
        return bad("width and height must be 1.." + std::to_string(max_side));
    f.width = uint32_t(w);
    f.height = uint32_t(h);
    if (j.contains("budget_ms") && !number_in(j["budget_ms"], 1, 10000, f.budget_ms))
        return bad("budget_ms must be in [1, 10000]");
    auto camera = camera_from_json(j.contains("camera") ? j["camera"] : json());
    if (!camera.ok()) return camera.status();
    f.camera = *camera;
    auto tf = tf_from_json(j.contains("tf") ? j["tf"] : json());
    if (!tf.ok()) return tf.status();
    f.tf = std::move(*tf);
    return f;
}

}  // namespace wvol::viewer::detail
