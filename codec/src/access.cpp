// Access to an open volume: regions, cells, blocks, voxels and their ranges, every level;
// and the header check that the validator adds to opening (wvol.h, "Reading").
#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>

#include "block_decode.h"
#include "check.h"
#include "chunk_cache.h"
#include "dispatch.h"
#include "parallel.h"
#include "volume_impl.h"
#include "wvol/wvol.h"

namespace wvol {
namespace {

using namespace detail;

// Decodes `box` (level coordinates, half-open) into out, x fastest, by whole blocks.
template <class T>
void decode_box(const VolumeImpl& vol, const Box& box, int level, T* out, int threads) {
    const uint32_t edge = kBlockEdge >> level, cedge = kCellEdge >> level;
    const uint32_t bx0 = box.x0 / edge, bx1 = (box.x1 + edge - 1) / edge;
    const uint32_t by0 = box.y0 / edge, by1 = (box.y1 + edge - 1) / edge;
    const uint32_t bz0 = box.z0 / edge, bz1 = (box.z1 + edge - 1) / edge;
    const uint64_t nx = bx1 - bx0, ny = by1 - by0, nz = bz1 - bz0;
    const uint64_t ox = box.x1 - box.x0, oy = box.y1 - box.y0;
    // 32 blocks a grab: a thread started per call costs about what decoding a dozen partly
    // covered blocks does, so a small box (a 32^3 region touches at most 27) stays on the
    // caller's thread; 1.4x faster on a batch of them than 8 a grab with 2 threads. Lazily
    // opened, a chunk a grab at least: threads taking halves of one chunk would wait for
    // each other's expansion of it, one expanding at a time.
    const uint64_t grain = vol.lazy ? std::max<uint64_t>(32, vol.lazy->blocks_per_chunk()) : 32;
    parallel_for(nx * ny * nz, threads, grain, [&](uint64_t i, int) {
        const uint32_t bx = bx0 + uint32_t(i % nx), by = by0 + uint32_t((i / nx) % ny),
                       bz = bz0 + uint32_t(i / (nx * ny));
        const uint32_t x0 = std::max(box.x0, bx * edge), x1 = std::min(box.x1, (bx + 1) * edge);
        const uint32_t y0 = std::max(box.y0, by * edge), y1 = std::min(box.y1, (by + 1) * edge);
        const uint32_t z0 = std::max(box.z0, bz * edge), z1 = std::min(box.z1, (bz + 1) * edge);
        // The block's part of the box [cx0, cx1) x [cy0, cy1) x [cz0, cz1) from a decoded run of edge
        // e whose first value is at (ex, ey, ez).
        auto copy = [&](const T* buf, uint32_t e, uint32_t ex, uint32_t ey, uint32_t ez, uint32_t cx0, uint32_t cx1,
                        uint32_t cy0, uint32_t cy1, uint32_t cz0, uint32_t cz1) {
            for (uint32_t z = cz0; z < cz1; ++z)
                for (uint32_t y = cy0; y < cy1; ++y)
                    std::memcpy(out + ((z - box.z0) * oy + (y - box.y0)) * ox + (cx0 - box.x0),
                                buf + (size_t(z - ez) * e + (y - ey)) * e + (cx0 - ex), (cx1 - cx0) * sizeof(T));
        };
        // A box that misses some of the block's cells (a slice, a small region) decodes only
        // the cells it touches: a plane costs a quarter of its blocks' work, not all of it.
        const uint32_t ncells = ((x1 - 1) / cedge - x0 / cedge + 1) * ((y1 - 1) / cedge - y0 / cedge + 1) *
                                ((z1 - 1) / cedge - z0 / cedge + 1);
        if (ncells < kCellsPerBlock) {
            T cell[64];
            for (uint32_t cz = z0 / cedge; cz <= (z1 - 1) / cedge; ++cz)
                for (uint32_t cy = y0 / cedge; cy <= (y1 - 1) / cedge; ++cy)
                    for (uint32_t cx = x0 / cedge; cx <= (x1 - 1) / cedge; ++cx) {
                        decode_cell_at(vol, cx, cy, cz, level, cell);
                        const uint32_t ex = cx * cedge, ey = cy * cedge, ez = cz * cedge;
                        copy(cell, cedge, ex, ey, ez, std::max(x0, ex), std::min(x1, ex + cedge), std::max(y0, ey),
                             std::min(y1, ey + cedge), std::max(z0, ez), std::min(z1, ez + cedge));
                    }
            return;
        }
        alignas(64) T buf[kBlockVoxels];
        decode_block(vol, vol.grid.id(bx, by, bz), level, buf);
        copy(buf, edge, bx * edge, by * edge, bz * edge, x0, x1, y0, y1, z0, z1);
    });
}

// Three stages over the request stream: cell entries are prefetched kAhead1 requests
// ahead, payloads kAhead2 ahead (once their entry has arrived), and values computed last.
template <class T>
void gather(const VolumeImpl& vol, const uint32_t* xyz, size_t n, double* out) {
    if (vol.lazy) {
        for (size_t i = 0; i < n; ++i) out[i] = double(voxel_typed<T>(vol, xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2], 0));
        return;
    }
    constexpr size_t kAhead1 = 16, kAhead2 = 8;
    auto entry_of = [&](size_t i) -> const CellEntry& {
        const uint32_t x = xyz[3 * i], y = xyz[3 * i + 1], z = xyz[3 * i + 2];
        return vol.cells[vol.grid.cell_id(x >> 2, y >> 2, z >> 2)];
    };
    for (size_t i = 0; i < n; ++i) {
        if (i + kAhead1 < n) __builtin_prefetch(&entry_of(i + kAhead1));
        if (i + kAhead2 < n) {
            const size_t j = i + kAhead2;
            const CellEntry& e = entry_of(j);
            if (e.offset != kNoDetails) {
                const uint64_t b = vol.grid.id(xyz[3 * j] >> 4, xyz[3 * j + 1] >> 4, xyz[3 * j + 2] >> 4);
                __builtin_prefetch(vol.blocks[b].payload + e.offset);
            }
        }
        out[i] = double(voxel_typed<T>(vol, xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2], 0));
    }
}

// Decodes every block and compares its min-max header with what it decodes to: a
// renderer skips blocks on these headers, so a wrong one silently drops data.
template <class T>
Status verify_block_headers(const VolumeImpl& vol) {
    std::atomic<uint64_t> first_bad{~uint64_t(0)};
    for_each_decoded_block<T>(vol, 0, [&](uint64_t b, const T* buf, const Dims& ext) {
        float mn, mx;
        block_range(buf, 0, ext.x, 0, ext.y, 0, ext.z, mn, mx);
        const bool all_nan = mn > mx;
        const bool ok = all_nan ? (std::isnan(vol.block_min[b]) && std::isnan(vol.block_max[b]))
                                : (vol.block_min[b] == mn && vol.block_max[b] == mx);
        if (!ok) {
            uint64_t cur = first_bad.load();
            while (b < cur && !first_bad.compare_exchange_weak(cur, b)) {
            }
        }
    });
    WVOL_CORRUPT_IF(first_bad.load() != ~uint64_t(0), "block ", first_bad.load(),
                    " min-max header does not match its voxels");
    return Status::Ok();
}

}  // namespace

const VolumeInfo& CompressedVolume::info() const {
    return impl_->info;
}

Dims CompressedVolume::dims_at_level(int level) const {
    auto f = [level](uint32_t n) { return uint32_t((uint64_t(n) + (1u << level) - 1) >> level); };
    const Dims& d = impl_->info.dims;
    return {f(d.x), f(d.y), f(d.z)};
}

Status CompressedVolume::decode(void* out, size_t out_bytes, int threads, int level) const {
    WVOL_ERROR_IF(level < 0 || level > 2, ErrorCode::kInvalidArgument, "level must be 0, 1 or 2");
    const Dims d = dims_at_level(level);
    return region(Box{0, 0, 0, d.x, d.y, d.z}, out, out_bytes, level, threads);
}

Status CompressedVolume::region(const Box& box, void* out, size_t out_bytes, int level, int threads) const {
    const VolumeImpl& v = *impl_;
    WVOL_ERROR_IF(level < 0 || level > 2, ErrorCode::kInvalidArgument, "level must be 0, 1 or 2");
    const Dims d = dims_at_level(level);
    WVOL_ERROR_IF(!(box.x0 < box.x1 && box.y0 < box.y1 && box.z0 < box.z1 && box.x1 <= d.x && box.y1 <= d.y &&
                    box.z1 <= d.z),
                  ErrorCode::kInvalidArgument, "region is empty or outside the volume (", d.x, "x", d.y, "x",
                  d.z, " at level ", level, ")");
    const uint64_t n = uint64_t(box.x1 - box.x0) * (box.y1 - box.y0) * (box.z1 - box.z0);
    WVOL_ERROR_IF(out_bytes != n * voxel_size(v.info.type), ErrorCode::kInvalidArgument,
                  "output buffer has the wrong size");
    by_type(v.info.type,
            [&](auto tag) { decode_box(v, box, level, static_cast<decltype(tag)*>(out), threads); });
    return read_error();
}

void CompressedVolume::cell(uint32_t cx, uint32_t cy, uint32_t cz, void* out, int level) const {
    by_type(impl_->info.type,
            [&](auto tag) { decode_cell_at(*impl_, cx, cy, cz, level, static_cast<decltype(tag)*>(out)); });
}

namespace {

template <class T>
void cells_float(const VolumeImpl& vol, uint32_t bx, uint32_t by, uint32_t bz, uint64_t cells, float* out) {
    with_block(vol, vol.grid.id(bx, by, bz), [&](const BlockData& bd) {
        // Each cell's decode starts with a load of its record's mask: asked for together,
        // those misses overlap.
        for (uint64_t m = cells; m; m &= m - 1) {
            const GridCoord q = cell_in_block(uint32_t(std::countr_zero(m)));
            const CellEntry& e = bd.cells[cell_index(q.x, q.y, q.z)];
            if (e.offset != kNoDetails) __builtin_prefetch(bd.payload + e.offset);
        }
        constexpr size_t edge = kBlockEdge;
        // Straight into the block's floats: no cell buffer in T between.
        with_arith(vol, bd.code, [&](const auto& ar, auto vtag) {
            for (uint64_t m = cells; m; m &= m - 1) {
                const GridCoord q = cell_in_block(uint32_t(std::countr_zero(m)));
                float* o = out + (4 * q.z * edge + 4 * q.y) * edge + 4 * q.x;
                decode_cell<0, T, decltype(vtag)>(ar, bd.cells[cell_index(q.x, q.y, q.z)], bd.payload, o,
                                                  edge, edge * edge);
            }
        });
    });
}

}  // namespace

void CompressedVolume::cells_as_float(uint32_t bx, uint32_t by, uint32_t bz, uint64_t cells,
                                      float* out) const {
    by_type(impl_->info.type, [&](auto tag) { cells_float<decltype(tag)>(*impl_, bx, by, bz, cells, out); });
}

void CompressedVolume::block(uint32_t bx, uint32_t by, uint32_t bz, void* out, int level) const {
    by_type(impl_->info.type, [&](auto tag) {
        decode_block(*impl_, impl_->grid.id(bx, by, bz), level, static_cast<decltype(tag)*>(out));
    });
}

double CompressedVolume::voxel(uint32_t x, uint32_t y, uint32_t z, int level) const {
    return by_type(impl_->info.type,
                   [&](auto tag) { return double(voxel_typed<decltype(tag)>(*impl_, x, y, z, level)); });
}

void CompressedVolume::voxels(const uint32_t* xyz, size_t n, double* out) const {
    by_type(impl_->info.type, [&](auto tag) { gather<decltype(tag)>(*impl_, xyz, n, out); });
}

float CompressedVolume::block_min(uint32_t bx, uint32_t by, uint32_t bz) const {
    return impl_->block_min[impl_->grid.id(bx, by, bz)];
}
float CompressedVolume::block_max(uint32_t bx, uint32_t by, uint32_t bz) const {
    return impl_->block_max[impl_->grid.id(bx, by, bz)];
}

// Without per-cell ranges (OpenOptions::cell_ranges), a cell's range is its block's.
float CompressedVolume::cell_min(uint32_t cx, uint32_t cy, uint32_t cz) const {
    return impl_->cell_min.empty() ? impl_->block_min[impl_->grid.id(cx >> 2, cy >> 2, cz >> 2)]
                                   : impl_->cell_min[impl_->grid.cell_id(cx, cy, cz)];
}
float CompressedVolume::cell_max(uint32_t cx, uint32_t cy, uint32_t cz) const {
    return impl_->cell_max.empty() ? impl_->block_max[impl_->grid.id(cx >> 2, cy >> 2, cz >> 2)]
                                   : impl_->cell_max[impl_->grid.cell_id(cx, cy, cz)];
}

Status CompressedVolume::verify_headers() const {
    const Status s = by_type(impl_->info.type, [&](auto tag) { return verify_block_headers<decltype(tag)>(*impl_); });
    const Status e = read_error();
    return e.ok() ? s : e;
}

Status CompressedVolume::read_error() const {
    return impl_->lazy ? impl_->lazy->first_error() : Status::Ok();
}

CacheStats CompressedVolume::cache_stats() const {
    return impl_->lazy ? impl_->lazy->stats() : CacheStats{};
}

Status validate(const uint8_t* data, size_t size, const OpenOptions& options) {
    auto v = CompressedVolume::from_bytes(data, size, options);
    if (!v.ok()) return v.status();
    return v->verify_headers();
}

}  // namespace wvol
