#include "tf_util.h"

#include <cstdio>

namespace wvol::render::detail {

std::string num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    return buf;
}

std::string quoted(const std::string& s) { return "'" + s + "'"; }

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
    return invalid(
        "no preset named " + quoted(name) +
        (list.empty() ? " (the file's presets have no names)" : " (the file holds: " + list + ")"));
}

std::string label(const std::string& name, size_t index) {
    return name.empty() ? "preset " + std::to_string(index + 1) : "preset " + quoted(name);
}

Status check_transfer_function(const TransferFunction& tf) {
    if (tf.color.empty()) return invalid("no colour points");
    if (tf.opacity.empty()) return invalid("no opacity points");
    auto check01 = [](double v) { return std::isfinite(v) && v >= 0 && v <= 1; };
    for (size_t i = 0; i < tf.color.size(); ++i) {
        const auto& p = tf.color[i];
        const std::string at = "colour point " + std::to_string(i + 1);
        if (!std::isfinite(p.x)) return invalid(at + ": x is not finite");
        if (i > 0 && p.x < tf.color[i - 1].x) return invalid(at + ": not sorted by x");
        if (!check01(p.r) || !check01(p.g) || !check01(p.b))
            return invalid(at + ": r, g, b must be in [0, 1]");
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

Result<TransferFunction> finish(TransferFunction tf, const std::string& where) {
    Status st = check_transfer_function(tf);
    if (!st.ok()) return Status::Corrupt(where + ": " + st.message());
    return tf;
}

}  // namespace wvol::render::detail
