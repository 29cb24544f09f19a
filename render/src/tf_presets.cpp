// The built-in CT presets (transfer_function_preset), in Hounsfield units.
#include <algorithm>
#include <string>
#include <string_view>
#include <vector>

#include "tf_util.h"
#include "vtk_curve.h"
#include "wvol/render.h"

namespace wvol::render {
namespace {

using detail::invalid;
using detail::Node;
using detail::quoted;
using detail::set_color;
using detail::set_opacity;
using detail::vtk_value;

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

}  // namespace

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
    return invalid("unknown transfer function preset " + quoted(std::string(name)) + " (valid: " + valid +
                   ")");
}

}  // namespace wvol::render
