// wvol eval: the scene-aware encoding benchmark (`wvol bench scene`): a normal, a scene-aware
// and a scene-aware-and-spent encode at one keep, their sizes, and each file's image PSNR
// against the reference render of the original for every transfer function asked for.
#pragma once

#include <memory>
#include <string>

#include "wvol/eval/bench_lod.h"
#include "wvol/render.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::eval {

// The tool renders every transfer function it was asked for, in its order.
class SceneBench {
public:
    // The three files of `volume` at `keep` (normal, for `scene`, and for `scene` with the
    // hidden blocks' details spent on the visible ones), opened and framed from the front;
    // errors name `input`. The volume must outlive the bench.
    static Result<SceneBench> open(const io::Volume& volume, const std::string& input, double keep,
                                   const Scene& scene);
    SceneBench(SceneBench&&) noexcept;
    ~SceneBench();

    // The sizes, what the scene hid and dropped, and the table's header. `scene_label`
    // names the scene's transfer functions as asked for ("skin,bone").
    std::string summary(const std::string& scene_label) const;

    // One table row: the three files' image PSNR against the original's under `tf`.
    // `warning`: whether the tools' scene_warning speaks for the scene-aware file and `tf`.
    Result<std::string> row(const NamedTransferFunction& tf, const render::RenderOptions& options,
                            bool in_scene, bool warning);

    // The scene-aware file, for the tools' scene_warning.
    const CompressedVolume& scene_aware() const;

private:
    struct State;
    explicit SceneBench(std::unique_ptr<State> state);
    std::unique_ptr<State> state_;
};

}  // namespace wvol::eval
