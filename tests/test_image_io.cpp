// write_rgba_image: rendered frames to sRGB PNG and linear OpenEXR, read back with libpng
// and OpenEXR themselves.
#include <doctest/doctest.h>
#include <png.h>
#include <unistd.h>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfRgbaFile.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "temp_dir.h"
#include "wvol/image_io.h"

namespace fs = std::filesystem;
using wvol::ErrorCode;
using wvol::io::write_rgba_image;

namespace {

using wvol::test::TempDir;

size_t entries(const TempDir& d) { return d.names().size(); }


std::string slurp(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// 8-bit RGBA as stored (libpng converts nothing when the file is 8-bit sRGB RGBA).
std::vector<uint8_t> read_png_rgba(const std::string& path, png_uint_32& w, png_uint_32& h) {
    png_image image{};
    image.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_file(&image, path.c_str())) return {};
    if (image.format != PNG_FORMAT_RGBA) {
        png_image_free(&image);
        return {};
    }
    w = image.width;
    h = image.height;
    std::vector<uint8_t> pixels(PNG_IMAGE_SIZE(image));
    if (!png_image_finish_read(&image, nullptr, pixels.data(), 0, nullptr)) return {};
    return pixels;
}

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Three columns, two rows, premultiplied linear RGBA; row 0 is the top row.
const std::vector<float> kFrame = {
    0.5f, 0.5f, 0.5f, 1.0f,      // linear 0.5 -> sRGB 188
    0.25f, 0.1f, 0.0f, 0.5f,     // premultiplied: straight (0.5, 0.2, 0), alpha 128
    0.002f, 1.0f, 0.0f, 1.0f,    // the linear segment: 0.002 * 12.92 * 255 = 6.6 -> 7
    kNaN, -1.0f, 2.0f, 1.0f,     // NaN -> 0, negative -> 0, above 1 -> 255
    0.3f, 0.3f, 0.3f, 0.0f,      // alpha 0: nothing to un-premultiply, black
    0.2f, 0.2f, 0.2f, kNaN,      // NaN alpha counts as 0
};

}  // namespace

TEST_CASE("write_rgba_image: PNG is sRGB with straight alpha") {
    TempDir dir;
    const std::string path = dir.file("frame.png");
    REQUIRE(write_rgba_image(path, 3, 2, kFrame.data(), false).ok());
    png_uint_32 w = 0, h = 0;
    const auto px = read_png_rgba(path, w, h);
    REQUIRE(px.size() == 24);
    CHECK(w == 3);
    CHECK(h == 2);
    const std::vector<uint8_t> expected = {
        188, 188, 188, 255,  //
        188, 124, 0, 128,    // sRGB(0.2) = 124
        7, 255, 0, 255,      //
        0, 0, 255, 255,      //
        0, 0, 0, 0,          //
        0, 0, 0, 0,          //
    };
    CHECK(px == expected);
    // Upper-case extensions work too.
    CHECK(write_rgba_image(dir.file("FRAME.PNG"), 3, 2, kFrame.data(), false).ok());
}

TEST_CASE("write_rgba_image: EXR half round trip") {
    TempDir dir;
    const std::string path = dir.file("frame.exr");
    REQUIRE(write_rgba_image(path, 3, 2, kFrame.data(), false).ok());
    CHECK(slurp(path).substr(0, 4) == std::string("\x76\x2f\x31\x01", 4));

    Imf::RgbaInputFile in(path.c_str());
    CHECK(in.channels() == Imf::WRITE_RGBA);
    const Imath::Box2i dw = in.dataWindow();
    REQUIRE(dw.min.x == 0);
    REQUIRE(dw.min.y == 0);
    REQUIRE(dw.max.x == 2);
    REQUIRE(dw.max.y == 1);
    CHECK(in.header().channels().findChannel("R")->type == Imf::HALF);
    std::vector<Imf::Rgba> back(6);
    in.setFrameBuffer(back.data(), 1, 3);
    in.readPixels(dw.min.y, dw.max.y);
    for (size_t i = 0; i < 6; ++i) {
        CAPTURE(i);
        const half stored[4] = {back[i].r, back[i].g, back[i].b, back[i].a};
        for (int c = 0; c < 4; ++c) {
            const float v = kFrame[4 * i + size_t(c)];
            if (std::isnan(v)) {
                CHECK(stored[c].isNan());  // kept as given: EXR holds what the renderer made
            } else {
                CHECK(float(stored[c]) == float(half(v)));
            }
        }
    }
    CHECK(float(back[1].g) != 0.1f);  // half precision, not float
    CHECK(float(back[3].g) == -1.0f);
}

TEST_CASE("write_rgba_image: EXR float channels are exact") {
    TempDir dir;
    const std::string path = dir.file("frame.exr");
    REQUIRE(write_rgba_image(path, 3, 2, kFrame.data(), false, /*exr_float=*/true).ok());
    Imf::InputFile in(path.c_str());
    const Imf::ChannelList& channels = in.header().channels();
    int count = 0;
    for (auto it = channels.begin(); it != channels.end(); ++it, ++count) CHECK(it.channel().type == Imf::FLOAT);
    CHECK(count == 4);
    std::vector<float> back(24, -7.0f);
    Imf::FrameBuffer frame;
    const char* names[4] = {"R", "G", "B", "A"};
    for (int c = 0; c < 4; ++c) {
        frame.insert(names[c], Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(back.data() + c), 16, 16 * 3));
    }
    in.setFrameBuffer(frame);
    in.readPixels(0, 1);
    for (size_t i = 0; i < 24; ++i) {
        CAPTURE(i);
        if (std::isnan(kFrame[i])) {
            CHECK(std::isnan(back[i]));
        } else {
            CHECK(back[i] == kFrame[i]);
        }
    }
}

TEST_CASE("write_rgba_image: existing files, bad paths") {
    TempDir dir;
    const float one[4] = {1, 1, 1, 1}, zero[4] = {0, 0, 0, 0};
    for (const char* name : {"a.png", "a.exr"}) {
        CAPTURE(name);
        const std::string path = dir.file(name);
        REQUIRE(write_rgba_image(path, 1, 1, one, false).ok());
        const std::string before = slurp(path);
        auto st = write_rgba_image(path, 1, 1, zero, false);
        CHECK(st.code() == ErrorCode::kIo);
        CHECK(contains(st.message(), "already exists"));
        CHECK(slurp(path) == before);
        REQUIRE(write_rgba_image(path, 1, 1, zero, true).ok());
        CHECK(slurp(path) != before);
    }
    CHECK(entries(dir) == 2);  // no temporaries left behind

    auto st = write_rgba_image(dir.file("a.tif"), 1, 1, one, false);
    CHECK(st.code() == ErrorCode::kInvalidArgument);
    CHECK(contains(st.message(), ".tif"));
    st = write_rgba_image(dir.file("noextension"), 1, 1, one, false);
    CHECK(st.code() == ErrorCode::kInvalidArgument);
    CHECK(contains(st.message(), "extension"));
    CHECK(write_rgba_image(dir.file("dir.exr/image"), 1, 1, one, false).code() == ErrorCode::kInvalidArgument);
    CHECK(write_rgba_image(dir.file("e.exr"), 0, 1, one, false).code() == ErrorCode::kInvalidArgument);
    CHECK(write_rgba_image(dir.file("e.png"), 1, 0, one, false).code() == ErrorCode::kInvalidArgument);
    CHECK(write_rgba_image(dir.file("e.png"), 1, 1, nullptr, false).code() == ErrorCode::kInvalidArgument);
    CHECK(write_rgba_image(dir.file("e.exr"), 1u << 16, 1u << 16, one, false).code() == ErrorCode::kTooLarge);
    CHECK(write_rgba_image(dir.file("no/such/dir.exr"), 1, 1, one, false).code() == ErrorCode::kIo);
    CHECK(write_rgba_image(dir.file("no/such/dir.png"), 1, 1, one, false).code() == ErrorCode::kIo);
    CHECK(entries(dir) == 2);
}

TEST_CASE("srgb8_from_linear: the table gives the bytes of the sRGB formula, boundaries included") {
    // Every value near each byte's rounding boundary, plus a sweep: the lookup must agree
    // with round(255 * srgb(v)) computed here with pow.
    auto srgb = [](double c) { return c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1 / 2.4) - 0.055; };
    std::vector<float> rgba;
    for (int k = 0; k < 256; ++k) {
        // The linear value whose encoding is (k + 0.5) / 255, and its float neighbours.
        const double target = (k + 0.5) / 255, lin = target <= 0.04045 ? target / 12.92 : std::pow((target + 0.055) / 1.055, 2.4);
        float f = float(lin);
        for (int step = 0; step < 6; ++step) f = std::nextafter(f, 0.0f);
        for (int step = 0; step < 12; ++step, f = std::nextafter(f, 2.0f)) rgba.insert(rgba.end(), {f, f, f, 1.0f});
    }
    for (int i = 0; i <= 100000; ++i) {
        const float v = float(i) / 100000;
        rgba.insert(rgba.end(), {v, v * 0.5f, v * v, 0.25f + 0.75f * v});
    }
    const uint32_t n = uint32_t(rgba.size() / 4);
    auto bytes = wvol::io::srgb8_from_linear(n, 1, rgba.data());
    REQUIRE(bytes.ok());
    uint64_t wrong = 0;
    for (uint32_t i = 0; i < n; ++i) {
        const double a = std::clamp(double(rgba[4 * i + 3]), 0.0, 1.0);
        for (int c = 0; c < 3; ++c) {
            const double v = std::clamp(double(rgba[4 * i + c]) / a, 0.0, 1.0);
            wrong += (*bytes)[4 * i + c] != uint8_t(std::lround(srgb(v) * 255));
        }
    }
    CHECK(wrong == 0);
}
