// wvol render: scene-aware encoding on the renderer's side. A file encoded for a scene
// (EncodeOptions::scene, wvol/wvol.h) keeps full detail only in blocks whose values some
// of the scene's transfer functions show; this turns transfer functions into the value
// intervals a Scene holds, and warns when a file is viewed with a function that shows
// what the scene dropped.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "wvol/render.h"
#include "wvol/wvol.h"

namespace wvol::render {

// A preset name (skin, bone, muscle), else a ParaView JSON or Slicer XML file; `name`
// picks one preset of a file holding several. Errors are one line, naming `arg`'s problem.
Result<TransferFunction> resolve_transfer_function(const std::string& arg, const std::string& name = "");

// The closed value intervals where the opacity (piecewise linear, constant beyond its end
// points) is above 0, merged and sorted. Conservative: an interval may include the end
// point where the opacity has just fallen to 0. Unbounded ends are -inf / +inf.
std::vector<ValueInterval> visible_intervals(const TransferFunction& tf);

// The union of the transfer functions' intervals, described as JSON:
// {"transfer_functions":[{"name":..., "opacity":[[x, a], ...]}, ...]}.
Scene make_scene(const std::vector<TransferFunction>& tfs);

// The names of the transfer functions in a scene description ("" when it is not ours).
std::vector<std::string> scene_names(const std::string& description);

// Hidden blocks of `cv`'s scene, recomputed from the block headers by the encoder's rule
// (the 27-neighbourhood's range meets no scene interval); empty without a scene.
std::vector<uint8_t> hidden_blocks(const CompressedVolume& cv);

// When `cv` was encoded for a scene and `tf` shows values of blocks whose details the
// scene dropped: a one-line warning saying so; else nullopt.
std::optional<std::string> scene_warning(const CompressedVolume& cv, const TransferFunction& tf);

}  // namespace wvol::render
