// A small volume built from the input (any type, up to 40^3, any keep or lossless): it is
// encoded twice (on 1 and on 2 threads: the bytes must be identical) and decoded.
// Lossless must be exact to the bit; lossy must be finite where the input is finite and
// keep every non-finite voxel bit for bit; the min-max headers must bound the result.
// Half the lossy inputs are encoded once more for a scene of one or two value intervals
// taken from their own voxels (EncodeOptions::scene): the same invariants hold; a block the
// scene hides (recomputed here by the header's rule) keeps only its cell averages, or is
// exact; and without spend_on_visible every other block decodes exactly as without the
// scene, and a hidden block that was lossy keeps the same averages. A quarter of them are
// encoded under a max-error bound (EncodeOptions::max_error), which every voxel must meet;
// every lossy file of major 3 decodes inside the input's finite range. Each encode that a
// streaming encode can do is done streamed too, and must give the same bytes.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "fuzz_util.h"
#include "wvol/block_grid.h"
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

// Voxel i's coordinates in a grid of dims d (x fastest).
struct Xyz {
    uint32_t x, y, z;
};
Xyz coords(uint64_t i, const wvol::Dims& d) {
    return {uint32_t(i % d.x), uint32_t(i / d.x % d.y), uint32_t(i / (uint64_t(d.x) * d.y))};
}

// The range of the finite voxels; lo > hi when there is none.
std::pair<double, double> finite_range(const std::vector<uint8_t>& voxels, wvol::VoxelType t, uint64_t n) {
    double lo = INFINITY, hi = -INFINITY;
    for (uint64_t i = 0; i < n; ++i) {
        const double x = get(voxels, t, i);
        if (std::isfinite(x)) lo = std::min(lo, x), hi = std::max(hi, x);
    }
    return {lo, hi};
}

// Lossy: finite where the input is finite, non-finite voxels bit for bit, every finite
// value inside its block's min-max header and (the output range of major 3) inside the
// input's finite range, and within `bound` of the input.
void check_lossy(const std::vector<uint8_t>& voxels, const std::vector<uint8_t>& out, wvol::VoxelType t,
                 const wvol::Dims& d, const wvol::CompressedVolume& v, double bound = INFINITY) {
    const size_t vs = wvol::voxel_size(t);
    const auto [lo, hi] = finite_range(voxels, t, d.count());
    const bool clamped = v.info().version_major == 3;
    for (uint64_t i = 0; i < d.count(); ++i) {
        const double x = get(voxels, t, i), y = get(out, t, i);
        if (std::isfinite(x)) {
            WVOL_FUZZ_CHECK(std::isfinite(y));
            WVOL_FUZZ_CHECK(std::fabs(y - x) <= bound);
            if (clamped) WVOL_FUZZ_CHECK(y >= lo && y <= hi);
        } else {
            WVOL_FUZZ_CHECK(std::memcmp(&voxels[i * vs], &out[i * vs], vs) == 0);
        }
        const auto [x0, y0, z0] = coords(i, d);
        const uint32_t bx = x0 / wvol::kBlockEdge, by = y0 / wvol::kBlockEdge, bz = z0 / wvol::kBlockEdge;
        if (std::isfinite(y)) {
            WVOL_FUZZ_CHECK(y >= v.block_min(bx, by, bz));
            WVOL_FUZZ_CHECK(y <= v.block_max(bx, by, bz));
        }
    }
}

// The block of voxel (x, y, z).
uint64_t block_of(const wvol::BlockGrid& grid, uint32_t x, uint32_t y, uint32_t z) {
    return grid.id(x / wvol::kBlockEdge, y / wvol::kBlockEdge, z / wvol::kBlockEdge);
}

// Per block of the 16^3 grid, whether `visible` hides it: the range of the original voxels
// (as float, NaN left out) of the block and its up to 26 neighbours meets no interval.
std::vector<bool> hidden_blocks(const std::vector<uint8_t>& voxels, wvol::VoxelType t, const wvol::Dims& d,
                                const std::vector<wvol::ValueInterval>& visible) {
    const wvol::BlockGrid grid(d);
    const size_t n = size_t(grid.count());
    std::vector<float> lo(n, std::numeric_limits<float>::infinity()), hi(n, -std::numeric_limits<float>::infinity());
    for (uint64_t i = 0; i < d.count(); ++i) {
        const float f = float(get(voxels, t, i));
        const auto [x, y, z] = coords(i, d);
        const uint64_t b = block_of(grid, x, y, z);
        if (f < lo[b]) lo[b] = f;
        if (f > hi[b]) hi[b] = f;
    }
    std::vector<bool> hidden(n);
    for (uint64_t b = 0; b < n; ++b) {
        const wvol::GridCoord k = grid.coords(b);
        float mn = std::numeric_limits<float>::infinity(), mx = -mn;
        for (uint32_t z = k.z ? k.z - 1 : 0; z <= std::min(k.z + 1, grid.nz - 1); ++z)
            for (uint32_t y = k.y ? k.y - 1 : 0; y <= std::min(k.y + 1, grid.ny - 1); ++y)
                for (uint32_t x = k.x ? k.x - 1 : 0; x <= std::min(k.x + 1, grid.nx - 1); ++x) {
                    mn = std::min(mn, lo[grid.id(x, y, z)]);
                    mx = std::max(mx, hi[grid.id(x, y, z)]);
                }
        bool meets = false;
        for (const wvol::ValueInterval& v : visible) meets |= double(mn) <= v.hi && v.lo <= double(mx);
        hidden[b] = !meets;
    }
    return hidden;
}

// One fuzz input: the volume and how to code it.
struct Case {
    wvol::VoxelType type;
    wvol::Dims dims;
    uint8_t keep_byte, scene_byte;
    uint16_t picks[4] = {};
    std::vector<uint8_t> voxels;
};

Case read_case(const uint8_t* data, size_t size) {
    wvol::fuzz::Input in(data, size);
    Case c;
    c.type = static_cast<wvol::VoxelType>(1 + in.take<uint8_t>() % 4);  // kU8 .. kF32
    // Any size up to 40, but mostly up to 17 (one block, or one plus a sliver), where a run
    // costs a few blocks rather than 27: three quarters of the byte values map there.
    auto extent = [&in] {
        const uint8_t b = in.take<uint8_t>();
        return b < 192 ? 1u + b % 17u : 1u + b % 40u;
    };
    const uint32_t dx = extent(), dy = extent(), dz = extent();
    c.dims = {dx, dy, dz};
    c.keep_byte = in.take<uint8_t>();
    // A scene from bit 7: one interval, or two (bit 0), between voxels the next bytes pick;
    // bit 1 spends the details on the visible blocks. Bit 6 adds a bounded encode, bits 0-4
    // its bound's exponent (check_bound).
    c.scene_byte = in.take<uint8_t>();
    if (c.scene_byte & 0x80)
        for (int k = 0; k < 2 + 2 * (c.scene_byte & 1); ++k) c.picks[k] = in.take<uint16_t>();
    c.voxels.resize(size_t(c.dims.count()) * wvol::voxel_size(c.type));
    // The voxels: the rest of the input, repeated; zeros when there is none.
    for (size_t i = 0; i < c.voxels.size() && in.rest_size(); ++i) c.voxels[i] = in.rest()[i % in.rest_size()];
    return c;
}

// The volume in memory as a streaming encode reads it, and the file it writes.
class ViewReader final : public wvol::SlabReader {
public:
    explicit ViewReader(const wvol::VolumeView& v) : v_(v) {}
    wvol::Status read(uint32_t z0, uint32_t nz, void* out) override {
        const size_t slice = size_t(v_.dims.x) * v_.dims.y * wvol::voxel_size(v_.type);
        std::memcpy(out, static_cast<const uint8_t*>(v_.data) + z0 * slice, nz * slice);
        return wvol::Status::Ok();
    }

private:
    const wvol::VolumeView& v_;
};

class BytesSink final : public wvol::FileSink {
public:
    wvol::Status write_at(uint64_t offset, const void* data, size_t n) override {
        if (bytes.size() < offset + n) bytes.resize(offset + n);
        std::memcpy(bytes.data() + offset, data, n);
        return wvol::Status::Ok();
    }
    std::vector<uint8_t> bytes;
};

// Encodes on `threads` and on the other count (the bytes must match), and streamed (the
// bytes must match again: encode_streaming), validates and opens.
wvol::Result<wvol::CompressedVolume> encode_twice(const wvol::VolumeView& view, wvol::EncodeOptions eo,
                                                 std::vector<uint8_t>& bytes, wvol::EncodeStats* stats) {
    auto a = wvol::encode(view, eo);
    if (!a.ok()) return a.status();
    eo.threads = eo.threads == 1 ? 2 : 1;
    auto b = wvol::encode(view, eo);
    WVOL_FUZZ_CHECK(b.ok() && a->bytes == b->bytes);
    if (eo.target_rmse == 0 && eo.target_psnr_db == 0 && eo.target_bytes == 0 && eo.scene.visible.empty() &&
        (eo.lossless || eo.keep_percent > 0)) {
        ViewReader reader(view);
        BytesSink sink;
        auto s = wvol::encode_streaming(view, reader, sink, eo);
        WVOL_FUZZ_CHECK(s.ok() && sink.bytes == a->bytes);
    }
    bytes = std::move(a->bytes);
    if (stats) *stats = a->stats;
    wvol::OpenOptions o;
    o.threads = 1;
    WVOL_FUZZ_CHECK(wvol::validate(bytes.data(), bytes.size(), o).ok());
    auto v = wvol::CompressedVolume::from_bytes(bytes.data(), bytes.size(), o);
    WVOL_FUZZ_CHECK(v.ok());
    return v;
}

// Blocks not hidden decode as without the scene (unless the details were spent on them).
// A hidden block keeps only its cell averages, so each of its cells is one value, or it is
// exact (a block that needs to be, e.g. with NaN, stays so). Returns, per block, whether it
// was lossy without the scene.
std::vector<uint8_t> check_hidden_blocks(const Case& c, const std::vector<bool>& hidden, const std::vector<uint8_t>& out,
                                         const std::vector<uint8_t>& sout, bool spend_on_visible) {
    const wvol::Dims& d = c.dims;
    const size_t vs = wvol::voxel_size(c.type);
    const wvol::BlockGrid grid(d);
    std::vector<uint8_t> exact(hidden.size(), 1), flat(hidden.size(), 1), lossy_before(hidden.size(), 0);
    for (uint64_t i = 0; i < d.count(); ++i) {
        const auto [x, y, z] = coords(i, d);
        const uint64_t b = block_of(grid, x, y, z);
        const uint8_t* got = &sout[i * vs];
        if (!hidden[b]) {
            if (!spend_on_visible) WVOL_FUZZ_CHECK(std::memcmp(&out[i * vs], got, vs) == 0);
            continue;
        }
        const uint64_t corner = (uint64_t(z & ~3u) * d.y + (y & ~3u)) * d.x + (x & ~3u);  // of its cell
        exact[b] &= std::memcmp(got, &c.voxels[i * vs], vs) == 0;
        flat[b] &= std::memcmp(got, &sout[corner * vs], vs) == 0;
        lossy_before[b] |= std::memcmp(&out[i * vs], &c.voxels[i * vs], vs) != 0;
    }
    for (size_t b = 0; b < hidden.size(); ++b)
        if (hidden[b]) WVOL_FUZZ_CHECK(exact[b] || flat[b]);
    return lossy_before;
}

// The averages a hidden block keeps are those of its lossy record without the scene. (A
// block coded exactly without the scene, its record being longer than its voxels, has a
// short record once hidden: its level 2 then comes from other numbers.)
void check_hidden_averages(const Case& c, const std::vector<bool>& hidden, const std::vector<uint8_t>& lossy_before,
                           const wvol::CompressedVolume& v, const wvol::CompressedVolume& sv) {
    const size_t vs = wvol::voxel_size(c.type);
    const wvol::BlockGrid grid(c.dims);
    const wvol::Dims cells = v.dims_at_level(2);
    const size_t avg_bytes = size_t(cells.count()) * vs;
    std::vector<uint8_t> avg(avg_bytes), savg(avg_bytes);
    WVOL_FUZZ_CHECK(v.decode(avg.data(), avg_bytes, 1, 2).ok() && sv.decode(savg.data(), avg_bytes, 1, 2).ok());
    for (uint64_t k = 0; k < cells.count(); ++k) {
        const auto [x, y, z] = coords(k, cells);
        const uint64_t b = block_of(grid, wvol::kCellEdge * x, wvol::kCellEdge * y, wvol::kCellEdge * z);
        if (!hidden[b] || lossy_before[b]) WVOL_FUZZ_CHECK(std::memcmp(&avg[k * vs], &savg[k * vs], vs) == 0);
    }
}

// The lossy case once more with a scene taken from its own voxels.
void check_scene(const Case& c, const wvol::VolumeView& view, wvol::EncodeOptions so, const std::vector<uint8_t>& out,
                 const wvol::CompressedVolume& v) {
    const uint64_t n = c.dims.count();
    for (int k = 0; k < 1 + (c.scene_byte & 1); ++k) {
        const double p = get(c.voxels, c.type, c.picks[2 * k] % n), q = get(c.voxels, c.type, c.picks[2 * k + 1] % n);
        if (std::isnan(p) || std::isnan(q)) return;
        so.scene.visible.push_back({std::min(p, q), std::max(p, q)});
    }
    so.spend_on_visible = c.scene_byte & 2;
    so.threads = 2;
    std::vector<uint8_t> bytes;
    wvol::EncodeStats stats;
    auto sv = encode_twice(view, so, bytes, &stats);
    WVOL_FUZZ_CHECK(sv.ok());
    WVOL_FUZZ_CHECK(sv->info().scene_visible.size() == so.scene.visible.size());
    std::vector<uint8_t> sout(c.voxels.size());
    WVOL_FUZZ_CHECK(sv->decode(sout.data(), sout.size(), 1).ok());
    check_lossy(c.voxels, sout, c.type, c.dims, *sv);
    const std::vector<bool> hidden = hidden_blocks(c.voxels, c.type, c.dims, so.scene.visible);
    WVOL_FUZZ_CHECK(stats.hidden_blocks <= uint64_t(std::count(hidden.begin(), hidden.end(), true)));
    const std::vector<uint8_t> lossy_before = check_hidden_blocks(c, hidden, out, sout, so.spend_on_visible);
    if (!so.spend_on_visible) check_hidden_averages(c, hidden, lossy_before, v, *sv);
}

// The case once more under a guaranteed bound, 2^-k of the finite range (at least 1 for
// integers), at its keep or (odd keep byte) the keep the encoder searches: every finite
// voxel within it, and the file records it.
void check_bound(const Case& c, const wvol::VolumeView& view, wvol::EncodeOptions bo) {
    const auto [lo, hi] = finite_range(c.voxels, c.type, c.dims.count());
    const double range = hi > lo && std::isfinite(hi - lo) ? hi - lo : 1.0;
    double bound = std::ldexp(range, -int(c.scene_byte & 0x1F));
    if (c.type != wvol::VoxelType::kF32) bound = std::max(1.0, std::floor(bound));
    if (!(bound > 0) || !std::isfinite(bound)) return;  // a subnormal range underflowed
    bo.max_error = bound;
    if (c.keep_byte & 1) bo.keep_percent = 0;
    bo.scene = {};
    std::vector<uint8_t> bytes;
    auto bv = encode_twice(view, bo, bytes, nullptr);
    WVOL_FUZZ_CHECK(bv.ok());
    WVOL_FUZZ_CHECK(bv->info().max_error == bound);
    std::vector<uint8_t> bout(c.voxels.size());
    WVOL_FUZZ_CHECK(bv->decode(bout.data(), bout.size(), 1).ok());
    check_lossy(c.voxels, bout, c.type, c.dims, *bv, bound);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const Case c = read_case(data, size);
    wvol::VolumeView view;
    view.data = c.voxels.data();
    view.type = c.type;
    view.dims = c.dims;
    wvol::EncodeOptions eo;
    eo.lossless = c.keep_byte >= 200;
    eo.keep_percent = 1 + c.keep_byte % 100;  // 1 .. 100
    eo.blocks_per_chunk = 1 + c.keep_byte % 7;
    eo.threads = 1;
    std::vector<uint8_t> bytes;
    auto v = encode_twice(view, eo, bytes, nullptr);
    if (!v.ok()) return 0;  // e.g. refused input; never a crash
    wvol::fuzz::accepted();
    std::vector<uint8_t> out(c.voxels.size());
    WVOL_FUZZ_CHECK(v->decode(out.data(), out.size(), 1).ok());
    if (eo.lossless) {
        WVOL_FUZZ_CHECK(out == c.voxels);
        return 0;
    }
    check_lossy(c.voxels, out, c.type, c.dims, *v);
    if (c.scene_byte & 0x80) check_scene(c, view, eo, out, *v);
    if (c.scene_byte & 0x40) check_bound(c, view, eo);
    return 0;
}
