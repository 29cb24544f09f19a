// Reader: validates a .wvol file completely, undoes the zstd layer once, and expands the
// compact block records into the random-access form (volume_impl.h).
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>
#define ZSTD_STATIC_LINKING_ONLY  // ZSTD_getFrameHeader, for the frame's window size
#include <zstd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <new>

#include "kernels.h"
#include "layout.h"
#include "parallel.h"
#include "block_gather.h"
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

// Where a file's record bytes go (before zstd), for VolumeInfo.
struct RecordBytes {
    uint64_t averages = 0, significance = 0, values = 0, stored = 0;
    uint64_t exact_blocks = 0;  // stored records, and lifting records of a lossy file
};

// What a record's parser needs to know about its file and block.
struct RecordContext {
    bool file_lossless = false;
    bool major2 = false;       // stored and lifting-flagged records are allowed
    VoxelType type = VoxelType::kI16;
    BlockExtent extent{};      // in-volume part of the block
};

// A stored record's voxels as the coefficients a lifting record would hold: the encoder's
// own gather and transform, run on the block alone (its extent is the whole "volume").
template <class T>
void lift_stored(const uint8_t* p, const BlockExtent& ext, int64_t* avg_q, int64_t* q) {
    thread_local std::vector<T> vox(kBlockVoxels);
    const uint64_t n = ext.voxels();
    for (uint64_t i = 0; i < n; ++i, p += sizeof(T)) {
        if constexpr (sizeof(T) == 1) {
            vox[i] = T(p[0]);
        } else if constexpr (sizeof(T) == 2) {
            vox[i] = T(get_u16(p));
        } else {
            vox[i] = get_f32(p);
        }
    }
    lift_block(vox.data(), Grid(Dims{ext.nx, ext.ny, ext.nz}), 0, 0, 0, avg_q, q);
}

// Parses one compact record: fills the block's 64 cell entries, appends its payload to
// `arena` (8-byte units, at arena_offset) and fills `ref` except its payload pointer,
// which the caller sets once the arena stops growing. `block_code` gets the value width
// (bits 0-1) and kLiftingBlock when the block decodes with the lifting transform.
Status expand_record(const uint8_t* rec, size_t size, const RecordContext& ctx, float step_avg,
                     std::vector<uint64_t>& arena, CellEntry* cells, BlockRef& ref,
                     uint8_t& block_code, size_t& arena_offset, uint64_t& values_out, RecordBytes& acct) {
    ByteReader r{rec, rec + size};
    int64_t avg_q[kCellsPerBlock];
    uint64_t cell_mask = 0;
    uint64_t masks[kCellsPerBlock];
    int n_cells = 0;
    uint8_t kind = r.u8();
    bool lifting = ctx.file_lossless;
    if (kind & kLiftingRecordFlag) {
        if (!ctx.major2 || ctx.file_lossless) return corrupt("unknown block record kind " + std::to_string(kind));
        kind &= uint8_t(~kLiftingRecordFlag);
        if (kind == uint8_t(RecordKind::kStored)) return corrupt("unknown block record kind " + std::to_string(kind | kLiftingRecordFlag));
        lifting = true;
        ++acct.exact_blocks;
    }
    thread_local std::vector<int64_t> scratch(kCellsPerBlock * (kCoefsPerCell - 1));
    thread_local std::vector<int64_t> lifted(kBlockVoxels);
    int64_t* vals = scratch.data();
    uint32_t n_values = 0;
    bool parsed_values = true;
    if (kind == uint8_t(RecordKind::kStored) && ctx.major2) {
        const uint64_t want = 1 + ctx.extent.voxels() * voxel_size(ctx.type);
        if (size != want)
            return corrupt("stored record has " + std::to_string(size) + " bytes, not " + std::to_string(want));
        int64_t* q = lifted.data();
        switch (ctx.type) {
            case VoxelType::kU8: lift_stored<uint8_t>(rec + 1, ctx.extent, avg_q, q); break;
            case VoxelType::kI16: lift_stored<int16_t>(rec + 1, ctx.extent, avg_q, q); break;
            case VoxelType::kU16: lift_stored<uint16_t>(rec + 1, ctx.extent, avg_q, q); break;
            case VoxelType::kF32: lift_stored<float>(rec + 1, ctx.extent, avg_q, q); break;
        }
        for (int c = 0; c < kCellsPerBlock; ++c) {
            uint64_t m = 0;
            for (int i = 1; i < kCoefsPerCell; ++i)
                if (q[c * kCoefsPerCell + i]) {
                    m |= uint64_t(1) << i;
                    vals[n_values++] = q[c * kCoefsPerCell + i];
                }
            if (m) {
                cell_mask |= uint64_t(1) << c;
                masks[n_cells++] = m;
            }
        }
        lifting = true;
        parsed_values = false;
        r.p = r.end;
        acct.stored += size;
        ++acct.exact_blocks;
    } else if (kind == uint8_t(RecordKind::kConstant)) {
        int64_t a = r.svarint();
        if (a < kMinAverage || a > kMaxAverage) return corrupt("block average out of range");
        for (auto& v : avg_q) v = a;
        acct.averages += size_t(r.p - rec);
    } else if (kind == uint8_t(RecordKind::kGeneral)) {
        int64_t prev = 0;
        for (int c = 0; c < kCellsPerBlock; ++c) {
            int64_t d = r.svarint();
            if (d < kMinAverage - kMaxAverage || d > kMaxAverage - kMinAverage) return corrupt("block average out of range");
            prev += d;
            if (prev < kMinAverage || prev > kMaxAverage) return corrupt("block average out of range");
            avg_q[c] = prev;
        }
        acct.averages += size_t(r.p - rec);  // with the kind byte
        const uint8_t* mask_start = r.p;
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
        if (!r.bad) acct.significance += size_t(r.p - mask_start);
    } else {
        return corrupt("unknown block record kind " + std::to_string(kind));
    }
    if (r.bad) return {ErrorCode::kCorrupt, "block record is truncated or holds a non-canonical varint"};

    if (parsed_values)
        for (int i = 0; i < n_cells; ++i) n_values += uint32_t(__builtin_popcountll(masks[i]));
    // One pass into a scratch array gives both the values and the width they need.
    uint64_t acc = 0;  // OR of magnitudes: enough to pick the width
    const uint8_t* values_start = r.p;
    for (uint32_t i = 0; i < n_values; ++i) {
        int64_t v = parsed_values ? r.svarint() : vals[i];
        vals[i] = v;
        acc |= uint64_t(v < 0 ? -v : v);
        if (v == 0 || v < -kMaxValue || v > kMaxValue) {
            if (r.bad) return {ErrorCode::kCorrupt, "block record is truncated or holds a non-canonical varint"};
            return corrupt("stored coefficient is zero or out of range");
        }
    }
    if (r.bad) return {ErrorCode::kCorrupt, "block record is truncated or holds a non-canonical varint"};
    if (r.p != r.end) return corrupt("block record has trailing bytes");
    if (parsed_values) acct.values += size_t(r.p - values_start);
    // A magnitude below 2^(8w-1) fits the signed width; the OR has the same top bit.
    int wl = acc < 0x80 ? 0 : acc < 0x8000 ? 1 : acc < 0x80000000ull ? 2 : 3;

    // Payload: per detail cell, its 64-bit mask then its values at the block's width.
    size_t bytes = 8 * size_t(n_cells) + (size_t(n_values) << wl);
    arena_offset = arena.size();
    arena.resize(arena.size() + (bytes + 7) / 8, 0);
    uint8_t* base = reinterpret_cast<uint8_t*>(arena.data() + arena_offset);
    size_t at = 0;
    uint32_t vi = 0;
    int rank = 0;
    for (int c = 0; c < kCellsPerBlock; ++c) {
        CellEntry& e = cells[c];
        if (lifting)
            e.avg_i = int32_t(avg_q[c]);
        else
            e.avg_f = dequantize(avg_q[c], step_avg);
        if (!(cell_mask >> c & 1)) {
            e.offset = kNoDetails;
            continue;
        }
        e.offset = uint32_t(at);
        uint64_t m = masks[rank++];
        std::memcpy(base + at, &m, 8);
        at += 8;
        uint32_t n = uint32_t(__builtin_popcountll(m));
        auto narrow = [&](auto tag) {
            using V = decltype(tag);
            for (uint32_t i = 0; i < n; ++i) {
                V x = V(vals[vi + i]);
                std::memcpy(base + at + sizeof(V) * i, &x, sizeof(V));
            }
        };
        switch (wl) {
            case 0: narrow(int8_t{}); break;
            case 1: narrow(int16_t{}); break;
            case 2: narrow(int32_t{}); break;
            default: narrow(int64_t{}); break;
        }
        at += size_t(n) << wl;
        vi += n;
    }
    ref.cell_mask = cell_mask;
    block_code = uint8_t(wl | (lifting ? kLiftingBlock : 0));
    if (parsed_values) values_out += n_values;  // kept_details counts only coded values
    return Status::Ok();
}

bool reserved_zero(const uint8_t* p, size_t n) {
    for (size_t i = 0; i < n; ++i)
        if (p[i]) return false;
    return true;
}

// The scene section (formats/wvol.md, "Scene"): scene_size is already checked against
// header_size and the file. Reserved words and padding are checked at minor 2 only.
Status parse_scene(const uint8_t* h, uint64_t scene_size, bool check_reserved, VolumeInfo& info) {
    const uint8_t* p = h + hdr::kScene;
    if (check_reserved && get_u32(h + hdr::kSceneReserved)) return corrupt("reserved scene bytes are not zero");
    if (scene_size < scene_content_bytes(1, 0)) return corrupt("scene size " + std::to_string(scene_size) + " is too small");
    const uint64_t n = get_u32(p);
    if (n < 1 || n > kMaxSceneIntervals)
        return corrupt("scene interval count " + std::to_string(n) + " is not in 1.." + std::to_string(kMaxSceneIntervals));
    if (scene_content_bytes(n, 0) > scene_size)
        return corrupt("scene interval count " + std::to_string(n) + " does not fit the scene size");
    if (check_reserved && get_u32(p + 4)) return corrupt("reserved scene bytes are not zero");
    std::vector<ValueInterval> visible(n);
    for (uint64_t i = 0; i < n; ++i) {
        visible[i] = {get_f64(p + 8 + 16 * i), get_f64(p + 16 + 16 * i)};
        if (!(visible[i].lo <= visible[i].hi))
            return corrupt("scene interval " + std::to_string(i) + " has NaN or lo > hi");
    }
    const uint8_t* t = p + 8 + 16 * n;
    const uint64_t text_bytes = get_u32(t);
    if (text_bytes > scene_size - scene_content_bytes(n, 0))
        return corrupt("scene text of " + std::to_string(text_bytes) + " bytes overruns the scene");
    const char* text = reinterpret_cast<const char*>(t + 4);
    if (std::memchr(text, 0, text_bytes)) return corrupt("scene text holds a NUL byte");
    const uint64_t used = scene_content_bytes(n, text_bytes);
    if (check_reserved && !reserved_zero(p + used, scene_size - used)) return corrupt("scene padding is not zero");
    info.scene_visible = std::move(visible);
    info.scene_description.assign(text, text_bytes);
    return Status::Ok();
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
    if (major < kOldestMajorVersion || major > kMajorVersion)
        return Status(ErrorCode::kUnsupportedVersion,
                      "format version " + std::to_string(major) + "." + std::to_string(minor) +
                          " is not supported (this build reads major versions " +
                          std::to_string(kOldestMajorVersion) + " to " + std::to_string(kMajorVersion) + ")");
    // Fields reserved at this reader's minor must be zero; a later minor may give them meaning.
    bool check_reserved = minor <= kMinorVersion;
    // Minor 1 appends the geometry, minor 2 the scene section; a later minor may append
    // more, and the index follows header_size.
    const uint64_t header_size = get_u32(h + hdr::kHeaderSize);
    if (minor <= 1) {
        const uint64_t known_size = minor == 0 ? kHeaderBytes : kHeaderBytesMinor1;
        if (header_size != known_size && (check_reserved || header_size < known_size || header_size % 8))
            return corrupt("header size " + std::to_string(header_size) + " is invalid");
    } else if (header_size < kHeaderBytesMinor2 || header_size % 8) {
        return corrupt("header size " + std::to_string(header_size) + " is invalid");
    }
    if (header_size > size) return Status(ErrorCode::kTruncated, "file is truncated inside the header");
    uint64_t scene_size = 0;
    if (minor >= 2) {
        scene_size = get_u32(h + hdr::kSceneSize);
        if (scene_size % 8 || scene_size > kMaxSceneBytes)
            return corrupt("scene size " + std::to_string(scene_size) + " is invalid");
        const uint64_t known_size = kHeaderBytesMinor2 + scene_size;
        if (minor == 2 ? header_size != known_size : header_size < known_size)
            return corrupt("scene size " + std::to_string(scene_size) + " does not match header size " +
                           std::to_string(header_size));
    }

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
    if (minor >= 1) {
        for (int i = 0; i < 3; ++i) {
            info.origin[i] = get_f64(h + hdr::kOrigin + 8 * i);
            if (!std::isfinite(info.origin[i])) return corrupt("origin is not finite");
        }
        for (int i = 0; i < 9; ++i) info.direction[i] = get_f64(h + hdr::kDirection + 8 * i);
        if (!valid_direction(info.direction)) return corrupt("direction is not finite and non-singular");
    }
    if (minor >= 2) {
        Status s = parse_scene(h, scene_size, minor == 2, info);
        if (!s.ok()) return s;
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
    impl->cells = HugeBuffer<CellEntry>(nblocks * kCellsPerBlock);
    impl->block_code.resize(nblocks);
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
    std::vector<std::vector<uint64_t>> arenas(nchunks);
    std::vector<std::vector<size_t>> offsets(nchunks);
    std::vector<uint64_t> values_per_chunk(nchunks, 0);
    std::vector<RecordBytes> bytes_per_chunk(nchunks);
    // One status per chunk, so the error reported is the first chunk's whatever the timing.
    std::vector<Status> chunk_status(nchunks);
    int workers = resolve_threads(opt.threads);
    // Every chunk checksum before any chunk is inflated: hashing is cheap next to zstd
    // and record expansion, so a damaged file is refused at once, naming its first bad chunk.
    {
        std::vector<uint8_t> damaged(nchunks, 0);
        parallel_for(nchunks, workers, 8, [&](uint64_t ci, int) {
            const ChunkEntry& c = chunks[ci];
            damaged[ci] = XXH64(data + c.offset, c.stored, 0) != c.hash;
        });
        for (uint32_t ci = 0; ci < nchunks; ++ci)
            if (damaged[ci])
                return Status(ErrorCode::kChecksumMismatch, "chunk " + std::to_string(ci) + " checksum mismatch");
    }
    std::vector<ZSTD_DCtx*> dctx(workers, nullptr);
    // Out of memory in a worker is only flagged there: under an address-space limit a new
    // thread may get no malloc arena at all, so building the message there would throw again.
    std::vector<uint8_t> out_of_memory(nchunks, 0);
    parallel_for(nchunks, workers, 1, [&](uint64_t ci, int w) {
        auto fail = [&](Status s) { chunk_status[ci] = std::move(s); };
        try {
            const ChunkEntry& c = chunks[ci];
            const uint8_t* stored = data + c.offset;
            std::vector<uint8_t> raw;
            const uint8_t* payload = stored;
            if (c.codec == uint8_t(ChunkCodec::kZstd)) {
                unsigned long long fcs = ZSTD_getFrameContentSize(stored, c.stored);
                ZSTD_frameHeader frame;
                if (fcs != c.raw || ZSTD_findFrameCompressedSize(stored, c.stored) != c.stored ||
                    ZSTD_getFrameHeader(&frame, stored, c.stored) != 0)
                    return fail(corrupt("chunk " + std::to_string(ci) + " is not one zstd frame of the declared size"));
                // The one-shot decoder does not apply the window limit that streaming decoders
                // keep, so the spec's limit is checked here.
                if (frame.windowSize > kMaxZstdWindow)
                    return fail(corrupt("chunk " + std::to_string(ci) + " declares a zstd window of " +
                                        std::to_string(frame.windowSize) + " bytes, above the limit of " +
                                        std::to_string(kMaxZstdWindow)));
                raw.resize(c.raw);
                if (!dctx[w]) dctx[w] = ZSTD_createDCtx();
                if (!dctx[w]) return fail({ErrorCode::kOutOfMemory, "cannot create a zstd context"});
                size_t n = ZSTD_decompressDCtx(dctx[w], raw.data(), raw.size(), stored, c.stored);
                if (ZSTD_isError(n) || n != c.raw)
                    return fail(corrupt("chunk " + std::to_string(ci) + " does not decompress"));
                payload = raw.data();
            }
            uint64_t b0 = ci * bpc, b1 = std::min(nblocks, b0 + bpc);
            auto& arena = arenas[ci];
            auto& offs = offsets[ci];
            offs.resize(b1 - b0);
            for (uint64_t b = b0; b < b1; ++b) {
                RecordContext rc{info.lossless, major >= 2, info.type,
                                 block_extent(info.dims, uint32_t(b % impl->nbx) * kBlock,
                                              uint32_t(b / impl->nbx % impl->nby) * kBlock,
                                              uint32_t(b / (uint64_t(impl->nbx) * impl->nby)) * kBlock)};
                Status s = expand_record(payload + rec_off[b], rec_size[b], rc, impl->step_avg, arena,
                                         impl->cells.data() + b * kCellsPerBlock, impl->blocks[b],
                                         impl->block_code[b], offs[b - b0], values_per_chunk[ci],
                                         bytes_per_chunk[ci]);
                if (!s.ok()) return fail({s.code(), "block " + std::to_string(b) + ": " + s.message()});
            }
            // Readers load 8 bytes at a time past a cell's last value: keep that in bounds.
            arena.resize(arena.size() + kArenaPadWords, 0);
        } catch (const std::bad_alloc&) {
            out_of_memory[ci] = 1;
        }
    });
    for (auto* d : dctx) ZSTD_freeDCtx(d);
    for (uint32_t ci = 0; ci < nchunks; ++ci) {
        if (out_of_memory[ci])
            return Status(ErrorCode::kOutOfMemory, "out of memory while expanding chunk " + std::to_string(ci));
        if (!chunk_status[ci].ok()) return chunk_status[ci];
    }

    // Gather the chunks' payloads into one huge-page buffer and point the blocks at it.
    uint64_t values = 0, words = 0;
    for (uint32_t ci = 0; ci < nchunks; ++ci) words += arenas[ci].size();
    impl->payloads = HugeBuffer<uint64_t>(words);
    uint64_t word = 0;
    for (uint32_t ci = 0; ci < nchunks; ++ci) {
        values += values_per_chunk[ci];
        const RecordBytes& acct = bytes_per_chunk[ci];
        info.record_bytes.averages += acct.averages;
        info.record_bytes.significance += acct.significance;
        info.record_bytes.values += acct.values;
        info.record_bytes.stored += acct.stored;
        info.exact_blocks += acct.exact_blocks;
        if (!arenas[ci].empty()) std::memcpy(impl->payloads.data() + word, arenas[ci].data(), arenas[ci].size() * 8);
        uint64_t b0 = uint64_t(ci) * bpc;
        for (size_t i = 0; i < offsets[ci].size(); ++i)
            impl->blocks[b0 + i].payload = reinterpret_cast<const uint8_t*>(impl->payloads.data() + word + offsets[ci][i]);
        word += arenas[ci].size();
        std::vector<uint64_t>().swap(arenas[ci]);
    }
    const uint64_t memory = words * 8;
    if (values != info.kept_details) return corrupt("stored details do not match the header's count");
    for (uint64_t b = 0; b < nblocks; ++b) {
        info.constant_blocks += impl->block_min[b] == impl->block_max[b];
        info.empty_blocks += impl->blocks[b].cell_mask == 0;
    }
    info.file_bytes = size;
    info.chunks = nchunks;
    info.original_bytes = info.dims.count() * voxel_size(info.type);
    info.memory_bytes = memory + nblocks * (sizeof(BlockRef) + 1 + 8 + kCellsPerBlock * sizeof(CellEntry));
    return impl;
}

// ---- decoding ----

// The two transforms differ only in arithmetic; the traversal of a cell is shared.
struct LossyArith {
    using A = float;
    float s2, s1;
    A average(const CellEntry& e) const { return e.avg_f; }
    A level2(int64_t q) const { return dequantize(q, s2); }
    A level1(int64_t q) const { return dequantize(q, s1); }
    static void inverse(A* v) { wht8(v); }
    static A inverse_at(const A* v, int p) { return wht8_at(v, p); }
    template <class T>
    static T out(A v) { return to_voxel<T>(v); }
};

struct LosslessArith {
    using A = int64_t;
    A average(const CellEntry& e) const { return e.avg_i; }
    A level2(int64_t q) const { return q; }
    A level1(int64_t q) const { return q; }
    static void inverse(A* v) { lift_inverse8(v); }
    static A inverse_at(const A* v, int p) { return lift_inverse8_at(v, p); }
    template <class T>
    static T out(A v) {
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
};

// Writes cell `e` at `level` into out with strides (1, sy, sz): 4^3 values at level 0,
// 2^3 (group averages) at level 1, 1 (the cell average) at level 2.
// The level is a template parameter so that loop bounds are constants the compiler can
// unroll and vectorize.
template <int level, class T, class V, class Ar>
inline void decode_cell(const Ar& ar, const CellEntry& e, const uint8_t* payload, T* out, size_t sy, size_t sz) {
    using A = typename Ar::A;
    const A avg = ar.average(e);
    if constexpr (level == 2) {
        out[0] = Ar::template out<T>(avg);
        return;
    }
    constexpr int n = level == 0 ? 4 : 2;
    if (e.offset == kNoDetails) {
        const T v = Ar::template out<T>(avg);
        for (int z = 0; z < n; ++z)
            for (int y = 0; y < n; ++y)
                for (int x = 0; x < n; ++x) out[x + sy * y + sz * z] = v;
        return;
    }
    const uint8_t* p = payload + e.offset;
    const uint64_t m = load_mask(p);
    const uint8_t* vals = p + 8;
    uint32_t vi = 0;
    A a[8];
    a[0] = avg;
    // Branch-free gathers (the arena's padding makes the speculative load safe).
    for (int k = 1; k < 8; ++k) {
        const uint32_t bit = uint32_t(m >> k) & 1;
        const A v = ar.level2(load_value<V>(vals, vi));
        a[k] = bit ? v : A(0);
        vi += bit;
    }
    Ar::inverse(a);  // a[g]: the level-1 averages
    if constexpr (level == 1) {
        for (int g = 0; g < 8; ++g) out[(g & 1) + sy * ((g >> 1) & 1) + sz * (g >> 2)] = Ar::template out<T>(a[g]);
        return;
    }
    for (int g = 0; g < 8; ++g) {
        T* o = out + 2 * (g & 1) + 2 * sy * ((g >> 1) & 1) + 2 * sz * (g >> 2);
        const unsigned gm = unsigned(m >> (8 + 7 * g)) & 0x7F;
        if (!gm) {
            const T v = Ar::template out<T>(a[g]);
            o[0] = o[1] = o[sy] = o[sy + 1] = o[sz] = o[sz + 1] = o[sz + sy] = o[sz + sy + 1] = v;
            continue;
        }
        A t[8];
        t[0] = a[g];
        for (int k = 1; k < 8; ++k) {
            const uint32_t bit = (gm >> (k - 1)) & 1;
            const A v = ar.level1(load_value<V>(vals, vi));
            t[k] = bit ? v : A(0);
            vi += bit;
        }
        Ar::inverse(t);
        o[0] = Ar::template out<T>(t[0]);
        o[1] = Ar::template out<T>(t[1]);
        o[sy] = Ar::template out<T>(t[2]);
        o[sy + 1] = Ar::template out<T>(t[3]);
        o[sz] = Ar::template out<T>(t[4]);
        o[sz + 1] = Ar::template out<T>(t[5]);
        o[sz + sy] = Ar::template out<T>(t[6]);
        o[sz + sy + 1] = Ar::template out<T>(t[7]);
    }
}

// One value at `level` from at most 15 coefficients. Branch-free where the data decides
// (which details exist, how wide the block's values are): on random access those
// branches would mispredict, and a mispredict costs more than the arithmetic.
template <class T, class Ar>
inline T voxel_in_cell(const Ar& ar, const CellEntry& e, const uint8_t* payload, int wl, int level, int g, int pos) {
    using A = typename Ar::A;
    const A avg = ar.average(e);
    if (level == 2 || e.offset == kNoDetails) return Ar::template out<T>(avg);
    const uint8_t* p = payload + e.offset;
    const uint64_t m = load_mask(p);
    const uint8_t* vals = p + 8;
    A a[8];
    a[0] = avg;
    uint32_t vi = 0;
    for (int k = 1; k < 8; ++k) {
        const uint32_t bit = uint32_t(m >> k) & 1;
        const A v = ar.level2(load_any(vals, vi, wl));
        a[k] = bit ? v : A(0);
        vi += bit;
    }
    const A ag = Ar::inverse_at(a, g);
    if (level == 1) return Ar::template out<T>(ag);
    const unsigned gm = unsigned(m >> (8 + 7 * g)) & 0x7F;
    uint32_t gi = uint32_t(__builtin_popcountll(m & ((uint64_t(1) << (8 + 7 * g)) - 1)));
    A t[8];
    t[0] = ag;
    for (int k = 1; k < 8; ++k) {
        const uint32_t bit = (gm >> (k - 1)) & 1;
        const A v = ar.level1(load_any(vals, gi, wl));
        t[k] = bit ? v : A(0);
        gi += bit;
    }
    return Ar::template out<T>(Ar::inverse_at(t, pos));
}

// Calls fn(arith, value-type tag) for the volume's transform and a block's value width.
template <class Fn>
inline auto with_arith(const VolumeImpl& vol, uint8_t code, Fn&& fn) {
    const int wl = code & kValueWidthMask;
    auto by_width = [&](const auto& ar) {
        switch (wl) {
            case 0: return fn(ar, int8_t{});
            case 1: return fn(ar, int16_t{});
            case 2: return fn(ar, int32_t{});
            default: return fn(ar, int64_t{});
        }
    };
    if (vol.lossless() || (code & kLiftingBlock)) return by_width(LosslessArith{});
    return by_width(LossyArith{vol.step_l2, vol.step_l1});
}

// Calls fn(std::integral_constant<int, level>) for a runtime level in 0..2.
template <class Fn>
inline void with_level(int level, Fn&& fn) {
    switch (level) {
        case 0: fn(std::integral_constant<int, 0>{}); break;
        case 1: fn(std::integral_constant<int, 1>{}); break;
        default: fn(std::integral_constant<int, 2>{}); break;
    }
}

// Exact blocks of a lossy file keep the lossy meaning of levels 1 and 2, the mean of the
// decoded voxels, rather than the lifting transform's nested floor means: `in` holds a
// cube of edge `n` voxels of which `inside` lie in the volume; out gets cubes of edge
// n >> level, each the mean of its 2^level-voxel sub-cube (NaN if one of them is NaN).
// Padding is read as the nearest in-volume voxel, the edge replication that gives coded
// blocks their averages: an exact block's padding decodes from details set to 0 instead.
template <class T>
void mean_down(const T* in, int n, const Dims& inside, int level, T* out) {
    const int f = 1 << level, m = n >> level;
    auto at = [](int i, uint32_t len) { return size_t(std::min(uint32_t(i), len - 1)); };
    for (int z = 0; z < m; ++z)
        for (int y = 0; y < m; ++y)
            for (int x = 0; x < m; ++x) {
                double sum = 0;
                for (int k = 0; k < f; ++k)
                    for (int j = 0; j < f; ++j)
                        for (int i = 0; i < f; ++i)
                            sum += double(in[(at(z * f + k, inside.z) * n + at(y * f + j, inside.y)) * n +
                                             at(x * f + i, inside.x)]);
                out[(size_t(z) * m + y) * m + x] = to_voxel<T>(float(sum / double(f * f * f)));
            }
}

// The in-volume part of cell (cx, cy, cz) (cell units), 1..4 voxels along each axis.
inline Dims cell_extent(const VolumeImpl& vol, uint32_t cx, uint32_t cy, uint32_t cz) {
    const Dims& d = vol.info.dims;
    return {std::min(4u, d.x - 4 * cx), std::min(4u, d.y - 4 * cy), std::min(4u, d.z - 4 * cz)};
}

inline bool exact_in_lossy(const VolumeImpl& vol, uint64_t b) {
    return !vol.lossless() && (vol.block_code[b] & kLiftingBlock);
}

// A whole block at `level` into out (edge 16 >> level, x fastest), padding included.
template <class T>
void decode_block(const VolumeImpl& vol, uint64_t b, int level, T* out) {
    if (level > 0 && exact_in_lossy(vol, b)) {
        alignas(64) T full[kBlockVoxels];
        decode_block(vol, b, 0, full);
        const uint32_t x0 = uint32_t(b % vol.nbx) * kBlock, y0 = uint32_t(b / vol.nbx % vol.nby) * kBlock,
                       z0 = uint32_t(b / (uint64_t(vol.nbx) * vol.nby)) * kBlock;
        const BlockExtent ext = block_extent(vol.info.dims, x0, y0, z0);
        mean_down(full, kBlock, Dims{ext.nx, ext.ny, ext.nz}, level, out);
        return;
    }
    const CellEntry* cells = vol.cells.data() + b * kCellsPerBlock;
    const uint8_t* payload = vol.blocks[b].payload;
    with_level(level, [&](auto lv) {
        constexpr int L = decltype(lv)::value;
        constexpr size_t edge = size_t(kBlock) >> L, cell_edge = size_t(4) >> L;
        constexpr size_t sy = edge, sz = edge * edge;
        with_arith(vol, vol.block_code[b], [&](const auto& ar, auto vtag) {
            using V = decltype(vtag);
            for (int c = 0; c < kCellsPerBlock; ++c) {
                T* o = out + cell_edge * ((c & 3) + sy * ((c >> 2) & 3) + sz * (c >> 4));
                decode_cell<L, T, V>(ar, cells[c], payload, o, sy, sz);
            }
        });
    });
}

template <class T>
void decode_cell_at(const VolumeImpl& vol, uint32_t cx, uint32_t cy, uint32_t cz, int level, T* out) {
    const uint64_t b = vol.block_id(cx >> 2, cy >> 2, cz >> 2);
    const int c = int(cx & 3) | int(cy & 3) << 2 | int(cz & 3) << 4;
    if (level > 0 && exact_in_lossy(vol, b)) {
        T full[64];
        decode_cell_at(vol, cx, cy, cz, 0, full);
        mean_down(full, 4, cell_extent(vol, cx, cy, cz), level, out);
        return;
    }
    with_level(level, [&](auto lv) {
        constexpr int L = decltype(lv)::value;
        constexpr size_t n = size_t(4) >> L;
        with_arith(vol, vol.block_code[b], [&](const auto& ar, auto vtag) {
            decode_cell<L, T, decltype(vtag)>(ar, vol.cells[b * kCellsPerBlock + c], vol.blocks[b].payload, out, n, n * n);
        });
    });
}

template <class T>
T voxel_typed(const VolumeImpl& vol, uint32_t x, uint32_t y, uint32_t z, int level) {
    // Back to voxel units of the cell: a level-l coordinate covers 2^l voxels.
    const int sh = 2 - level;  // log2 of a cell's edge at this level
    const uint32_t cx = x >> sh, cy = y >> sh, cz = z >> sh;
    const uint64_t b = vol.block_id(cx >> 2, cy >> 2, cz >> 2);
    const int c = int(cx & 3) | int(cy & 3) << 2 | int(cz & 3) << 4;
    int g = 0, pos = 0;
    if (level == 0) {
        const int i = int(x & 3) | int(y & 3) << 2 | int(z & 3) << 4;
        g = kCell.group_of[i];
        pos = kCell.pos_of[i];
    } else if (level == 1) {
        g = int(x & 1) | int(y & 1) << 1 | int(z & 1) << 2;
    }
    const CellEntry& e = vol.cells[b * kCellsPerBlock + c];
    const int code = vol.block_code[b];
    if (level > 0 && exact_in_lossy(vol, b)) {
        T cell[64], means[8];
        decode_cell_at(vol, cx, cy, cz, 0, cell);
        mean_down(cell, 4, cell_extent(vol, cx, cy, cz), level, means);
        return means[level == 1 ? g : 0];
    }
    const int wl = code & kValueWidthMask;
    if (vol.lossless() || (code & kLiftingBlock)) return voxel_in_cell<T>(LosslessArith{}, e, vol.blocks[b].payload, wl, level, g, pos);
    return voxel_in_cell<T>(LossyArith{vol.step_l2, vol.step_l1}, e, vol.blocks[b].payload, wl, level, g, pos);
}

Dims dims_at(const Dims& d, int level) {
    auto f = [level](uint32_t n) { return uint32_t((uint64_t(n) + (1u << level) - 1) >> level); };
    return {f(d.x), f(d.y), f(d.z)};
}

// Decodes `box` (level coordinates, half-open) into out, x fastest, by whole blocks.
template <class T>
void decode_box(const VolumeImpl& vol, const Box& box, int level, T* out, int threads) {
    const uint32_t edge = uint32_t(kBlock) >> level;
    const uint32_t bx0 = box.x0 / edge, bx1 = (box.x1 + edge - 1) / edge;
    const uint32_t by0 = box.y0 / edge, by1 = (box.y1 + edge - 1) / edge;
    const uint32_t bz0 = box.z0 / edge, bz1 = (box.z1 + edge - 1) / edge;
    const uint64_t nx = bx1 - bx0, ny = by1 - by0, nz = bz1 - bz0;
    const uint64_t ox = box.x1 - box.x0, oy = box.y1 - box.y0;
    parallel_for(nx * ny * nz, threads, 8, [&](uint64_t i, int) {
        alignas(64) T buf[kBlockVoxels];
        const uint32_t bx = bx0 + uint32_t(i % nx), by = by0 + uint32_t((i / nx) % ny), bz = bz0 + uint32_t(i / (nx * ny));
        decode_block(vol, vol.block_id(bx, by, bz), level, buf);
        const uint32_t x0 = std::max(box.x0, bx * edge), x1 = std::min(box.x1, (bx + 1) * edge);
        const uint32_t y0 = std::max(box.y0, by * edge), y1 = std::min(box.y1, (by + 1) * edge);
        const uint32_t z0 = std::max(box.z0, bz * edge), z1 = std::min(box.z1, (bz + 1) * edge);
        for (uint32_t z = z0; z < z1; ++z)
            for (uint32_t y = y0; y < y1; ++y)
                std::memcpy(out + ((z - box.z0) * oy + (y - box.y0)) * ox + (x0 - box.x0),
                            buf + (size_t(z - bz * edge) * edge + (y - by * edge)) * edge + (x0 - bx * edge),
                            (x1 - x0) * sizeof(T));
    });
}

// Decodes every block at level 0, in parallel, and calls fn(b, voxels, nx, ny, nz) with
// the extent of the block that lies inside the volume.
template <class T, class Fn>
void for_each_decoded_block(const VolumeImpl& vol, int threads, Fn&& fn) {
    const Dims d = vol.info.dims;
    parallel_for(vol.blocks.size(), threads, 8, [&](uint64_t b, int) {
        alignas(64) T buf[kBlockVoxels];
        decode_block(vol, b, 0, buf);
        const uint32_t x0 = uint32_t(b % vol.nbx) * kBlock, y0 = uint32_t((b / vol.nbx) % vol.nby) * kBlock,
                       z0 = uint32_t(b / (uint64_t(vol.nbx) * vol.nby)) * kBlock;
        fn(b, static_cast<const T*>(buf), std::min<uint32_t>(kBlock, d.x - x0), std::min<uint32_t>(kBlock, d.y - y0),
           std::min<uint32_t>(kBlock, d.z - z0));
    });
}

// Min and max of the in-volume voxels of [x0, x1) x [y0, y1) x [z0, z1) of a block
// buffer; NaN is left out (both stay infinite when every voxel is NaN).
template <class T>
void block_range(const T* buf, uint32_t x0, uint32_t x1, uint32_t y0, uint32_t y1, uint32_t z0, uint32_t z1,
                 float& mn, float& mx) {
    mn = INFINITY;
    mx = -INFINITY;
    for (uint32_t z = z0; z < z1; ++z)
        for (uint32_t y = y0; y < y1; ++y)
            for (uint32_t x = x0; x < x1; ++x) {
                const float f = float(buf[256 * z + 16 * y + x]);
                if (f < mn) mn = f;
                if (f > mx) mx = f;
            }
}

// Per-cell decoded min and max over in-volume voxels, from one decode.
template <class T>
void compute_cell_ranges(VolumeImpl& vol, int threads) {
    vol.cell_min.assign(vol.cells.size(), INFINITY);
    vol.cell_max.assign(vol.cells.size(), -INFINITY);
    for_each_decoded_block<T>(vol, threads, [&](uint64_t b, const T* buf, uint32_t nx, uint32_t ny, uint32_t nz) {
        for (int c = 0; c < kCellsPerBlock; ++c) {
            const uint32_t cx = 4 * (c & 3), cy = 4 * ((c >> 2) & 3), cz = 4 * (c >> 4);
            block_range(buf, cx, std::min(cx + 4, nx), cy, std::min(cy + 4, ny), cz, std::min(cz + 4, nz),
                        vol.cell_min[b * kCellsPerBlock + c], vol.cell_max[b * kCellsPerBlock + c]);
        }
    });
}

template <class Fn>
auto by_type(VoxelType t, Fn&& fn) {
    switch (t) {
        case VoxelType::kU8: return fn(uint8_t{});
        case VoxelType::kI16: return fn(int16_t{});
        case VoxelType::kU16: return fn(uint16_t{});
        case VoxelType::kF32: break;
    }
    return fn(float{});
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
        std::shared_ptr<VolumeImpl> v = std::move(impl).value();
        if (options.cell_ranges) {
            by_type(v->info.type, [&](auto tag) { compute_cell_ranges<decltype(tag)>(*v, options.threads); });
            v->info.memory_bytes += v->cells.size() * 2 * sizeof(float);
        }
        return CompressedVolume(std::move(v));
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

Dims CompressedVolume::dims_at_level(int level) const { return dims_at(impl_->info.dims, level); }

Status CompressedVolume::decode(void* out, size_t out_bytes, int threads, int level) const {
    if (level < 0 || level > 2) return {ErrorCode::kInvalidArgument, "level must be 0, 1 or 2"};
    const Dims d = dims_at_level(level);
    return region(Box{0, 0, 0, d.x, d.y, d.z}, out, out_bytes, level, threads);
}

Status CompressedVolume::region(const Box& box, void* out, size_t out_bytes, int level, int threads) const {
    const VolumeImpl& v = *impl_;
    if (level < 0 || level > 2) return {ErrorCode::kInvalidArgument, "level must be 0, 1 or 2"};
    const Dims d = dims_at_level(level);
    if (!(box.x0 < box.x1 && box.y0 < box.y1 && box.z0 < box.z1 && box.x1 <= d.x && box.y1 <= d.y && box.z1 <= d.z))
        return {ErrorCode::kInvalidArgument, "region is empty or outside the volume (" + std::to_string(d.x) + "x" +
                                                 std::to_string(d.y) + "x" + std::to_string(d.z) + " at level " +
                                                 std::to_string(level) + ")"};
    const uint64_t n = uint64_t(box.x1 - box.x0) * (box.y1 - box.y0) * (box.z1 - box.z0);
    if (out_bytes != n * voxel_size(v.info.type)) return {ErrorCode::kInvalidArgument, "output buffer has the wrong size"};
    by_type(v.info.type, [&](auto tag) {
        using T = decltype(tag);
        decode_box(v, box, level, static_cast<T*>(out), threads);
    });
    return Status::Ok();
}

void CompressedVolume::cell(uint32_t cx, uint32_t cy, uint32_t cz, void* out, int level) const {
    by_type(impl_->info.type, [&](auto tag) {
        using T = decltype(tag);
        decode_cell_at(*impl_, cx, cy, cz, level, static_cast<T*>(out));
    });
}

void CompressedVolume::block(uint32_t bx, uint32_t by, uint32_t bz, void* out, int level) const {
    by_type(impl_->info.type, [&](auto tag) {
        using T = decltype(tag);
        decode_block(*impl_, impl_->block_id(bx, by, bz), level, static_cast<T*>(out));
    });
}

double CompressedVolume::voxel(uint32_t x, uint32_t y, uint32_t z, int level) const {
    return by_type(impl_->info.type, [&](auto tag) {
        using T = decltype(tag);
        return double(voxel_typed<T>(*impl_, x, y, z, level));
    });
}

namespace {

// Three stages over the request stream: cell entries are prefetched kAhead1 requests
// ahead, payloads kAhead2 ahead (once their entry has arrived), and values computed last.
template <class T>
void gather(const VolumeImpl& vol, const uint32_t* xyz, size_t n, double* out) {
    constexpr size_t kAhead1 = 16, kAhead2 = 8;
    auto entry_of = [&](size_t i) -> const CellEntry& {
        const uint32_t x = xyz[3 * i], y = xyz[3 * i + 1], z = xyz[3 * i + 2];
        const uint64_t b = vol.block_id(x >> 4, y >> 4, z >> 4);
        const int c = int((x >> 2) & 3) | int((y >> 2) & 3) << 2 | int((z >> 2) & 3) << 4;
        return vol.cells[b * kCellsPerBlock + c];
    };
    for (size_t i = 0; i < n; ++i) {
        if (i + kAhead1 < n) __builtin_prefetch(&entry_of(i + kAhead1));
        if (i + kAhead2 < n) {
            const size_t j = i + kAhead2;
            const CellEntry& e = entry_of(j);
            if (e.offset != kNoDetails) {
                const uint64_t b = vol.block_id(xyz[3 * j] >> 4, xyz[3 * j + 1] >> 4, xyz[3 * j + 2] >> 4);
                __builtin_prefetch(vol.blocks[b].payload + e.offset);
            }
        }
        out[i] = double(voxel_typed<T>(vol, xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2], 0));
    }
}

}  // namespace

void CompressedVolume::voxels(const uint32_t* xyz, size_t n, double* out) const {
    by_type(impl_->info.type, [&](auto tag) { gather<decltype(tag)>(*impl_, xyz, n, out); });
}

float CompressedVolume::block_min(uint32_t bx, uint32_t by, uint32_t bz) const {
    return impl_->block_min[impl_->block_id(bx, by, bz)];
}
float CompressedVolume::block_max(uint32_t bx, uint32_t by, uint32_t bz) const {
    return impl_->block_max[impl_->block_id(bx, by, bz)];
}

static uint64_t cell_index(const VolumeImpl& v, uint32_t cx, uint32_t cy, uint32_t cz) {
    return v.block_id(cx >> 2, cy >> 2, cz >> 2) * kCellsPerBlock + ((cx & 3) | (cy & 3) << 2 | (cz & 3) << 4);
}

float CompressedVolume::cell_min(uint32_t cx, uint32_t cy, uint32_t cz) const {
    return impl_->cell_min.empty() ? impl_->block_min[impl_->block_id(cx >> 2, cy >> 2, cz >> 2)]
                                   : impl_->cell_min[cell_index(*impl_, cx, cy, cz)];
}
float CompressedVolume::cell_max(uint32_t cx, uint32_t cy, uint32_t cz) const {
    return impl_->cell_max.empty() ? impl_->block_max[impl_->block_id(cx >> 2, cy >> 2, cz >> 2)]
                                   : impl_->cell_max[cell_index(*impl_, cx, cy, cz)];
}

namespace {

// Decodes every block and compares its min-max header with what it decodes to: a
// renderer skips blocks on these headers, so a wrong one silently drops data.
template <class T>
Status verify_headers(const VolumeImpl& vol) {
    std::atomic<uint64_t> first_bad{~uint64_t(0)};
    for_each_decoded_block<T>(vol, 0, [&](uint64_t b, const T* buf, uint32_t nx, uint32_t ny, uint32_t nz) {
        float mn, mx;
        block_range(buf, 0, nx, 0, ny, 0, nz, mn, mx);
        const bool all_nan = mn > mx;
        const bool ok = all_nan ? (std::isnan(vol.block_min[b]) && std::isnan(vol.block_max[b]))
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
