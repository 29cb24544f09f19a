// Reader, third stage: one block record into the random-access form (expand_record.h).
//
// A record is parsed in full (kind, averages, significance, values) before anything is
// written, then laid out as its block's payload at the narrowest width its values fit.
#include "expand_record.h"

#include <bit>
#include <cmath>

#include <cstring>

#include "block_gather.h"
#include "check.h"
#include "dispatch.h"
#include "kernels.h"
#include "layout.h"

namespace wvol::detail {
namespace {

// Largest stored coefficient magnitude accepted: far above what any encoder emits
// (2^36 for float32 lossless), low enough that no reconstruction can overflow int64.
constexpr int64_t kMaxValue = int64_t(1) << 40;
// Averages are int32 (lossless float needs all of it, INT32_MIN included).
constexpr int64_t kMinAverage = -int64_t(0x80000000);
constexpr int64_t kMaxAverage = int64_t(0x7FFFFFFF);

Status truncated_record() {
    return Status::Corrupt("block record is truncated or holds a non-canonical varint");
}

// A record as parsed, before it is laid out as a payload.
struct ParsedRecord {
    int64_t avg_q[kCellsPerBlock];
    uint64_t cell_mask = 0;
    uint64_t masks[kCellsPerBlock];  // per detail cell, in cell order
    int n_cells = 0;
    int64_t* values = nullptr;  // n_values of them, in payload order
    uint32_t n_values = 0;
    bool lifting = false;      // decodes with the lifting transform
    bool coded_values = true;  // false for a stored record: its values are derived
    // A lifting record of averages only in a lossy file (a constant block), laid out as
    // lossy cells whose averages are the exact values: access then takes the lossy path of
    // the blocks around it, without a branch that random access mispredicts (~20% of
    // voxel() on CT with constant air). The output is the same: to_voxel of an exact value.
    bool lossy_form = false;
};

// A lifting average as the voxel value it stands for.
float average_value(int64_t avg, VoxelType type) {
    return type == VoxelType::kF32 ? std::bit_cast<float>(ordered_to_float_bits(avg)) : float(avg);
}

// Whether every cell average of a lifting record comes out of the lossy path unchanged: a
// value exact in binary32 (integer types always, at most 16 bits; f32 when finite, since
// to_voxel would clamp an infinity) inside the output range (which exact blocks ignore;
// only a crafted file puts one outside).
bool averages_pass_lossy_path(const ParsedRecord& p, const RecordContext& ctx) {
    for (int c = 0; c < int(kCellsPerBlock); ++c) {
        const float v = average_value(p.avg_q[c], ctx.type);
        if (!std::isfinite(v) || v < ctx.clamp_min || v > ctx.clamp_max) return false;
    }
    return true;
}

// The kind byte (check 38): kind bit 7 marks a lifting record, in major-2 lossy files only.
Status read_kind(ByteReader& r, const RecordContext& ctx, uint8_t& kind, ParsedRecord& p, RecordBytes& acct) {
    kind = r.u8();
    p.lifting = ctx.file_lossless;
    if (!(kind & kLiftingRecordFlag)) return Status::Ok();
    WVOL_CORRUPT_IF(!ctx.major2 || ctx.file_lossless, "unknown block record kind ", kind);
    kind &= uint8_t(~kLiftingRecordFlag);
    WVOL_CORRUPT_IF(kind == uint8_t(RecordKind::kStored), "unknown block record kind ",
                    kind | kLiftingRecordFlag);
    p.lifting = true;
    ++acct.exact_blocks;
    return Status::Ok();
}

// A stored record's voxels as the coefficients a lifting record would hold: the encoder's
// own gather and transform, run on the block alone (its extent is the whole "volume").
template <class T>
void lift_stored(const uint8_t* p, const Dims& ext, int64_t* avg_q, int64_t* q) {
    thread_local std::vector<T> vox(kBlockVoxels);
    const uint64_t n = ext.count();
    for (uint64_t i = 0; i < n; ++i, p += sizeof(T)) {
        if constexpr (sizeof(T) == 1) {
            vox[i] = T(p[0]);
        } else if constexpr (sizeof(T) == 2) {
            vox[i] = T(get_u16(p));
        } else {
            vox[i] = get_f32(p);
        }
    }
    lift_block(vox.data(), ext, GridCoord{}, avg_q, q);
}

// Check 38a, then the stored voxels' lifting coefficients, nonzero ones as values.
Status derive_stored(const uint8_t* rec, size_t size, const RecordContext& ctx, ParsedRecord& p) {
    const uint64_t want = stored_record_bytes(ctx.extent, voxel_size(ctx.type));
    WVOL_CORRUPT_IF(size != want, "stored record has ", size, " bytes, not ", want);
    thread_local std::vector<int64_t> lifted(kBlockVoxels);
    int64_t* q = lifted.data();
    by_type(ctx.type, [&](auto t) { lift_stored<decltype(t)>(rec + 1, ctx.extent, p.avg_q, q); });
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        uint64_t m = 0;
        for (int i = 1; i < kCoefsPerCell; ++i)
            if (q[c * kCoefsPerCell + i]) {
                m |= uint64_t(1) << i;
                p.values[p.n_values++] = q[c * kCoefsPerCell + i];
            }
        if (m) {
            p.cell_mask |= uint64_t(1) << c;
            p.masks[p.n_cells++] = m;
        }
    }
    p.lifting = true;
    p.coded_values = false;
    return Status::Ok();
}

// Check 39: a constant record's one average.
Status read_constant(ByteReader& r, ParsedRecord& p) {
    const int64_t a = r.svarint();
    WVOL_CORRUPT_IF(a < kMinAverage || a > kMaxAverage, "block average out of range");
    for (auto& v : p.avg_q) v = a;
    return Status::Ok();
}

// Check 39: a general record's 64 averages, as deltas.
Status read_averages(ByteReader& r, ParsedRecord& p) {
    int64_t prev = 0;
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        const int64_t d = r.svarint();
        WVOL_CORRUPT_IF(d < kMinAverage - kMaxAverage || d > kMaxAverage - kMinAverage,
                        "block average out of range");
        prev += d;
        WVOL_CORRUPT_IF(prev < kMinAverage || prev > kMaxAverage, "block average out of range");
        p.avg_q[c] = prev;
    }
    return Status::Ok();
}

// Checks 40-41: the cell mask, then per detail cell its level-2 mask, group presence and
// group masks, gathered into one 64-bit coefficient mask.
Status read_significance(ByteReader& r, ParsedRecord& p) {
    p.cell_mask = r.u64();
    for (uint32_t c = 0; c < kCellsPerBlock && !r.bad; ++c) {
        if (!(p.cell_mask >> c & 1)) continue;
        const uint8_t l2 = r.u8(), presence = r.u8();
        WVOL_CORRUPT_IF(l2 & 0x80, "reserved significance bit set");
        uint64_t m = uint64_t(l2) << 1;
        for (int g = 0; g < 8; ++g) {
            if (!(presence >> g & 1)) continue;
            const uint8_t gm = r.u8();
            WVOL_CORRUPT_IF(gm == 0 || (gm & 0x80), "invalid group significance byte");
            m |= uint64_t(gm) << (8 + 7 * g);
        }
        WVOL_CORRUPT_IF(m == 0 && !r.bad, "cell listed without details");
        p.masks[p.n_cells++] = m;
    }
    return Status::Ok();
}

// Checks 42-43: the values (read, or derived for a stored record), then the end of the
// record. Gives the log2 of the byte width they all fit.
Status read_values(ByteReader& r, ParsedRecord& p, int& width_log2) {
    if (p.coded_values)
        for (int i = 0; i < p.n_cells; ++i) p.n_values += uint32_t(__builtin_popcountll(p.masks[i]));
    // One pass into the scratch array gives both the values and the width they need.
    uint64_t acc = 0;  // OR of magnitudes: enough to pick the width
    int64_t* vals = p.values;
    for (uint32_t i = 0; i < p.n_values; ++i) {
        const int64_t v = p.coded_values ? r.svarint() : vals[i];
        vals[i] = v;
        acc |= uint64_t(v < 0 ? -v : v);
        if (v == 0 || v < -kMaxValue || v > kMaxValue) {
            if (r.bad) return truncated_record();
            return Status::Corrupt("stored coefficient is zero or out of range");
        }
    }
    if (r.bad) return truncated_record();
    WVOL_CORRUPT_IF(r.p != r.end, "block record has trailing bytes");
    // A magnitude below 2^(8w-1) fits the signed width; the OR has the same top bit.
    width_log2 = acc < 0x80 ? 0 : acc < 0x8000 ? 1 : acc < 0x80000000ull ? 2 : 3;
    return Status::Ok();
}

// The block's cell entries, and its payload appended to the chunk's arena.
void lay_out(const ParsedRecord& p, int wl, const RecordContext& ctx, BlockSlot slot, ChunkExpansion& chunk) {
    const size_t bytes = 8 * size_t(p.n_cells) + (size_t(p.n_values) << wl);
    const size_t arena_offset = chunk.arena.size();
    chunk.offsets.push_back(arena_offset);
    chunk.arena.resize(arena_offset + (bytes + 7) / 8, 0);
    uint8_t* base = reinterpret_cast<uint8_t*>(chunk.arena.data() + arena_offset);
    size_t at = 0;
    uint32_t vi = 0;
    int rank = 0;
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        CellEntry& e = slot.cells[c];
        if (p.lossy_form)
            e.avg_f = average_value(p.avg_q[c], ctx.type);
        else if (p.lifting)
            e.avg_i = int32_t(p.avg_q[c]);
        else
            e.avg_f = dequantize(p.avg_q[c], ctx.step_avg);
        if (!(p.cell_mask >> c & 1)) {
            e.offset = kNoDetails;
            continue;
        }
        e.offset = uint32_t(at);
        const uint64_t m = p.masks[rank++];
        std::memcpy(base + at, &m, 8);
        at += 8;
        const uint32_t n = uint32_t(__builtin_popcountll(m));
        auto narrow = [&](auto tag) {
            using V = decltype(tag);
            for (uint32_t i = 0; i < n; ++i) {
                const V x = V(p.values[vi + i]);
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
    slot.ref.cell_mask = p.cell_mask;
    slot.code = uint8_t(wl | (p.lifting && !p.lossy_form ? kLiftingBlock : 0));
}

}  // namespace

Status expand_record(const uint8_t* rec, size_t size, const RecordContext& ctx, BlockSlot slot,
                     ChunkExpansion& chunk) {
    thread_local std::vector<int64_t> scratch(kDetailsPerBlock);
    RecordBytes& acct = chunk.bytes;
    ByteReader r{rec, rec + size};
    ParsedRecord p;
    p.values = scratch.data();
    uint8_t kind = 0;
    WVOL_RETURN_IF_ERROR(read_kind(r, ctx, kind, p, acct));
    if (kind == uint8_t(RecordKind::kStored) && ctx.major2) {
        WVOL_RETURN_IF_ERROR(derive_stored(rec, size, ctx, p));
        r.p = r.end;
        acct.stored += size;
        ++acct.exact_blocks;
    } else if (kind == uint8_t(RecordKind::kConstant)) {
        WVOL_RETURN_IF_ERROR(read_constant(r, p));
        acct.averages += size_t(r.p - rec);
    } else if (kind == uint8_t(RecordKind::kGeneral)) {
        WVOL_RETURN_IF_ERROR(read_averages(r, p));
        acct.averages += size_t(r.p - rec);  // with the kind byte
        const uint8_t* mask_start = r.p;
        WVOL_RETURN_IF_ERROR(read_significance(r, p));
        if (!r.bad) acct.significance += size_t(r.p - mask_start);
    } else {
        return Status::Corrupt(message("unknown block record kind ", kind));
    }
    if (r.bad) return truncated_record();

    const uint8_t* values_start = r.p;
    int wl = 0;
    WVOL_RETURN_IF_ERROR(read_values(r, p, wl));
    if (p.coded_values) {
        acct.values += size_t(r.p - values_start);
        chunk.values += p.n_values;  // kept_details counts only coded values
    }
    p.lossy_form = p.lifting && !ctx.file_lossless && p.cell_mask == 0 && averages_pass_lossy_path(p, ctx);
    lay_out(p, wl, ctx, slot, chunk);
    return Status::Ok();
}

}  // namespace wvol::detail
