// Reader: validates a .wvol file completely, undoes the zstd layer once, and expands the
// compact block records into the random-access form (volume_impl.h).
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>
#include <zstd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <new>

#include "kernels.h"
#include "layout.h"
#include "parallel.h"
#include "volume_impl.h"
#include "wvol/wvol.h"

namespace wvol {
namespace {

using namespace detail;

Status corrupt(std::string what) { return {ErrorCode::kCorrupt, std::move(what)}; }

// Largest stored coefficient magnitude accepted: far above what any encoder emits
// (2^36 for float32 lossless), low enough that no reconstruction can overflow int64.
constexpr int64_t kMaxValue = int64_t(1) << 40;
// Averages are int32 (lossless float needs all of it, INT32_MIN included).
constexpr int64_t kMinAverage = -int64_t(0x80000000);
constexpr int64_t kMaxAverage = int64_t(0x7FFFFFFF);
// An upper bound on one record's size: kind, 64 averages, mask, significance, values.
constexpr uint64_t kMaxRecordBytes = 1 + 64 * 10 + 8 + 64 * 10 + 4032 * 10;

// Parses one compact record into `arena` (appended, 8-byte units) and fills `ref`
// (with data = nullptr; the caller sets pointers once the arena stops growing).
Status expand_record(const uint8_t* rec, size_t size, bool lossless, float step_avg,
                     std::vector<uint64_t>& arena, BlockRef& ref, size_t& arena_offset,
                     uint64_t& values_out) {
    ByteReader r{rec, rec + size};
    int64_t avg_q[kCellsPerBlock];
    uint64_t cell_mask = 0;
    uint64_t masks[kCellsPerBlock];
    int n_cells = 0;
    uint8_t kind = r.u8();
    if (kind == uint8_t(RecordKind::kConstant)) {
        int64_t a = r.svarint();
        if (a < kMinAverage || a > kMaxAverage) return corrupt("block average out of range");
        for (auto& v : avg_q) v = a;
    } else if (kind == uint8_t(RecordKind::kGeneral)) {
        int64_t prev = 0;
        for (int c = 0; c < kCellsPerBlock; ++c) {
            int64_t d = r.svarint();
            if (d < kMinAverage - kMaxAverage || d > kMaxAverage - kMinAverage) return corrupt("block average out of range");
            prev += d;
            if (prev < kMinAverage || prev > kMaxAverage) return corrupt("block average out of range");
            avg_q[c] = prev;
        }
        cell_mask = r.u64();
        for (int c = 0; c < kCellsPerBlock && !r.bad; ++c) {
            if (!(cell_mask >> c & 1)) continue;
            uint8_t l2 = r.u8(), presence = r.u8();
            if (l2 & 0x80) return corrupt("reserved significance bit set");
            uint64_t m = uint64_t(l2) << 1;
            for (int g = 0; g < 8; ++g) {
                if (!(presence >> g & 1)) continue;
                uint8_t gm = r.u8();
                if (gm == 0 || (gm & 0x80)) return corrupt("invalid group significance byte");
                m |= uint64_t(gm) << (8 + 7 * g);
            }
            if (m == 0 && !r.bad) return corrupt("cell listed without details");
            masks[n_cells++] = m;
        }
    } else {
        return corrupt("unknown block record kind " + std::to_string(kind));
    }
    if (r.bad) return {ErrorCode::kCorrupt, "block record is truncated or holds a non-canonical varint"};

    uint32_t n_values = 0;
    for (int i = 0; i < n_cells; ++i) n_values += uint32_t(__builtin_popcountll(masks[i]));
    // One pass into a scratch array gives both the values and the width they need.
    thread_local std::vector<int64_t> scratch(kCellsPerBlock * (kCoefsPerCell - 1));
    int64_t* vals = scratch.data();
    uint64_t acc = 0;  // OR of magnitudes: enough to pick the width
    for (uint32_t i = 0; i < n_values; ++i) {
        int64_t v = r.svarint();
        vals[i] = v;
        acc |= uint64_t(v < 0 ? -v : v);
        if (v == 0 || v < -kMaxValue || v > kMaxValue) {
            if (r.bad) return {ErrorCode::kCorrupt, "block record is truncated or holds a non-canonical varint"};
            return corrupt("stored coefficient is zero or out of range");
        }
    }
    if (r.bad) return {ErrorCode::kCorrupt, "block record is truncated or holds a non-canonical varint"};
    if (r.p != r.end) return corrupt("block record has trailing bytes");
    // A magnitude below 2^(8w-1) fits the signed width; the OR has the same top bit.
    int wl = acc < 0x80 ? 0 : acc < 0x8000 ? 1 : acc < 0x80000000ull ? 2 : 3;

    size_t bytes = 256 + 8 * size_t(n_cells) + ((2 * size_t(n_cells) + 7) & ~size_t(7)) +
                   (((size_t(n_values) << wl) + 7) & ~size_t(7));
    arena_offset = arena.size();
    arena.resize(arena.size() + bytes / 8, 0);
    uint8_t* base = reinterpret_cast<uint8_t*>(arena.data() + arena_offset);
    for (int c = 0; c < kCellsPerBlock; ++c) {
        if (lossless) {
            int32_t a = int32_t(avg_q[c]);
            std::memcpy(base + 4 * c, &a, 4);
        } else {
            float a = dequantize(avg_q[c], step_avg);
            std::memcpy(base + 4 * c, &a, 4);
        }
    }
    uint8_t* mp = base + 256;
    uint8_t* sp = mp + 8 * size_t(n_cells);
    uint8_t* vp = sp + ((2 * size_t(n_cells) + 7) & ~size_t(7));
    uint32_t start = 0;
    for (int i = 0; i < n_cells; ++i) {
        std::memcpy(mp + 8 * i, &masks[i], 8);
        uint16_t st = uint16_t(start);
        std::memcpy(sp + 2 * i, &st, 2);
        start += uint32_t(__builtin_popcountll(masks[i]));
    }
    auto narrow = [&](auto tag) {
        using V = decltype(tag);
        for (uint32_t i = 0; i < n_values; ++i) {
            V x = V(vals[i]);
            std::memcpy(vp + sizeof(V) * i, &x, sizeof(V));
        }
    };
    switch (wl) {
        case 0: narrow(int8_t{}); break;
        case 1: narrow(int16_t{}); break;
        case 2: narrow(int32_t{}); break;
        default: narrow(int64_t{}); break;
    }
    ref.cell_mask = cell_mask;
    ref.n_cells = uint8_t(n_cells);
    ref.n_values = n_values;
    ref.value_log2 = uint8_t(wl);
    values_out += n_values;
    return Status::Ok();
}

bool reserved_zero(const uint8_t* p, size_t n) {
    for (size_t i = 0; i < n; ++i)
        if (p[i]) return false;
    return true;
}

Result<std::shared_ptr<VolumeImpl>> parse(const uint8_t* data, size_t size, const OpenOptions& opt) {
    if (size < 8 || std::memcmp(data, kMagic, 8) != 0) {
        if (size < 8 && (size == 0 || std::memcmp(data, kMagic, size) == 0))
            return Status(ErrorCode::kTruncated, "file is truncated (" + std::to_string(size) + " bytes)");
        return Status(ErrorCode::kBadMagic, "not a .wvol file (bad magic number)");
    }
    if (size < kHeaderBytes + kChecksumBytes)
        return Status(ErrorCode::kTruncated, "file is truncated inside the header (" + std::to_string(size) + " bytes)");
    const uint8_t* h = data;
    uint16_t major = get_u16(h + hdr::kMajor), minor = get_u16(h + hdr::kMinor);
    if (major != kMajorVersion)
        return Status(ErrorCode::kUnsupportedVersion,
                      "format version " + std::to_string(major) + "." + std::to_string(minor) +
                          " is not supported (this build reads major version " +
                          std::to_string(kMajorVersion) + ")");
    // Fields reserved in 1.0 must be zero; a later minor version may give them meaning.
    bool check_reserved = minor <= kMinorVersion;
    // A later minor version may append header fields; the index follows header_size.
    uint64_t header_size = get_u32(h + hdr::kHeaderSize);
    if (header_size != kHeaderBytes && (check_reserved || header_size < kHeaderBytes || header_size % 8))
        return corrupt("header size " + std::to_string(header_size) + " is invalid");
    if (header_size > size) return Status(ErrorCode::kTruncated, "file is truncated inside the header");

    auto impl = std::make_shared<VolumeImpl>();
    VolumeInfo& info = impl->info;
    info.version_major = major;
    info.version_minor = minor;
    info.dims = {get_u32(h + hdr::kDimX), get_u32(h + hdr::kDimY), get_u32(h + hdr::kDimZ)};
    if (!info.dims.x || !info.dims.y || !info.dims.z) return corrupt("a dimension is zero");
    // x*y < 2^64; comparing against limit / z avoids the overflowing third product.
    uint64_t xy = uint64_t(info.dims.x) * info.dims.y;
    if (xy > opt.max_voxels / info.dims.z)
        return Status(ErrorCode::kTooLarge, "dimensions " + std::to_string(info.dims.x) + "x" +
                                                std::to_string(info.dims.y) + "x" + std::to_string(info.dims.z) +
                                                " exceed the limit of " + std::to_string(opt.max_voxels) + " voxels");
    uint8_t type = h[hdr::kVoxelType];
    if (type < 1 || type > 4) return corrupt("unknown voxel type code " + std::to_string(type));
    info.type = VoxelType(type);
    uint8_t transform = h[hdr::kTransform];
    if (transform != uint8_t(Transform::kHaarAverage) && transform != uint8_t(Transform::kHaarLifting))
        return corrupt("unknown transform code " + std::to_string(transform));
    impl->transform = Transform(transform);
    info.lossless = impl->transform == Transform::kHaarLifting;
    if (h[hdr::kBlockLog2Off] != kBlockLog2) return corrupt("block size must be 16");
    if (check_reserved && (h[hdr::kReserved31] || get_u32(h + hdr::kFlags) ||
                           !reserved_zero(h + hdr::kReservedTail, 20)))
        return corrupt("reserved header bits are not zero");
    for (int i = 0; i < 3; ++i) {
        info.spacing[i] = get_f64(h + hdr::kSpacing + 8 * i);
        if (!(info.spacing[i] > 0) || !std::isfinite(info.spacing[i])) return corrupt("spacing is not finite and positive");
    }
    impl->step_avg = get_f32(h + hdr::kStepAverage);
    impl->step_l2 = get_f32(h + hdr::kStepLevel2);
    impl->step_l1 = get_f32(h + hdr::kStepLevel1);
    for (float s : {impl->step_avg, impl->step_l2, impl->step_l1})
        if (!(s > 0) || !std::isfinite(s)) return corrupt("quantization step is not finite and positive");
    info.keep_percent = get_f32(h + hdr::kKeepPercent);
    if (!(info.keep_percent >= 0 && info.keep_percent <= 100)) return corrupt("keep percentage out of range");
    info.kept_details = get_u64(h + hdr::kKeptDetails);
    uint32_t bpc = get_u32(h + hdr::kBlocksPerChunk);
    uint32_t nchunks = get_u32(h + hdr::kChunkCount);
    uint64_t payload_bytes = get_u64(h + hdr::kPayloadBytes);
    uint64_t file_bytes = get_u64(h + hdr::kFileBytes);

    impl->nbx = blocks_along(info.dims.x);
    impl->nby = blocks_along(info.dims.y);
    impl->nbz = blocks_along(info.dims.z);
    info.block_grid = {impl->nbx, impl->nby, impl->nbz};
    const uint64_t nblocks = uint64_t(impl->nbx) * impl->nby * impl->nbz;
    info.blocks = nblocks;
    info.detail_slots = nblocks * kCellsPerBlock * (kCoefsPerCell - 1);
    if (info.kept_details > info.detail_slots) return corrupt("more kept details than coefficients");
    if (bpc == 0 || bpc > kMaxBlocksPerChunk)
        return corrupt("blocks per chunk must be in 1.." + std::to_string(kMaxBlocksPerChunk));
    if (uint64_t(nchunks) != (nblocks + bpc - 1) / bpc) return corrupt("chunk count does not match the block count");

    const uint64_t table_end = header_size + nblocks * kIndexEntryBytes + uint64_t(nchunks) * kChunkEntryBytes;
    if (file_bytes != size) {
        if (size < file_bytes)
            return Status(ErrorCode::kTruncated, "file is truncated: " + std::to_string(size) + " of " +
                                                     std::to_string(file_bytes) + " bytes");
        return corrupt("file has " + std::to_string(size - file_bytes) + " trailing bytes");
    }
    if (size < table_end + kChecksumBytes)
        return Status(ErrorCode::kTruncated, "file is truncated inside the block index");
    if (XXH64(data, table_end, 0) != get_u64(data + table_end))
        return Status(ErrorCode::kChecksumMismatch, "header or index checksum mismatch");
    if (payload_bytes > nblocks * kMaxRecordBytes) return corrupt("payload size is implausible");

    const uint8_t* idx = data + header_size;
    const uint8_t* ct = idx + nblocks * kIndexEntryBytes;
    struct ChunkEntry {
        uint64_t offset;
        uint32_t stored, raw;
        uint64_t hash;
        uint8_t codec;
    };
    std::vector<ChunkEntry> chunks(nchunks);
    uint64_t at = table_end + kChecksumBytes, raw_total = 0;
    for (uint32_t ci = 0; ci < nchunks; ++ci) {
        const uint8_t* e = ct + uint64_t(ci) * kChunkEntryBytes;
        ChunkEntry& c = chunks[ci];
        c = {get_u64(e), get_u32(e + 8), get_u32(e + 12), get_u64(e + 16), e[24]};
        if (c.offset != at) return corrupt("chunk " + std::to_string(ci) + " is not where the table says");
        if (c.stored > size - at) return Status(ErrorCode::kTruncated, "chunk " + std::to_string(ci) + " runs past the end of the file");
        uint64_t blocks_here = std::min<uint64_t>(bpc, nblocks - uint64_t(ci) * bpc);
        if (c.raw > blocks_here * kMaxRecordBytes) return corrupt("chunk " + std::to_string(ci) + " claims an implausible size");
        if (c.codec != uint8_t(ChunkCodec::kStored) && c.codec != uint8_t(ChunkCodec::kZstd))
            return corrupt("chunk " + std::to_string(ci) + " has unknown codec " + std::to_string(c.codec));
        if (c.codec == uint8_t(ChunkCodec::kStored) && c.stored != c.raw)
            return corrupt("stored chunk " + std::to_string(ci) + " sizes differ");
        if (check_reserved && !reserved_zero(e + 25, 7)) return corrupt("reserved chunk-table bytes are not zero");
        at += c.stored;
        raw_total += c.raw;
    }
    if (at != size) return corrupt("chunks do not end at the end of the file");
    if (raw_total != payload_bytes) return corrupt("chunk sizes do not add up to the payload size");

    // Block index: records are contiguous, in block order, inside each chunk.
    impl->blocks.resize(nblocks);
    impl->block_min.resize(nblocks);
    impl->block_max.resize(nblocks);
    std::vector<uint32_t> rec_off(nblocks), rec_size(nblocks);
    const bool is_float = info.type == VoxelType::kF32;
    double type_lo = 0, type_hi = 0;
    switch (info.type) {
        case VoxelType::kU8: type_lo = 0; type_hi = 255; break;
        case VoxelType::kI16: type_lo = -32768; type_hi = 32767; break;
        case VoxelType::kU16: type_lo = 0; type_hi = 65535; break;
        case VoxelType::kF32: break;
    }
    for (uint64_t b = 0; b < nblocks; ++b) {
        const uint8_t* e = idx + b * kIndexEntryBytes;
        rec_off[b] = get_u32(e);
        rec_size[b] = get_u32(e + 4);
        float mn = get_f32(e + 8), mx = get_f32(e + 12);
        uint64_t ci = b / bpc;
        uint32_t expect = (b % bpc == 0) ? 0 : rec_off[b - 1] + rec_size[b - 1];
        if (rec_off[b] != expect || rec_size[b] == 0 || uint64_t(rec_off[b]) + rec_size[b] > chunks[ci].raw)
            return corrupt("block " + std::to_string(b) + " record lies outside its chunk");
        bool last_in_chunk = (b + 1) % bpc == 0 || b + 1 == nblocks;
        if (last_in_chunk && rec_off[b] + rec_size[b] != chunks[ci].raw)
            return corrupt("chunk " + std::to_string(ci) + " has bytes outside any block record");
        bool ok = is_float ? ((mn <= mx) || (std::isnan(mn) && std::isnan(mx)))
                           : (mn <= mx && mn >= type_lo && mx <= type_hi && mn == std::floor(mn) && mx == std::floor(mx));
        if (!ok) return corrupt("block " + std::to_string(b) + " has an invalid min-max header");
        impl->block_min[b] = mn;
        impl->block_max[b] = mx;
    }

    // Undo zstd once, then expand records. Chunks are independent: do them in parallel.
    impl->arenas.resize(nchunks);
    std::vector<std::vector<size_t>> offsets(nchunks);
    std::vector<uint64_t> values_per_chunk(nchunks, 0);
    // One status per chunk, so the error reported is the first chunk's whatever the timing.
    std::vector<Status> chunk_status(nchunks);
    int workers = resolve_threads(opt.threads);
    std::vector<ZSTD_DCtx*> dctx(workers, nullptr);
    parallel_for(nchunks, workers, 1, [&](uint64_t ci, int w) {
        auto fail = [&](Status s) { chunk_status[ci] = std::move(s); };
        try {
            const ChunkEntry& c = chunks[ci];
            const uint8_t* stored = data + c.offset;
            if (XXH64(stored, c.stored, 0) != c.hash)
                return fail({ErrorCode::kChecksumMismatch, "chunk " + std::to_string(ci) + " checksum mismatch"});
            std::vector<uint8_t> raw;
            const uint8_t* payload = stored;
            if (c.codec == uint8_t(ChunkCodec::kZstd)) {
                unsigned long long fcs = ZSTD_getFrameContentSize(stored, c.stored);
                if (fcs != c.raw || ZSTD_findFrameCompressedSize(stored, c.stored) != c.stored)
                    return fail(corrupt("chunk " + std::to_string(ci) + " is not one zstd frame of the declared size"));
                raw.resize(c.raw);
                if (!dctx[w]) dctx[w] = ZSTD_createDCtx();
                if (!dctx[w]) return fail({ErrorCode::kOutOfMemory, "cannot create a zstd context"});
                size_t n = ZSTD_decompressDCtx(dctx[w], raw.data(), raw.size(), stored, c.stored);
                if (ZSTD_isError(n) || n != c.raw)
                    return fail(corrupt("chunk " + std::to_string(ci) + " does not decompress"));
                payload = raw.data();
            }
            uint64_t b0 = ci * bpc, b1 = std::min(nblocks, b0 + bpc);
            auto& arena = impl->arenas[ci];
            auto& offs = offsets[ci];
            offs.resize(b1 - b0);
            for (uint64_t b = b0; b < b1; ++b) {
                Status s = expand_record(payload + rec_off[b], rec_size[b], info.lossless, impl->step_avg,
                                         arena, impl->blocks[b], offs[b - b0], values_per_chunk[ci]);
                if (!s.ok()) return fail({s.code(), "block " + std::to_string(b) + ": " + s.message()});
            }
        } catch (const std::bad_alloc&) {
            fail({ErrorCode::kOutOfMemory, "out of memory while expanding chunk " + std::to_string(ci)});
        }
    });
    for (auto* d : dctx) ZSTD_freeDCtx(d);
    for (Status& st : chunk_status)
        if (!st.ok()) return st;

    uint64_t values = 0, memory = 0;
    for (uint32_t ci = 0; ci < nchunks; ++ci) {
        values += values_per_chunk[ci];
        memory += impl->arenas[ci].size() * 8;
        uint64_t b0 = uint64_t(ci) * bpc;
        for (size_t i = 0; i < offsets[ci].size(); ++i)
            impl->blocks[b0 + i].data = reinterpret_cast<const uint8_t*>(impl->arenas[ci].data() + offsets[ci][i]);
    }
    if (values != info.kept_details) return corrupt("stored details do not match the header's count");
    for (uint64_t b = 0; b < nblocks; ++b) {
        info.constant_blocks += impl->block_min[b] == impl->block_max[b];
        info.empty_blocks += impl->blocks[b].cell_mask == 0;
    }
    info.file_bytes = size;
    info.chunks = nchunks;
    info.original_bytes = info.dims.count() * voxel_size(info.type);
    info.memory_bytes = memory + nblocks * (sizeof(BlockRef) + 8);
    return impl;
}

// ---- decoding ----

// Voxel offsets inside a 16^3 block buffer for cell-local index i = x + 4y + 16z.
struct BlockTables {
    uint16_t voxel_off[64];
    uint16_t cell_off[64];
    constexpr BlockTables() : voxel_off{}, cell_off{} {
        for (int i = 0; i < 64; ++i) {
            voxel_off[i] = uint16_t((i & 3) + 16 * ((i >> 2) & 3) + 256 * (i >> 4));
            cell_off[i] = uint16_t(4 * (i & 3) + 64 * ((i >> 2) & 3) + 1024 * (i >> 4));
        }
    }
};
constexpr BlockTables kBlk{};

template <class T>
inline void fill_group(T* out, int g, T v) {
    for (int p = 0; p < 8; ++p) out[kBlk.voxel_off[kCell.voxel_of[g][p]]] = v;
}

template <class T, class V>
void decode_block_lossy(const VolumeImpl& vol, const BlockRef& r, T* out) {
    const float* avg = r.avg_f();
    const uint64_t* masks = r.coef_masks();
    const uint16_t* starts = r.value_starts();
    const V* values = reinterpret_cast<const V*>(r.values());
    const float s2 = vol.step_l2, s1 = vol.step_l1;
    int rank = 0;
    for (int c = 0; c < kCellsPerBlock; ++c) {
        T* cell = out + kBlk.cell_off[c];
        if (!(r.cell_mask >> c & 1)) {
            T v = to_voxel<T>(avg[c]);
            for (int i = 0; i < 64; ++i) cell[kBlk.voxel_off[i]] = v;
            continue;
        }
        uint64_t m = masks[rank];
        const V* q = values + starts[rank];
        ++rank;
        float l2[8];
        l2[0] = avg[c];
        for (int k = 1; k < 8; ++k) l2[k] = (m >> k & 1) ? dequantize(*q++, s2) : 0.0f;
        wht8(l2);
        for (int g = 0; g < 8; ++g) {
            unsigned gm = unsigned(m >> (8 + 7 * g)) & 0x7F;
            if (!gm) {
                fill_group(cell, g, to_voxel<T>(l2[g]));
                continue;
            }
            float t[8];
            t[0] = l2[g];
            for (int k = 1; k < 8; ++k) t[k] = (gm >> (k - 1) & 1) ? dequantize(*q++, s1) : 0.0f;
            wht8(t);
            for (int p = 0; p < 8; ++p) cell[kBlk.voxel_off[kCell.voxel_of[g][p]]] = to_voxel<T>(t[p]);
        }
    }
}

template <class T>
inline T lossless_voxel(int64_t v) {
    if constexpr (std::is_same_v<T, float>) {
        uint32_t bits = ordered_to_float_bits(v);
        float f;
        std::memcpy(&f, &bits, 4);
        return f;
    } else {
        // Clamped only for crafted files: an encoder's output is always in range.
        constexpr int64_t lo = std::numeric_limits<T>::min(), hi = std::numeric_limits<T>::max();
        return T(v < lo ? lo : (v > hi ? hi : v));
    }
}

template <class T, class V>
void decode_block_lossless(const BlockRef& r, T* out) {
    const int32_t* avg = r.avg_i();
    const uint64_t* masks = r.coef_masks();
    const uint16_t* starts = r.value_starts();
    const V* values = reinterpret_cast<const V*>(r.values());
    int rank = 0;
    for (int c = 0; c < kCellsPerBlock; ++c) {
        T* cell = out + kBlk.cell_off[c];
        if (!(r.cell_mask >> c & 1)) {
            T v = lossless_voxel<T>(avg[c]);
            for (int i = 0; i < 64; ++i) cell[kBlk.voxel_off[i]] = v;
            continue;
        }
        uint64_t m = masks[rank];
        const V* q = values + starts[rank];
        ++rank;
        int64_t l2[8];
        l2[0] = avg[c];
        for (int k = 1; k < 8; ++k) l2[k] = (m >> k & 1) ? int64_t(*q++) : 0;
        lift_inverse8(l2);
        for (int g = 0; g < 8; ++g) {
            unsigned gm = unsigned(m >> (8 + 7 * g)) & 0x7F;
            if (!gm) {
                fill_group(cell, g, lossless_voxel<T>(l2[g]));
                continue;
            }
            int64_t t[8];
            t[0] = l2[g];
            for (int k = 1; k < 8; ++k) t[k] = (gm >> (k - 1) & 1) ? int64_t(*q++) : 0;
            lift_inverse8(t);
            for (int p = 0; p < 8; ++p) cell[kBlk.voxel_off[kCell.voxel_of[g][p]]] = lossless_voxel<T>(t[p]);
        }
    }
}

template <class T>
void decode_block(const VolumeImpl& vol, const BlockRef& r, T* out) {
    bool lossless = vol.transform == Transform::kHaarLifting;
    switch (r.value_log2) {
        case 0: lossless ? decode_block_lossless<T, int8_t>(r, out) : decode_block_lossy<T, int8_t>(vol, r, out); break;
        case 1: lossless ? decode_block_lossless<T, int16_t>(r, out) : decode_block_lossy<T, int16_t>(vol, r, out); break;
        case 2: lossless ? decode_block_lossless<T, int32_t>(r, out) : decode_block_lossy<T, int32_t>(vol, r, out); break;
        default: lossless ? decode_block_lossless<T, int64_t>(r, out) : decode_block_lossy<T, int64_t>(vol, r, out); break;
    }
}

template <class T>
void decode_all(const VolumeImpl& vol, T* out, int threads) {
    const Dims d = vol.info.dims;
    parallel_for(vol.blocks.size(), threads, 8, [&](uint64_t b, int) {
        alignas(64) T buf[kBlockVoxels];
        decode_block(vol, vol.blocks[b], buf);
        uint32_t x0 = uint32_t(b % vol.nbx) * kBlock, y0 = uint32_t((b / vol.nbx) % vol.nby) * kBlock,
                 z0 = uint32_t(b / (uint64_t(vol.nbx) * vol.nby)) * kBlock;
        uint32_t nx = std::min<uint32_t>(kBlock, d.x - x0), ny = std::min<uint32_t>(kBlock, d.y - y0),
                 nz = std::min<uint32_t>(kBlock, d.z - z0);
        for (uint32_t z = 0; z < nz; ++z)
            for (uint32_t y = 0; y < ny; ++y)
                std::memcpy(out + (uint64_t(z0 + z) * d.y + (y0 + y)) * d.x + x0, buf + 256 * z + 16 * y,
                            nx * sizeof(T));
    });
}

template <class T>
double voxel_typed(const VolumeImpl& vol, uint32_t x, uint32_t y, uint32_t z) {
    const BlockRef& r = vol.blocks[vol.block_id(x >> 4, y >> 4, z >> 4)];
    int c = int((x >> 2) & 3) | int((y >> 2) & 3) << 2 | int((z >> 2) & 3) << 4;
    int i = int(x & 3) | int(y & 3) << 2 | int(z & 3) << 4;
    int g = kCell.group_of[i], p = kCell.pos_of[i];
    bool lossless = vol.transform == Transform::kHaarLifting;
    if (!(r.cell_mask >> c & 1))
        return lossless ? double(lossless_voxel<T>(r.avg_i()[c])) : double(to_voxel<T>(r.avg_f()[c]));
    int rank = __builtin_popcountll(r.cell_mask & ((uint64_t(1) << c) - 1));
    uint64_t m = r.coef_masks()[rank];
    uint32_t vi = r.value_starts()[rank];
    unsigned gm = unsigned(m >> (8 + 7 * g)) & 0x7F;
    uint32_t gvi = vi + uint32_t(__builtin_popcountll(m & ((uint64_t(1) << (8 + 7 * g)) - 1)));
    if (lossless) {
        int64_t l2[8], t[8];
        l2[0] = r.avg_i()[c];
        for (int k = 1; k < 8; ++k) l2[k] = (m >> k & 1) ? r.value(vi++) : 0;
        t[0] = lift_inverse8_at(l2, g);
        for (int k = 1; k < 8; ++k) t[k] = (gm >> (k - 1) & 1) ? r.value(gvi++) : 0;
        return double(lossless_voxel<T>(lift_inverse8_at(t, p)));
    }
    float l2[8], t[8];
    l2[0] = r.avg_f()[c];
    for (int k = 1; k < 8; ++k) l2[k] = (m >> k & 1) ? dequantize(r.value(vi++), vol.step_l2) : 0.0f;
    t[0] = wht8_at(l2, g);
    if (!gm) return double(to_voxel<T>(t[0]));
    for (int k = 1; k < 8; ++k) t[k] = (gm >> (k - 1) & 1) ? dequantize(r.value(gvi++), vol.step_l1) : 0.0f;
    return double(to_voxel<T>(wht8_at(t, p)));
}

Result<std::vector<uint8_t>> read_whole_file(const std::string& path, uint64_t max_bytes) {
    int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return Status(ErrorCode::kIo, std::string("cannot open: ") + std::strerror(errno));
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        ::close(fd);
        return Status(ErrorCode::kIo, "not a regular file");
    }
    if (uint64_t(st.st_size) > max_bytes) {
        ::close(fd);
        return Status(ErrorCode::kTooLarge, "file is larger than the limit");
    }
    std::vector<uint8_t> buf;
    try {
        buf.resize(size_t(st.st_size));
    } catch (const std::bad_alloc&) {
        ::close(fd);
        return Status(ErrorCode::kOutOfMemory, "cannot allocate memory for the file");
    }
    size_t got = 0;
    while (got < buf.size()) {
        ssize_t n = ::read(fd, buf.data() + got, buf.size() - got);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) {
            int e = errno;
            ::close(fd);
            return Status(ErrorCode::kIo, std::string("read failed: ") + std::strerror(e));
        }
        if (n == 0) break;
        got += size_t(n);
    }
    ::close(fd);
    buf.resize(got);
    return buf;
}

}  // namespace

CompressedVolume::CompressedVolume(std::shared_ptr<const detail::VolumeImpl> impl) : impl_(std::move(impl)) {}

Result<CompressedVolume> CompressedVolume::from_bytes(const uint8_t* data, size_t size, const OpenOptions& options) {
    try {
        auto impl = parse(data, size, options);
        if (!impl.ok()) return impl.status();
        return CompressedVolume(std::move(impl).value());
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "out of memory while opening");
    }
}

Result<CompressedVolume> CompressedVolume::open(const std::string& path, const OpenOptions& options) {
    auto bytes = read_whole_file(path, options.max_file_bytes);
    if (!bytes.ok()) return bytes.status();
    return from_bytes(bytes->data(), bytes->size(), options);
}

const VolumeInfo& CompressedVolume::info() const { return impl_->info; }

Status CompressedVolume::decode(void* out, size_t out_bytes, int threads) const {
    const VolumeImpl& v = *impl_;
    if (out_bytes != v.info.original_bytes)
        return {ErrorCode::kInvalidArgument, "output buffer has the wrong size"};
    switch (v.info.type) {
        case VoxelType::kU8: decode_all(v, static_cast<uint8_t*>(out), threads); break;
        case VoxelType::kI16: decode_all(v, static_cast<int16_t*>(out), threads); break;
        case VoxelType::kU16: decode_all(v, static_cast<uint16_t*>(out), threads); break;
        case VoxelType::kF32: decode_all(v, static_cast<float*>(out), threads); break;
    }
    return Status::Ok();
}

double CompressedVolume::voxel(uint32_t x, uint32_t y, uint32_t z) const {
    const VolumeImpl& v = *impl_;
    switch (v.info.type) {
        case VoxelType::kU8: return voxel_typed<uint8_t>(v, x, y, z);
        case VoxelType::kI16: return voxel_typed<int16_t>(v, x, y, z);
        case VoxelType::kU16: return voxel_typed<uint16_t>(v, x, y, z);
        case VoxelType::kF32: return voxel_typed<float>(v, x, y, z);
    }
    return 0;
}

float CompressedVolume::block_min(uint32_t bx, uint32_t by, uint32_t bz) const {
    return impl_->block_min[impl_->block_id(bx, by, bz)];
}
float CompressedVolume::block_max(uint32_t bx, uint32_t by, uint32_t bz) const {
    return impl_->block_max[impl_->block_id(bx, by, bz)];
}

namespace {

// Decodes every block and compares its min-max header with what it decodes to: a
// renderer skips blocks on these headers, so a wrong one silently drops data.
template <class T>
Status verify_headers(const VolumeImpl& vol) {
    const Dims d = vol.info.dims;
    std::atomic<uint64_t> first_bad{~uint64_t(0)};
    parallel_for(vol.blocks.size(), 0, 8, [&](uint64_t b, int) {
        alignas(64) T buf[kBlockVoxels];
        decode_block(vol, vol.blocks[b], buf);
        uint32_t x0 = uint32_t(b % vol.nbx) * kBlock, y0 = uint32_t((b / vol.nbx) % vol.nby) * kBlock,
                 z0 = uint32_t(b / (uint64_t(vol.nbx) * vol.nby)) * kBlock;
        uint32_t nx = std::min<uint32_t>(kBlock, d.x - x0), ny = std::min<uint32_t>(kBlock, d.y - y0),
                 nz = std::min<uint32_t>(kBlock, d.z - z0);
        float mn = INFINITY, mx = -INFINITY;
        for (uint32_t z = 0; z < nz; ++z)
            for (uint32_t y = 0; y < ny; ++y)
                for (uint32_t x = 0; x < nx; ++x) {
                    float f = float(buf[256 * z + 16 * y + x]);
                    if (f < mn) mn = f;
                    if (f > mx) mx = f;
                }
        bool all_nan = mn > mx;
        bool ok = all_nan ? (std::isnan(vol.block_min[b]) && std::isnan(vol.block_max[b]))
                          : (vol.block_min[b] == mn && vol.block_max[b] == mx);
        if (!ok) {
            uint64_t cur = first_bad.load();
            while (b < cur && !first_bad.compare_exchange_weak(cur, b)) {}
        }
    });
    if (first_bad.load() != ~uint64_t(0))
        return corrupt("block " + std::to_string(first_bad.load()) + " min-max header does not match its voxels");
    return Status::Ok();
}

}  // namespace

Status validate(const uint8_t* data, size_t size, const OpenOptions& options) {
    auto v = CompressedVolume::from_bytes(data, size, options);
    if (!v.ok()) return v.status();
    return v->verify_headers();
}

Status CompressedVolume::verify_headers() const {
    switch (impl_->info.type) {
        case VoxelType::kU8: return wvol::verify_headers<uint8_t>(*impl_);
        case VoxelType::kI16: return wvol::verify_headers<int16_t>(*impl_);
        case VoxelType::kU16: return wvol::verify_headers<uint16_t>(*impl_);
        case VoxelType::kF32: return wvol::verify_headers<float>(*impl_);
    }
    return Status::Ok();
}

}  // namespace wvol
