// wvol formats: writing images: 8-bit PNG (slice views, rendered frames) and OpenEXR
// (rendered frames in linear light).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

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

// The same PNG in memory (the viewer's still frames). `fast` trades about a fifth more
// bytes for several times less zlib time (libpng's PNG_IMAGE_FLAG_FAST).
Result<std::vector<uint8_t>> encode_png(uint32_t width, uint32_t height, int channels, const uint8_t* pixels,
                                        bool fast = false);

// A baseline JPEG (libjpeg-turbo) of 8-bit RGB, `pixels` height rows of width * 3 bytes,
// top row first; `quality` 1..100. For frames in motion, where PNG's bytes and time cost
// more than the eye sees. Errors: kInvalidArgument (sizes, quality), kOutOfMemory.
Result<std::vector<uint8_t>> encode_jpeg(uint32_t width, uint32_t height, const uint8_t* pixels, int quality);

// A rendered frame (linear, premultiplied RGBA floats) as 8-bit sRGB with straight alpha:
// what write_rgba_image puts in a .png, byte for byte. kTooLarge above 2^31 bytes.
Result<std::vector<uint8_t>> srgb8_from_linear(uint32_t width, uint32_t height, const float* rgba);

// Writes a rendered frame, chosen by the extension of `path` (case-insensitive).
// `rgba` holds width * height pixels of 4 floats: linear light, premultiplied alpha, top
// row first.
// - .png: un-premultiplied, clamped to [0, 1] (NaN counts as 0; a pixel with alpha 0 is
//   black), encoded with the piecewise sRGB curve and rounded to 8 bits, straight alpha
//   (write_png's limits apply).
// - .exr: OpenEXR, linear and premultiplied as given (negative and NaN values are kept);
//   RGBA half floats (ZIP compression), or 32-bit FLOAT channels when `exr_float`.
// Written atomically like write_png: an existing `path` is refused (kIo, "already
// exists") unless `overwrite`, and a failure leaves no partial file.
// Errors: kInvalidArgument for another extension (named in the message), an empty image
// or a null `rgba`; kTooLarge above 2^31 pixels (PNG: above 2^31 bytes of 8-bit RGBA);
// kOutOfMemory; kIo / kNoSpace.
Status write_rgba_image(const std::string& path, uint32_t width, uint32_t height, const float* rgba,
                        bool overwrite, bool exr_float = false);

}  // namespace wvol::io
