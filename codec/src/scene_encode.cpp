// Encoder: scene-aware encoding (scene_encode.h).
#include "scene_encode.h"

#include <cstring>
#include <string>

#include "check.h"
#include "layout.h"

namespace wvol::detail {

Status check_scene(const EncodeOptions& opt) {
    const Scene& sc = opt.scene;
    if (sc.visible.empty()) {
        WVOL_ERROR_IF(opt.spend_on_visible, ErrorCode::kInvalidArgument, "spend_on_visible needs a scene");
        return Status::Ok();
    }
    WVOL_ERROR_IF(opt.lossless, ErrorCode::kInvalidArgument,
                  "a scene drops details, so it needs a lossy encode");
    WVOL_ERROR_IF(sc.visible.size() > kMaxSceneIntervals, ErrorCode::kInvalidArgument, "a scene has at most ",
                  kMaxSceneIntervals, " intervals");
    for (const ValueInterval& v : sc.visible)
        WVOL_ERROR_IF(!(v.lo <= v.hi), ErrorCode::kInvalidArgument,  // NaN fails too
                      "scene intervals must have lo <= hi and no NaN");
    WVOL_ERROR_IF(sc.description.find('\0') != std::string::npos, ErrorCode::kInvalidArgument,
                  "scene description must not contain NUL");
    WVOL_ERROR_IF(scene_content_bytes(sc.visible.size(), sc.description.size()) > kMaxSceneBytes,
                  ErrorCode::kInvalidArgument, "scene intervals and description exceed ", kMaxSceneBytes,
                  " bytes");
    return Status::Ok();
}

void write_scene(const Scene& scene, uint32_t header_bytes, uint8_t* header) {
    put_u32(header + hdr::kSceneSize, header_bytes - kHeaderBytesMinor2);
    uint8_t* p = header + hdr::kScene;
    put_u32(p, uint32_t(scene.visible.size()));
    p += 8;
    for (const ValueInterval& v : scene.visible) {
        put_f64(p, v.lo);
        put_f64(p + 8, v.hi);
        p += 16;
    }
    put_u32(p, uint32_t(scene.description.size()));
    if (!scene.description.empty()) std::memcpy(p + 4, scene.description.data(), scene.description.size());
}

}  // namespace wvol::detail
