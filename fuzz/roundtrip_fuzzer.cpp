// A small volume built from the input (any type, up to 40^3, any keep or lossless): it is
// encoded twice (on 1 and on 2 threads: the bytes must be identical) and decoded.
// Lossless must be exact to the bit; lossy must be finite where the input is finite and
// keep every non-finite voxel bit for bit; the min-max headers must bound the result.
#include <cmath>
#include <vector>

#include "fuzz_util.h"
#include "wvol/wvol.h"

namespace {

double get(const std::vector<uint8_t>& buf, wvol::VoxelType t, uint64_t i) {
    switch (t) {
        case wvol::VoxelType::kU8: return buf[i];
        case wvol::VoxelType::kI16: { int16_t v; std::memcpy(&v, &buf[i * 2], 2); return v; }
        case wvol::VoxelType::kU16: { uint16_t v; std::memcpy(&v, &buf[i * 2], 2); return v; }
        case wvol::VoxelType::kF32: { float v; std::memcpy(&v, &buf[i * 4], 4); return v; }
    }
    return 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    wvol::fuzz::Input in(data, size);
    const auto type = static_cast<wvol::VoxelType>(in.take<uint8_t>() % 4);
    // Any size up to 40, but mostly up to 17 (one block, or one plus a sliver), where a run
    // costs a few blocks rather than 27: three quarters of the byte values map there.
    auto extent = [&in] {
        const uint8_t b = in.take<uint8_t>();
        return b < 192 ? 1u + b % 17u : 1u + b % 40u;
    };
    const uint32_t dx = extent(), dy = extent(), dz = extent();
    const wvol::Dims d{dx, dy, dz};
    const uint8_t keep_byte = in.take<uint8_t>();
    const size_t vs = wvol::voxel_size(type);
    std::vector<uint8_t> voxels(size_t(d.count()) * vs);
    // The voxels: the rest of the input, repeated; zeros when there is none.
    for (size_t i = 0; i < voxels.size() && in.rest_size(); ++i) voxels[i] = in.rest()[i % in.rest_size()];

    wvol::VolumeView view;
    view.data = voxels.data();
    view.type = type;
    view.dims = d;
    wvol::EncodeOptions eo;
    eo.lossless = keep_byte >= 200;
    eo.keep_percent = 1 + keep_byte % 100;  // 1 .. 100
    eo.blocks_per_chunk = 1 + keep_byte % 7;
    eo.threads = 1;
    auto a = wvol::encode(view, eo);
    if (!a.ok()) return 0;  // e.g. refused input; never a crash
    eo.threads = 2;
    auto b = wvol::encode(view, eo);
    WVOL_FUZZ_CHECK(b.ok());
    WVOL_FUZZ_CHECK(a->bytes == b->bytes);

    wvol::OpenOptions o;
    o.threads = 1;
    WVOL_FUZZ_CHECK(wvol::validate(a->bytes.data(), a->bytes.size(), o).ok());
    auto v = wvol::CompressedVolume::from_bytes(a->bytes.data(), a->bytes.size(), o);
    WVOL_FUZZ_CHECK(v.ok());
    std::vector<uint8_t> out(voxels.size());
    WVOL_FUZZ_CHECK(v->decode(out.data(), out.size(), 1).ok());
    if (eo.lossless) {
        WVOL_FUZZ_CHECK(out == voxels);
        return 0;
    }
    for (uint64_t i = 0; i < d.count(); ++i) {
        const double x = get(voxels, type, i), y = get(out, type, i);
        if (std::isfinite(x)) {
            WVOL_FUZZ_CHECK(std::isfinite(y));
        } else {
            WVOL_FUZZ_CHECK(std::memcmp(&voxels[i * vs], &out[i * vs], vs) == 0);
        }
        const uint32_t x0 = uint32_t(i % d.x), y0 = uint32_t(i / d.x % d.y), z0 = uint32_t(i / (uint64_t(d.x) * d.y));
        if (std::isfinite(y)) {
            WVOL_FUZZ_CHECK(y >= v->block_min(x0 / 16, y0 / 16, z0 / 16));
            WVOL_FUZZ_CHECK(y <= v->block_max(x0 / 16, y0 / 16, z0 / 16));
        }
    }
    return 0;
}
