// JPEG output through libjpeg-turbo. libjpeg reports errors by calling error_exit, which
// must not return: it throws here and the throw is caught at the boundary, so no setjmp.
// jpeglib.h uses size_t and FILE without including their headers.
#include <cstdio>
#include <cstdlib>

#include <jpeglib.h>

#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include "wvol/image_io.h"

namespace wvol::io {
namespace {

[[noreturn]] void throw_error(j_common_ptr info) {
    char message[JMSG_LENGTH_MAX];
    (*info->err->format_message)(info, message);
    throw std::runtime_error(message);
}

// Owns the compressor and the buffer libjpeg mallocs for jpeg_mem_dest.
struct Compressor {
    jpeg_compress_struct c{};
    jpeg_error_mgr err{};
    unsigned char* buffer = nullptr;
    unsigned long size = 0;
    Compressor() {
        c.err = jpeg_std_error(&err);
        err.error_exit = throw_error;
        jpeg_create_compress(&c);
    }
    ~Compressor() {
        jpeg_destroy_compress(&c);
        std::free(buffer);
    }
};

}  // namespace

Result<std::vector<uint8_t>> encode_jpeg(uint32_t width, uint32_t height, const uint8_t* pixels, int quality) {
    // JPEG's header holds 16-bit sides.
    if (width == 0 || height == 0 || width > 65500 || height > 65500 || pixels == nullptr)
        return Status(ErrorCode::kInvalidArgument,
                      "JPEG size " + std::to_string(width) + "x" + std::to_string(height) + " is not 1..65500");
    if (quality < 1 || quality > 100)
        return Status(ErrorCode::kInvalidArgument, "JPEG quality must be 1..100");
    try {
        Compressor z;
        jpeg_mem_dest(&z.c, &z.buffer, &z.size);
        z.c.image_width = width;
        z.c.image_height = height;
        z.c.input_components = 3;
        z.c.in_color_space = JCS_RGB;
        jpeg_set_defaults(&z.c);
        jpeg_set_quality(&z.c, quality, TRUE);
        z.c.dct_method = JDCT_ISLOW;
        jpeg_start_compress(&z.c, TRUE);
        const size_t row = size_t(width) * 3;
        while (z.c.next_scanline < z.c.image_height) {
            JSAMPROW rows[1] = {const_cast<JSAMPLE*>(pixels + z.c.next_scanline * row)};
            jpeg_write_scanlines(&z.c, rows, 1);
        }
        jpeg_finish_compress(&z.c);
        return std::vector<uint8_t>(z.buffer, z.buffer + z.size);
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "cannot allocate memory for the JPEG");
    } catch (const std::runtime_error& e) {
        return Status(ErrorCode::kInvalidArgument, std::string("JPEG encoding failed: ") + e.what());
    }
}

}  // namespace wvol::io
