// A frame request from the page, as JSON, checked field by field: a camera, a transfer
// function, a size and a quality. Anything absurd (NaN, 1e308, a zero up vector, an image
// wider than the cap, a thousand-point curve out of order) is refused with a message
// naming the field; render::check_frame's rules come after.
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "wvol/render.h"
#include "wvol/status.h"

namespace wvol::viewer::detail {

enum class Quality : uint8_t { kMoving, kStill };

struct FrameSpec {
    uint32_t volume = 0;
    std::string tab;     // the page's id for itself: [A-Za-z0-9_-], 1..64
    uint64_t seq = 0;    // increasing per tab; a request older than the newest is dropped
    Quality quality = Quality::kStill;
    uint32_t width = 0, height = 0;
    double budget_ms = 0;  // moving frames: the renderer's frame budget
    render::Camera camera;
    render::TransferFunction tf;
};

Result<FrameSpec> parse_frame_request(const std::string& body, uint32_t max_side);

// A transfer function from the page's JSON form:
// {"name", "color": [[x, r, g, b], ...], "opacity": [[x, a], ...], "unit", "shade",
//  "ambient", "diffuse", "specular", "specular_power"}; at most 1024 points each, x
// increasing, colours and opacities in [0, 1].
Result<render::TransferFunction> tf_from_json(const nlohmann::json& j);
nlohmann::json tf_to_json(const render::TransferFunction& tf);

}  // namespace wvol::viewer::detail
