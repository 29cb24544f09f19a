// Adversarial volumes. Each is small (at most 48^3) so that the whole suite, at several
// keeps and for three codecs, runs in seconds inside `make test`.
#include "wvol/eval/stability.h"

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>

namespace wvol::eval {
namespace {

// SplitMix64: a tiny, well-mixed generator whose output is the same everywhere.
struct Rng {
    uint64_t s;
    uint64_t next() {
        uint64_t z = (s += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    double uniform() { return double(next() >> 11) * 0x1.0p-53; }  // [0, 1)
};

template <class T>
io::Volume fill(Dims d, const std::function<T(uint32_t, uint32_t, uint32_t)>& f) {
    io::Volume v;
    if constexpr (std::is_same_v<T, uint8_t>) v.type = VoxelType::kU8;
    if constexpr (std::is_same_v<T, int16_t>) v.type = VoxelType::kI16;
    if constexpr (std::is_same_v<T, uint16_t>) v.type = VoxelType::kU16;
    if constexpr (std::is_same_v<T, float>) v.type = VoxelType::kF32;
    v.dims = d;
    v.data.resize(d.count() * sizeof(T));
    T* p = reinterpret_cast<T*>(v.data.data());
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x) *p++ = f(x, y, z);
    return v;
}

constexpr Dims kCube{48, 48, 48};
// Not a multiple of 16 on any axis, so edge blocks carry padding.
constexpr Dims kOdd{41, 37, 45};

// A smooth field in [-1, 1], for cases that need ordinary content around the trouble.
double smooth(uint32_t x, uint32_t y, uint32_t z) {
    return std::sin(0.21 * x) * std::cos(0.17 * y) * std::sin(0.13 * z + 0.5);
}

struct Entry {
    const char* name;
    const char* what;
    std::function<io::Volume()> make;
};

// The cases in table order: one entry a case, a table rather than steps, hence its length.
const std::vector<Entry>& entries() {
    static const std::vector<Entry> list = {
        {"noise_u8", "uniform white noise over 0..255 (incompressible)",
         [] {
             Rng r{1};
             return fill<uint8_t>(kCube, [&](auto, auto, auto) { return uint8_t(r.next() >> 56); });
         }},
        {"noise_i16", "uniform white noise over the whole int16 range",
         [] {
             Rng r{2};
             return fill<int16_t>(kCube, [&](auto, auto, auto) { return int16_t(uint16_t(r.next() >> 48)); });
         }},
        {"noise_f32", "uniform white noise in [-1, 1)",
         [] {
             Rng r{3};
             return fill<float>(kCube, [&](auto, auto, auto) { return float(2 * r.uniform() - 1); });
         }},
        {"constant_i16", "every voxel 1234", [] { return fill<int16_t>(kOdd, [](auto, auto, auto) { return int16_t(1234); }); }},
        {"constant_f32", "every voxel -0.75", [] { return fill<float>(kOdd, [](auto, auto, auto) { return -0.75f; }); }},
        {"impulse_i16", "zeros with one voxel of 32767 at (17, 9, 30)",
         [] {
             return fill<int16_t>(kCube, [](uint32_t x, uint32_t y, uint32_t z) {
                 return int16_t(x == 17 && y == 9 && z == 30 ? 32767 : 0);
             });
         }},
        {"checker1_i16", "checkerboard of period 1, -1000/+1000 (all energy in the finest details)",
         [] {
             return fill<int16_t>(kCube, [](uint32_t x, uint32_t y, uint32_t z) {
                 return int16_t((x + y + z) % 2 ? 1000 : -1000);
             });
         }},
        {"step_block_u16", "step 0 -> 4000 at x = 16 (a block boundary)",
         [] { return fill<uint16_t>(kCube, [](uint32_t x, auto, auto) { return uint16_t(x >= 16 ? 4000 : 0); }); }},
        {"step_cell_u16", "step 0 -> 4000 at x = 20 (a cell boundary inside a block)",
         [] { return fill<uint16_t>(kCube, [](uint32_t x, auto, auto) { return uint16_t(x >= 20 ? 4000 : 0); }); }},
        {"step_off_u16", "steps 0 -> 4000 at x = 17, y = 22, z = 31 (just off block and cell boundaries)",
         [] {
             return fill<uint16_t>(kCube, [](uint32_t x, uint32_t y, uint32_t z) {
                 return uint16_t(1000 * (x >= 17) + 1000 * (y >= 22) + 2000 * (z >= 31));
             });
         }},
        {"ramp_i16", "linear ramp 10x + 20y + 30z - 3000",
         [] {
             return fill<int16_t>(kOdd, [](uint32_t x, uint32_t y, uint32_t z) {
                 return int16_t(10 * int(x) + 20 * int(y) + 30 * int(z) - 3000);
             });
         }},
        {"ramp_f32", "linear ramp 0.01 (x + 2y + 3z)",
         [] {
             return fill<float>(kOdd, [](uint32_t x, uint32_t y, uint32_t z) { return 0.01f * float(x + 2 * y + 3 * z); });
         }},
        {"extremes_i16", "random -32768 / 32767 (largest possible transform sums)",
         [] {
             Rng r{4};
             return fill<int16_t>(kCube, [&](auto, auto, auto) { return int16_t(r.next() >> 63 ? 32767 : -32768); });
         }},
        {"extremes_u16", "random 0 / 65535",
         [] {
             Rng r{5};
             return fill<uint16_t>(kCube, [&](auto, auto, auto) { return uint16_t(r.next() >> 63 ? 65535 : 0); });
         }},
        {"extremes_f32", "random -1e30 / +1e30",
         [] {
             Rng r{6};
             return fill<float>(kCube, [&](auto, auto, auto) { return r.next() >> 63 ? 1e30f : -1e30f; });
         }},
        {"float_max_f32", "random -FLT_MAX / +FLT_MAX (sums overflow float)",
         [] {
             Rng r{7};
             constexpr float m = std::numeric_limits<float>::max();
             return fill<float>(kCube, [&](auto, auto, auto) { return r.next() >> 63 ? m : -m; });
         }},
        {"subnormal_f32", "smooth field scaled into the subnormal range (|v| < 1.2e-38)",
         [] {
             constexpr float dmin = std::numeric_limits<float>::denorm_min();
             return fill<float>(kCube, [](uint32_t x, uint32_t y, uint32_t z) {
                 return float(std::round(smooth(x, y, z) * 1e6)) * dmin;
             });
         }},
        {"nan_inf_f32", "smooth field with 1% NaN, +Inf and -Inf voxels and one all-NaN block",
         [] {
             Rng r{8};
             return fill<float>(kCube, [&](uint32_t x, uint32_t y, uint32_t z) {
                 if (x >= 32 && y < 16 && z < 16) return std::numeric_limits<float>::quiet_NaN();
                 uint64_t u = r.next() % 300;
                 if (u == 0) return std::numeric_limits<float>::quiet_NaN();
                 if (u == 1) return std::numeric_limits<float>::infinity();
                 if (u == 2) return -std::numeric_limits<float>::infinity();
                 return float(100 * smooth(x, y, z));
             });
         }},
        {"size_1x1x1", "a single voxel", [] { return fill<int16_t>({1, 1, 1}, [](auto, auto, auto) { return int16_t(-77); }); }},
        {"size_1x1x300", "one column of 300 voxels, smooth plus noise",
         [] {
             Rng r{9};
             return fill<int16_t>({1, 1, 300}, [&](auto, auto, uint32_t z) {
                 return int16_t(1000 * smooth(3, 5, z) + double(r.next() % 21) - 10);
             });
         }},
        {"size_17x1x300", "17 x 1 x 300: one voxel past a block on x, thin in y",
         [] {
             Rng r{10};
             return fill<int16_t>({17, 1, 300}, [&](uint32_t x, auto, uint32_t z) {
                 return int16_t(1000 * smooth(x, 5, z) + double(r.next() % 21) - 10);
             });
         }},
    };
    return list;
}

}  // namespace

std::vector<std::string> stability_case_names() {
    std::vector<std::string> out;
    for (const Entry& e : entries()) out.push_back(e.name);
    return out;
}

StabilityCase make_stability_case(const std::string& name) {
    for (const Entry& e : entries())
        if (name == e.name) return {e.name, e.what, e.make()};
    return {};
}

}  // namespace wvol::eval
