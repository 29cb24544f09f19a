#include <filesystem>

#include "viewer_impl.h"
#include "wvol/scene.h"
#include "wvol/slice.h"

namespace wvol::viewer {

using json = nlohmann::json;

namespace {

json slice_facts(const VolumeInfo& info) {
    static const char* kAxes[] = {"axial", "coronal", "sagittal"};
    json out = json::object();
    for (int k = 0; k < 3; ++k) {
        auto r = render::slice_geometry(info, render::SliceAxis(k));
        if (!r.ok()) continue;  // a slice above the pixel cap: that view stays empty
        const render::SliceGeometry& g = *r;
        out[kAxes[k]] = {{"width", g.width},
                         {"height", g.height},
                         {"count", g.count},
                         {"corner", {g.corner[0], g.corner[1], g.corner[2]}},
                         {"right", {g.right[0], g.right[1], g.right[2]}},
                         {"down", {g.down[0], g.down[1], g.down[2]}},
                         {"normal", {g.normal[0], g.normal[1], g.normal[2]}},
                         {"resampled", g.resampled}};
    }
    return out;
}

// The named views as cameras, for the page (perspective, 30 degrees; `scale` is the
// orthographic half height the same view takes).
json named_views(const VolumeInfo& info) {
    json out = json::object();
    for (const char* name : {"front", "back", "left", "right", "top", "bottom"}) {
        // The perspective camera carries the orthographic half height of the same framing.
        auto c = render::camera_view(info, name, 30, false);
        if (!c.ok()) continue;
        out[name] = {{"eye", {c->eye.x, c->eye.y, c->eye.z}},
                     {"at", {c->at.x, c->at.y, c->at.z}},
                     {"up", {c->up.x, c->up.y, c->up.z}},
                     {"fov", c->fov_deg},
                     {"scale", c->ortho_half_height}};
    }
    return out;
}

}  // namespace

json volume_facts(const std::string& path, const CompressedVolume& v) {
    const VolumeInfo& i = v.info();
    const ValueInterval range = render::header_value_range(v);
    json direction = json::array();
    for (double d : i.direction) direction.push_back(d);
    return {{"name", std::filesystem::path(path).filename().string()},
            {"path", path},
            {"dims", {i.dims.x, i.dims.y, i.dims.z}},
            {"type", voxel_type_name(i.type)},
            {"spacing", {i.spacing[0], i.spacing[1], i.spacing[2]}},
            {"origin", {i.origin[0], i.origin[1], i.origin[2]}},
            {"direction", direction},
            {"version", std::to_string(i.version_major) + "." + std::to_string(i.version_minor)},
            {"lossless", i.lossless},
            {"keep_percent", i.keep_percent},
            {"file_bytes", i.file_bytes},
            {"original_bytes", i.original_bytes},
            {"ratio", i.ratio()},
            {"bits_per_voxel", i.bits_per_voxel()},
            {"blocks", i.blocks},
            {"exact_blocks", i.exact_blocks},
            {"memory_bytes", i.memory_bytes},
            {"scene", render::scene_names(i.scene_description)},
            {"value_range", {range.lo, range.hi}},
            {"views", named_views(i)},
            {"slices", slice_facts(i)}};
}

}  // namespace wvol::viewer
