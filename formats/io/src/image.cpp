// Rendered frames to PNG (through write_png) or OpenEXR. OpenEXR encodes into memory
// through an Imf::OStream of our own, so the bytes reach the disk only through
// AtomicFile: a crash or an exception never leaves a partial image at `path`.
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfIO.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfRgbaFile.h>

#include <algorithm>
#include <cctype>
#include <climits>
#include <cmath>
#include <cstring>
#include <exception>
#include <new>
#include <vector>

#include "wvol/image_io.h"
#include "wvol/volume_io.h"

namespace wvol::io {
namespace {

// The exact IEC 61966-2-1 curve; the linear segment keeps dark values from being
// crushed, which a plain gamma 2.2 would do.
double srgb_encode(double c) { return c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1 / 2.4) - 0.055; }

// NaN compares false both ways and falls through to 0.
double clamp01(double v) { return v > 0 ? (v < 1 ? v : 1) : 0; }

uint8_t to_byte(double v01) { return uint8_t(std::lround(v01 * 255)); }

// to_byte(srgb_encode(v)) without a pow per channel: the smallest v giving each byte,
// found once by bisection on doubles, so a lookup gives the very same byte (both sides
// are monotone in v). A 768x768 frame converts in about a millisecond instead of tens.
class SrgbBytes {
public:
    SrgbBytes() {
        for (int k = 1; k < 256; ++k) {
            double lo = 0, hi = 1;  // byte(lo) < k <= byte(hi)
            while (std::nextafter(lo, 1.0) < hi) {
                const double mid = lo + (hi - lo) / 2;
                (to_byte(srgb_encode(mid)) >= k ? hi : lo) = mid;
            }
            first_[k - 1] = hi;
        }
    }
    uint8_t operator()(double v01) const {
        return uint8_t(std::upper_bound(first_, first_ + 255, v01) - first_);
    }

private:
    double first_[255];
};

}  // namespace

Result<std::vector<uint8_t>> srgb8_from_linear(uint32_t width, uint32_t height, const float* rgba) {
    const uint64_t bytes = uint64_t(width) * height * 4;
    // Refuse before converting, so that a huge request allocates nothing.
    if (bytes > (uint64_t(1) << 31)) {
        return Status(ErrorCode::kTooLarge, "image " + std::to_string(width) + "x" + std::to_string(height) +
                                                " is above 2 GiB of pixels");
    }
    std::vector<uint8_t> pixels;
    try {
        pixels.resize(size_t(bytes));
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "cannot allocate memory for the image");
    }
    static const SrgbBytes srgb;
    for (size_t i = 0; i < size_t(bytes); i += 4) {
        const double a = clamp01(rgba[i + 3]);
        uint8_t* out = &pixels[i];
        if (a > 0) {
            for (int c = 0; c < 3; ++c) out[c] = srgb(clamp01(rgba[i + c] / a));
        } else {
            out[0] = out[1] = out[2] = 0;
        }
        out[3] = to_byte(a);
    }
    return pixels;
}

namespace {

Status write_srgb_png(const std::string& path, uint32_t width, uint32_t height, const float* rgba,
                      bool overwrite) {
    auto pixels = srgb8_from_linear(width, height, rgba);
    if (!pixels.ok()) return pixels.status();
    return write_png(path, width, height, 4, pixels->data(), overwrite);
}

// A growable in-memory file: OpenEXR seeks back to fill in the offset table.
class MemoryOStream final : public Imf::OStream {
public:
    MemoryOStream() : Imf::OStream("<memory>") {}
    void write(const char c[], int n) override {
        if (n <= 0) return;
        const size_t end = pos_ + size_t(n);
        if (end > bytes_.size()) bytes_.resize(end);  // geometric growth
        std::memcpy(bytes_.data() + pos_, c, size_t(n));
        pos_ = end;
    }
    uint64_t tellp() override { return pos_; }
    void seekp(uint64_t pos) override { pos_ = size_t(pos); }
    const std::vector<char>& bytes() const { return bytes_; }

private:
    std::vector<char> bytes_;
    size_t pos_ = 0;
};

void encode_exr(MemoryOStream& stream, uint32_t width, uint32_t height, const float* rgba, bool exr_float) {
    Imf::Header header(static_cast<int>(width), static_cast<int>(height));  // ZIP compression, increasing y: top row first
    if (!exr_float) {
        std::vector<Imf::Rgba> half_pixels(size_t(width) * height);
        for (size_t i = 0; i < half_pixels.size(); ++i) {
            const float* p = rgba + 4 * i;
            half_pixels[i] = Imf::Rgba(p[0], p[1], p[2], p[3]);
        }
        Imf::RgbaOutputFile file(stream, header, Imf::WRITE_RGBA);
        file.setFrameBuffer(half_pixels.data(), 1, width);
        file.writePixels(int(height));
        return;
    }
    static constexpr const char* kNames[4] = {"R", "G", "B", "A"};
    for (const char* name : kNames) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    Imf::FrameBuffer frame;
    // OpenEXR only reads through the slices when writing; the cast is for its char* API.
    char* base = const_cast<char*>(reinterpret_cast<const char*>(rgba));
    const size_t x_stride = 4 * sizeof(float), y_stride = x_stride * width;
    for (int c = 0; c < 4; ++c) {
        frame.insert(kNames[c], Imf::Slice(Imf::FLOAT, base + c * sizeof(float), x_stride, y_stride));
    }
    Imf::OutputFile file(stream, header);
    file.setFrameBuffer(frame);
    file.writePixels(int(height));
}

Status write_exr(const std::string& path, uint32_t width, uint32_t height, const float* rgba, bool overwrite,
                 bool exr_float) {
    if (width > uint32_t(INT_MAX) || height > uint32_t(INT_MAX)) {
        return Status(ErrorCode::kInvalidArgument,
                      "image " + std::to_string(width) + "x" + std::to_string(height) + " exceeds EXR's limits");
    }
    // Opening first creates the temporary beside `path` and refuses an existing file
    // before any encoding work.
    AtomicFile file;
    WVOL_RETURN_IF_ERROR(file.open(path, WriteOptions{overwrite}));
    MemoryOStream stream;
    try {
        encode_exr(stream, width, height, rgba, exr_float);
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "cannot allocate memory for the EXR");
    } catch (const std::exception& e) {
        return Status(ErrorCode::kIo, std::string("EXR encoding failed: ") + e.what());
    }
    WVOL_RETURN_IF_ERROR(file.write(stream.bytes().data(), stream.bytes().size()));
    return file.commit();  // on failure the destructor removes the temporary
}

}  // namespace

Status write_rgba_image(const std::string& path, uint32_t width, uint32_t height, const float* rgba,
                        bool overwrite, bool exr_float) {
    const size_t slash = path.rfind('/');
    const size_t dot = path.rfind('.');
    if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) {
        return Status(ErrorCode::kInvalidArgument, "image path has no extension (use .png or .exr)");
    }
    std::string ext = path.substr(dot);
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (ext != ".png" && ext != ".exr") {
        return Status(ErrorCode::kInvalidArgument,
                      "unknown image extension '" + path.substr(dot) + "' (use .png or .exr)");
    }
    if (width == 0 || height == 0 || rgba == nullptr) {
        return Status(ErrorCode::kInvalidArgument,
                      "empty image (" + std::to_string(width) + "x" + std::to_string(height) + ")");
    }
    if (uint64_t(width) * height > (uint64_t(1) << 31)) {
        return Status(ErrorCode::kTooLarge, "image " + std::to_string(width) + "x" + std::to_string(height) +
                                                " is above 2^31 pixels");
    }
    if (ext == ".png") return write_srgb_png(path, width, height, rgba, overwrite);
    return write_exr(path, width, height, rgba, overwrite, exr_float);
}

}  // namespace wvol::io
