// Small volume generators and helpers shared by the tests.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include <doctest/doctest.h>

#include "wvol/wvol.h"

namespace wvol::test {

// An owning test volume in native order.
struct TestVolume {
    VoxelType type;
    Dims dims;
    std::vector<uint8_t> bytes;
    VolumeView view() const {
        VolumeView v;
        v.data = bytes.data();
        v.type = type;
        v.dims = dims;
        return v;
    }
    template <class T>
    void set(uint64_t i, T v) {
        std::memcpy(bytes.data() + i * sizeof(T), &v, sizeof(T));
    }
};

// Encoder options for the two modes.
inline EncodeOptions lossless() {
    EncodeOptions o;
    o.lossless = true;
    return o;
}
inline EncodeOptions lossy(double keep) {
    EncodeOptions o;
    o.keep_percent = keep;
    return o;
}

// A view of a plain vector of voxels.
template <class T>
VolumeView view_of(const std::vector<T>& v, VoxelType type, Dims d) {
    VolumeView out;
    out.data = v.data();
    out.type = type;
    out.dims = d;
    return out;
}

// A zero-filled volume of the given type and size.
inline TestVolume blank(VoxelType type, Dims d) {
    return TestVolume{type, d, std::vector<uint8_t>(d.count() * voxel_size(type), 0)};
}

// Smooth structure plus noise, spanning most of the type's range; `extremes` also
// sprinkles the type's min and max (and for float: -0, subnormals, huge values).
inline TestVolume make_volume(VoxelType type, Dims d, uint32_t seed, bool extremes = false) {
    TestVolume t{type, d, std::vector<uint8_t>(d.count() * voxel_size(type))};
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> noise(-1, 1);
    double lo = 0, hi = 255;
    if (type == VoxelType::kI16) lo = -32768, hi = 32767;
    if (type == VoxelType::kU16) lo = 0, hi = 65535;
    if (type == VoxelType::kF32) lo = -1000, hi = 3000;
    uint64_t i = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x, ++i) {
                double s = 0.5 + 0.35 * std::sin(0.3 * x + 0.2 * y) * std::cos(0.15 * z) + 0.1 * noise(rng);
                if ((x / 5 + y / 7 + z / 3) % 4 == 0) s = 0.9;  // sharp edges
                double v = lo + std::clamp(s, 0.0, 1.0) * (hi - lo);
                if (extremes && rng() % 11 == 0) v = (rng() & 1) ? hi : lo;
                switch (type) {
                    case VoxelType::kU8: t.bytes[i] = uint8_t(std::lround(v)); break;
                    case VoxelType::kI16: { int16_t q = int16_t(std::lround(v)); std::memcpy(&t.bytes[2 * i], &q, 2); break; }
                    case VoxelType::kU16: { uint16_t q = uint16_t(std::lround(v)); std::memcpy(&t.bytes[2 * i], &q, 2); break; }
                    case VoxelType::kF32: {
                        float f = float(v);
                        if (extremes) {
                            uint32_t r = uint32_t(rng() % 13);
                            if (r == 0) f = -0.0f;
                            if (r == 1) f = std::numeric_limits<float>::denorm_min() * float(rng() % 100);
                            if (r == 2) f = (rng() & 1) ? 1e30f : -1e30f;
                        }
                        std::memcpy(&t.bytes[4 * i], &f, 4);
                        break;
                    }
                }
            }
    return t;
}

inline double value_at(const TestVolume& t, uint64_t i) {
    switch (t.type) {
        case VoxelType::kU8: return t.bytes[i];
        case VoxelType::kI16: { int16_t v; std::memcpy(&v, &t.bytes[2 * i], 2); return v; }
        case VoxelType::kU16: { uint16_t v; std::memcpy(&v, &t.bytes[2 * i], 2); return v; }
        case VoxelType::kF32: { float v; std::memcpy(&v, &t.bytes[4 * i], 4); return v; }
    }
    return 0;
}

// The encoding of v with o; a failed encode fails the test with its message.
inline Encoded must_encode(const VolumeView& v, const EncodeOptions& o) {
    auto e = encode(v, o);
    REQUIRE_MESSAGE(e.ok(), e.status().message());
    return std::move(e).value();
}

// The whole volume at level 0; a failed decode fails the test (two failed decodes must
// never compare equal as two buffers of zeros).
// `v` encoded at `keep` percent and opened from the bytes.
inline CompressedVolume encode_keep(const VolumeView& v, double keep) {
    EncodeOptions eo;
    eo.keep_percent = keep;
    auto enc = encode(v, eo);
    REQUIRE_MESSAGE(enc.ok(), enc.status().message());
    auto cv = CompressedVolume::from_bytes(enc->bytes.data(), enc->bytes.size());
    REQUIRE_MESSAGE(cv.ok(), cv.status().message());
    return std::move(cv).value();
}

inline TestVolume decode_all(const CompressedVolume& cv, int threads = 0) {
    const VolumeInfo& info = cv.info();
    TestVolume t{info.type, info.dims, std::vector<uint8_t>(info.original_bytes)};
    const Status s = cv.decode(t.bytes.data(), t.bytes.size(), threads);
    REQUIRE_MESSAGE(s.ok(), "decode failed: " << s.message());
    return t;
}

}  // namespace wvol::test
