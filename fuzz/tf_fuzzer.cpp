// Transfer-function files (ParaView JSON or Slicer XML, by the first byte): a clean error
// or a TF the renderer accepts, whose table builds; parse_transfer_function() on the same
// bytes agrees.
#include <string_view>

#include "fuzz_util.h"
#include "wvol/render.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const bool xml = size > 0 && data[0] == '<';
    const std::string path = wvol::fuzz::scratch_file(data, size, xml ? ".xml" : ".json");
    auto tf = wvol::render::load_transfer_function(path);
    // The same bytes from memory (a viewer's dropped file) read the same way, within the
    // text's size limit.
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    auto parsed = wvol::render::parse_transfer_function(text);
    if (size > 0 && size <= (size_t(1) << 20)) {
        WVOL_FUZZ_CHECK(parsed.ok() == tf.ok());
        WVOL_FUZZ_CHECK(parsed.ok() || parsed.status().code() == tf.status().code());
    } else {
        WVOL_FUZZ_CHECK(!parsed.ok() && parsed.status().code() == wvol::ErrorCode::kInvalidArgument);
    }
    if (!tf.ok()) return 0;
    wvol::fuzz::accepted();
    WVOL_FUZZ_CHECK(!tf->color.empty() && !tf->opacity.empty());
    // A loaded TF must render: a 2^3 volume, one 4x4 image.
    const uint8_t vox[8] = {0, 50, 100, 150, 200, 250, 25, 75};
    wvol::VolumeView view;
    view.data = vox;
    view.type = wvol::VoxelType::kU8;
    view.dims = {2, 2, 2};
    wvol::render::RenderOptions ro;
    ro.width = ro.height = 4;
    ro.tile = 16;
    ro.threads = 1;
    auto cam = wvol::render::camera_view(view, "front");
    WVOL_FUZZ_CHECK(cam.ok());
    auto im = wvol::render::render(view, *cam, *tf, ro);
    WVOL_FUZZ_CHECK(im.ok());
    return 0;
}
