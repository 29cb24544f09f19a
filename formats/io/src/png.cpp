// PNG output through libpng's simplified API: it encodes into memory (no setjmp in our
// code), and write_file_atomic puts the bytes in place.
#include <png.h>

#include <new>
#include <vector>

#include "wvol/image_io.h"
#include "wvol/volume_io.h"

namespace wvol::io {

Result<std::vector<uint8_t>> encode_png(uint32_t width, uint32_t height, int channels, const uint8_t* pixels,
                                        bool fast) {
    static constexpr png_uint_32 kFormats[] = {PNG_FORMAT_GRAY, PNG_FORMAT_GA, PNG_FORMAT_RGB,
                                               PNG_FORMAT_RGBA};
    if (channels < 1 || channels > 4) {
        return Status(ErrorCode::kInvalidArgument,
                      "PNG needs 1 to 4 channels, not " + std::to_string(channels));
    }
    if (width == 0 || height == 0 || pixels == nullptr) {
        return Status(ErrorCode::kInvalidArgument,
                      "empty image (" + std::to_string(width) + "x" + std::to_string(height) + ")");
    }
    // libpng refuses sides above PNG_USER_WIDTH_MAX / PNG_USER_HEIGHT_MAX by default.
    constexpr uint32_t kMaxSide = 1000000;
    if (width > kMaxSide || height > kMaxSide) {
        return Status(ErrorCode::kInvalidArgument, "image " + std::to_string(width) + "x" +
                                                       std::to_string(height) +
                                                       " exceeds libpng's limit of 1000000 per side");
    }
    const uint64_t row_bytes = uint64_t(width) * uint64_t(channels);
    if (row_bytes * height > (uint64_t(1) << 31)) {
        return Status(ErrorCode::kTooLarge, "image " + std::to_string(width) + "x" + std::to_string(height) +
                                                " is above 2 GiB of pixels");
    }

    png_image image{};
    image.version = PNG_IMAGE_VERSION;
    image.width = width;
    image.height = height;
    image.format = kFormats[channels - 1];
    if (fast) image.flags |= PNG_IMAGE_FLAG_FAST;
    png_alloc_size_t size = PNG_IMAGE_PNG_SIZE_MAX(image);
    std::vector<uint8_t> out;
    try {
        out.resize(size);
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "cannot allocate memory for the PNG");
    }
    const int ok =
        png_image_write_to_memory(&image, out.data(), &size, 0, pixels, png_int_32(row_bytes), nullptr);
    if (!ok) {
        std::string why = image.message;
        png_image_free(&image);
        return Status(ErrorCode::kIo, "PNG encoding failed: " + why);
    }
    out.resize(size);
    return out;
}

Status write_png(const std::string& path, uint32_t width, uint32_t height, int channels,
                 const uint8_t* pixels, bool overwrite) {
    auto png = encode_png(width, height, channels, pixels);
    if (!png.ok()) return png.status();
    return write_file_atomic(path, png->data(), png->size(), WriteOptions{overwrite});
}

}  // namespace wvol::io
