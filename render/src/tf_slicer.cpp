// 3D Slicer presets.xml: VolumeProperty elements with counted number strings.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <tinyxml2.h>

#include "tf_util.h"

namespace wvol::render::detail {
namespace {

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
            return Status::Corrupt(where + ": " +
                                   quoted(std::string(s.substr(i, std::min<size_t>(j - i, 40)))) +
                                   " is not a number");
        }
        if (all.size() > kMaxPoints * group) {
            return Status(ErrorCode::kTooLarge,
                          where + " holds more than " + std::to_string(kMaxPoints) + " points");
        }
        all.push_back(v);
        i = j;
    }
    if (all.empty()) return Status::Corrupt(where + " is empty");
    const double count = all[0];
    if (!(count >= 0) || count != std::floor(count) || count > double(kMaxPoints * group)) {
        return Status::Corrupt(where + ": the count " + num(count) + " is not a valid number of values");
    }
    if (size_t(count) != all.size() - 1) {
        return Status::Corrupt(where + " declares " + num(count) + " numbers but holds " +
                               std::to_string(all.size() - 1));
    }
    if (count == 0) return Status::Corrupt(where + ": no points");
    if (size_t(count) % group != 0) {
        return Status::Corrupt(where + ": " + num(count) + " numbers are not a multiple of " +
                               std::to_string(group) + " " + layout);
    }
    for (size_t k = 1; k < all.size(); ++k) {
        if (!std::isfinite(all[k]))
            return Status::Corrupt(where + ": value " + std::to_string(k) + " is not finite");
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
        return Status::Corrupt(where + ": " + attr + " " + quoted(std::string(t.substr(0, 40))) +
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
    if (opacity_s == nullptr) return Status::Corrupt(where + ": no scalarOpacity");
    if (color_s == nullptr) return Status::Corrupt(where + ": no colorTransfer");
    std::vector<double> v;
    WVOL_RETURN_IF_ERROR(counted_numbers(opacity_s, where + ": scalarOpacity", 2, "(x, alpha)", v));
    std::vector<Node<1>> opacity;
    for (size_t i = 0; i < v.size(); i += 2) opacity.push_back({v[i], {v[i + 1]}, 0.5, 0.0});
    WVOL_RETURN_IF_ERROR(check_nodes(opacity, where + ": scalarOpacity", "alpha"));
    WVOL_RETURN_IF_ERROR(counted_numbers(color_s, where + ": colorTransfer", 4, "(x, r, g, b)", v));
    std::vector<Node<3>> color;
    for (size_t i = 0; i < v.size(); i += 4)
        color.push_back({v[i], {v[i + 1], v[i + 2], v[i + 3]}, 0.5, 0.0});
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

}  // namespace

Result<TransferFunction> load_slicer(std::string_view text, const std::string& name) {
    tinyxml2::XMLDocument doc;
    if (doc.Parse(text.data(), text.size()) != tinyxml2::XML_SUCCESS) {
        return Status::Corrupt("invalid XML at line " + std::to_string(doc.ErrorLineNum()) + " (" +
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
    if (presets.empty()) return Status::Corrupt("the XML holds no VolumeProperty element");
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

}  // namespace wvol::render::detail
