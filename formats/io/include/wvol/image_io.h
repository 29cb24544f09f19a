// wvol formats: writing 8-bit images (PNG), for slice views and rendered frames.
#pragma once

#include <cstdint>
#include <string>

#include "wvol/status.h"

namespace wvol::io {

// Writes an 8-bit PNG: `channels` is 1 (grey), 2 (grey + alpha), 3 (RGB) or 4 (RGBA);
// `pixels` holds height rows of width * channels bytes, top row first, no padding.
// Values are sRGB (the file gets an sRGB chunk); alpha is straight, not premultiplied.
// The file is written atomically (temporary file, fsync, rename), and an existing
// `path` is refused (kIo, "already exists") unless `overwrite`.
// Errors: kInvalidArgument for zero or too large sizes (PNG allows 2^31 - 1 per side;
// libpng's default limit is 1,000,000), kTooLarge above 2^31 pixel bytes, kIo.
Status write_png(const std::string& path, uint32_t width, uint32_t height, int channels,
                 const uint8_t* pixels, bool overwrite);

}  // namespace wvol::io
