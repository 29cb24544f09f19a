// The modelled entropy stage (record_model.h). One template, `code_record`, runs the model
// for both directions: with EncodeIo it codes the values it is given, with DecodeIo it
// fills them in, so encoder and decoder take the same contexts in the same order by
// construction. formats/wvol.md, "Modelled chunks", states the same model normatively.
#include "record_model.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <memory>

#include "kernels.h"
#include "layout.h"
#include "check.h"
#include "range_coder.h"
#include "record_syntax.h"

namespace wvol::detail {
namespace {

constexpr int kMaxPrefix = 48;   // Elias-gamma prefix: valid magnitudes need at most 40
constexpr int kPrefixCtx = 24;   // prefix positions with a model of their own
constexpr int64_t kMaxAverageMagnitude = int64_t(1) << 32;
constexpr uint64_t kMaxDetailMagnitude = uint64_t(1) << 40;

struct EncodeIo {
    static constexpr bool kDecoding = false;
    RangeEncoder rc;
    bool bad = false;  // never set: the encoder's values are valid
    int bit(BitModel& m, int b) {
        rc.encode(m, b);
        return b;
    }
    int direct(int b) {
        rc.encode_direct(b);
        return b;
    }
};

struct DecodeIo {
    static constexpr bool kDecoding = true;
    RangeDecoder rc;
    bool bad = false;  // a decoded value out of any valid range
    int bit(BitModel& m, int) { return rc.decode(m); }
    int direct(int) { return rc.decode_direct(); }
};

// Non-negative integers as Elias-gamma codes of u + 1: the bit length n as n ones and a
// zero (a model per position), the top two bits below the leading one modelled by n, the
// rest direct.
struct UintModel {
    BitModel prefix[kPrefixCtx];
    BitModel top[kPrefixCtx];
    BitModel second[kPrefixCtx][2];
};

template <class Io>
uint64_t code_uint(Io& io, UintModel& m, uint64_t u) {
    const uint64_t v = Io::kDecoding ? 0 : u + 1;
    const int want = Io::kDecoding ? 0 : 63 - __builtin_clzll(v);
    int n = 0;
    while (n < kMaxPrefix && io.bit(m.prefix[std::min(n, kPrefixCtx - 1)], n < want)) ++n;
    const int nc = std::min(n, kPrefixCtx - 1);
    uint64_t r = 1;
    int first = 0;
    for (int j = n - 1; j >= 0; --j) {
        const int b = int(v >> j & 1);
        int got;
        if (j == n - 1)
            got = first = io.bit(m.top[nc], b);
        else if (j == n - 2)
            got = io.bit(m.second[nc][first], b);
        else
            got = io.direct(b);
        r = r << 1 | uint64_t(got);
    }
    return r - 1;
}

// Bucket of a magnitude: 0, 1, 2, 3+.
inline int mag4(int64_t v) { return v == 0 ? 0 : v == 1 || v == -1 ? 1 : v == 2 || v == -2 ? 2 : 3; }
inline int sign3(int64_t v) { return v == 0 ? 0 : v > 0 ? 1 : 2; }
inline int count3(int n) { return n < 2 ? n : 2; }
inline int bit_length(uint64_t v) { return v ? 64 - __builtin_clzll(v) : 0; }
// Orientation of detail k (bits of k: x, y, z): along one axis, two, or three.
inline int k_class(int k) {
    static constexpr uint8_t kClass[8] = {0, 0, 0, 1, 0, 1, 1, 2};
    return kClass[k];
}

// The contexts of one family of records: lossy (the averaging Haar) or lifting, whose
// coefficients live on other scales.
struct FamilyModel {
    UintModel avg_residual[8];  // by the activity of the neighbouring averages
    BitModel avg_sign[8];
    BitModel cell_sig[8][3];    // by the L, U, F cells' flags, and the activity
    BitModel l2_sig[7][3][3];   // by k, the left cell's D2[k] (none, 0, set), count so far
    UintModel l2_mag[3][4];     // by k's class, the left cell's |D2[k]|
    BitModel l2_sign[7][3];     // by k, the left cell's D2[k] sign
    BitModel group_present[4][2][3];  // D2s set (0, 1, 2-3, 4+), previous group, left cell's group
    BitModel l1_sig[7][3][3][2][2];  // k, parent |D2[k]|, count in group, previous group, left cell
    UintModel l1_mag[3][4][2];  // k's class, parent |D2[k]|, two or more set earlier in the group
    BitModel l1_sign[7][3];     // by k, the parent's sign
    int64_t last_avg[kCellsPerBlock] = {};  // the previous record's averages of this family
};

struct ChunkModel {
    BitModel is_stored[6];      // by the previous record's kind (5 kinds, or none)
    BitModel is_lifting[6];
    BitModel is_general[6][2];
    BitModel stored_byte[4][256];  // by the byte's position mod 4, then its bits so far
    FamilyModel family[2];
};

// Index of a kind among 0, 1, 2, 0x80, 0x81; 5 for none.
inline int kind_slot(uint8_t kind) {
    switch (kind) {
        case 0: return 0;
        case 1: return 1;
        case 2: return 2;
        case 0x80: return 3;
        case 0x81: return 4;
        default: return 5;
    }
}

template <class Io>
uint8_t code_kind(Io& io, ChunkModel& m, int prev, uint8_t kind) {
    const int base = kind & 0x7F;
    if (io.bit(m.is_stored[prev], base == 2)) return uint8_t(RecordKind::kStored);
    const int lifting = io.bit(m.is_lifting[prev], (kind & kLiftingRecordFlag) != 0);
    const int general = io.bit(m.is_general[prev][lifting], base == 1);
    return uint8_t(general | (lifting ? kLiftingRecordFlag : 0));
}

template <class Io>
void code_stored(Io& io, ChunkModel& m, std::vector<uint8_t>& bytes, size_t n) {
    if (Io::kDecoding) bytes.assign(n, 0);
    for (size_t i = 0; i < n; ++i) {
        BitModel* tree = m.stored_byte[i & 3];
        int node = 1;
        for (int j = 7; j >= 0; --j) node = node << 1 | io.bit(tree[node], bytes[i] >> j & 1);
        bytes[i] = uint8_t(node);
    }
}

// A signed residual: its magnitude, then its sign when nonzero.
template <class Io>
int64_t code_signed(Io& io, UintModel& mag, BitModel& sign, int64_t v) {
    const uint64_t a = code_uint(io, mag, v < 0 ? uint64_t(0) - uint64_t(v) : uint64_t(v));
    if (Io::kDecoding && a > uint64_t(kMaxAverageMagnitude)) {
        io.bad = true;
        return 0;
    }
    if (a == 0) return 0;
    return io.bit(sign, v < 0) ? -int64_t(a) : int64_t(a);
}

inline int64_t median3(int64_t a, int64_t b, int64_t c) {
    return std::max(std::min(a, b), std::min(std::max(a, b), c));
}

// The prediction of cell c's average from the cells before it (L, U, F: one step back along
// x, y, z), and the activity bucket of those neighbours. Cell 0 takes the previous record's
// average of its cell (3, 0, 0), its neighbour when that record is the block to its left.
int64_t predict_average(const int64_t* avg, uint32_t c, const int64_t* last, int& activity) {
    const GridCoord k = cell_in_block(c);
    int64_t nb[3];
    int n = 0;
    if (k.x) nb[n++] = avg[c - 1];
    if (k.y) nb[n++] = avg[c - 4];
    if (k.z) nb[n++] = avg[c - 16];
    if (n == 0) {
        activity = 7;
        return last[3];
    }
    uint64_t spread = 0;
    for (int i = 1; i < n; ++i) spread += uint64_t(std::llabs(nb[i] - nb[0]));
    activity = std::min(7, bit_length(spread));
    if (n == 3) return median3(nb[0], nb[1], nb[2]);
    if (n == 2) return (nb[0] + nb[1]) >> 1;
    return nb[0];
}

template <class Io>
void code_averages(Io& io, FamilyModel& f, Record& r, int activity[kCellsPerBlock]) {
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        const int64_t pred = predict_average(r.avg, c, f.last_avg, activity[c]);
        const int64_t res = code_signed(io, f.avg_residual[activity[c]], f.avg_sign[activity[c]],
                                        Io::kDecoding ? 0 : r.avg[c] - pred);
        if (Io::kDecoding) {
            r.avg[c] = pred + res;
            if (r.avg[c] < -kMaxAverageMagnitude || r.avg[c] > kMaxAverageMagnitude) io.bad = true;
            if (io.bad) return;
        }
    }
}

// A detail's magnitude (>= 1) and sign.
template <class Io>
int64_t code_detail(Io& io, UintModel& mag, BitModel& sign, int64_t v) {
    const uint64_t a = code_uint(io, mag, Io::kDecoding ? 0 : uint64_t(v < 0 ? -v : v) - 1) + 1;
    if (Io::kDecoding && a > kMaxDetailMagnitude) {
        io.bad = true;
        return 0;
    }
    return io.bit(sign, v < 0) ? -int64_t(a) : int64_t(a);
}

// One detail cell's 63 coefficients and its mask; `left` is the cell before it along x when
// that one has details (else null), `left_mask` its mask. Level 1 goes group by group: a
// presence flag, then the seven flags of a present group, the last one implied when the
// six before it are clear.
template <class Io>
uint64_t code_cell(Io& io, FamilyModel& f, int64_t* cq, const int64_t* left, uint64_t left_mask) {
    uint64_t mask = 0;
    int set = 0;
    for (int k = 1; k < 8; ++k) {
        const int l = left ? 1 + (left[k] != 0) : 0;
        const int sig = io.bit(f.l2_sig[k - 1][l][count3(set)], cq[k] != 0);
        set += sig;
        if (sig) {
            cq[k] = code_detail(io, f.l2_mag[k_class(k)][left ? mag4(left[k]) : 0],
                                f.l2_sign[k - 1][left ? sign3(left[k]) : 0], cq[k]);
            mask |= uint64_t(1) << k;
        } else if (Io::kDecoding) {
            cq[k] = 0;
        }
    }
    const int parents = set < 2 ? set : set < 4 ? 2 : 3;
    int prev_present = 0;
    for (int g = 0; g < 8; ++g) {
        const int shift = 8 + 7 * g;
        const int lp = left ? 1 + ((left_mask >> shift & 0x7F) != 0) : 0;
        int present = 0;
        if (!Io::kDecoding)
            for (int k = 1; k < 8; ++k) present |= cq[coef_index_l1(g, k)] != 0;
        present = io.bit(f.group_present[parents][prev_present][lp], present);
        prev_present = present;
        if (!present) {
            if (Io::kDecoding)
                for (int k = 1; k < 8; ++k) cq[coef_index_l1(g, k)] = 0;
            continue;
        }
        int in_group = 0;
        for (int k = 1; k < 8; ++k) {
            const int i = coef_index_l1(g, k);
            const int parent = std::min(mag4(cq[k]), 2);
            const int prev = g > 0 && cq[coef_index_l1(g - 1, k)] != 0;
            const int lft = left && left[i] != 0;
            const int sig = k == 7 && in_group == 0
                                ? 1
                                : io.bit(f.l1_sig[k - 1][parent][count3(in_group)][prev][lft], cq[i] != 0);
            if (sig) {
                cq[i] = code_detail(io, f.l1_mag[k_class(k)][mag4(cq[k])][in_group >= 2],
                                    f.l1_sign[k - 1][sign3(cq[k])], cq[i]);
                mask |= uint64_t(1) << i;
            } else if (Io::kDecoding) {
                cq[i] = 0;
            }
            in_group += sig;
        }
        if (io.bad) return mask;
    }
    return mask;
}

template <class Io>
void code_general(Io& io, FamilyModel& f, Record& r) {
    int activity[kCellsPerBlock];
    code_averages(io, f, r, activity);
    if (io.bad) return;
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        const GridCoord k = cell_in_block(c);
        const int l = k.x && (r.cell_mask >> (c - 1) & 1);
        const int u = k.y && (r.cell_mask >> (c - 4) & 1);
        const int fr = k.z && (r.cell_mask >> (c - 16) & 1);
        const int act = activity[c] < 2 ? 0 : activity[c] < 4 ? 1 : 2;
        const uint64_t bit = uint64_t(io.bit(f.cell_sig[l | u << 1 | fr << 2][act], r.cell_mask >> c & 1));
        if (Io::kDecoding) r.cell_mask = (r.cell_mask & ~(uint64_t(1) << c)) | bit << c;
    }
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        if (!(r.cell_mask >> c & 1)) continue;
        const bool has_left = cell_in_block(c).x && (r.cell_mask >> (c - 1) & 1);
        r.coef_mask[c] = code_cell(io, f, r.q + c * kCoefsPerCell,
                                   has_left ? r.q + (c - 1) * kCoefsPerCell : nullptr,
                                   has_left ? r.coef_mask[c - 1] : 0);
        if (io.bad) return;
    }
}

// One record; `size` is its byte count (a stored record's voxels are size - 1 bytes) and
// `stored_size` the size a stored record of its block has: any other is refused before its
// bytes are decoded, so a record cannot claim a whole chunk's worth of decisions.
template <class Io>
void code_record(Io& io, ChunkModel& m, int& prev_kind, Record& r, size_t size, size_t stored_size) {
    r.kind = code_kind(io, m, prev_kind, r.kind);
    prev_kind = kind_slot(r.kind);
    if (r.base_kind() == uint8_t(RecordKind::kStored)) {
        if (size < 1 || size != stored_size) {
            io.bad = true;
            return;
        }
        code_stored(io, m, r.stored, size - 1);
        return;
    }
    FamilyModel& f = m.family[r.lifting()];
    if (r.base_kind() == uint8_t(RecordKind::kConstant)) {
        int activity = 7;
        const int64_t res = code_signed(io, f.avg_residual[activity], f.avg_sign[activity],
                                        Io::kDecoding ? 0 : r.avg[0] - f.last_avg[3]);
        if (Io::kDecoding) {
            const int64_t a = f.last_avg[3] + res;
            if (a < -kMaxAverageMagnitude || a > kMaxAverageMagnitude) io.bad = true;
            for (auto& v : r.avg) v = a;
            r.cell_mask = 0;
        }
    } else {
        if (Io::kDecoding) r.cell_mask = 0;
        code_general(io, f, r);
    }
    std::memcpy(f.last_avg, r.avg, sizeof r.avg);
}

// Whether the decoder's range limits admit r (always so for the reference encoder's
// records: averages are int32, details at most 2^40).
bool within_model_limits(const Record& r) {
    if (r.base_kind() == uint8_t(RecordKind::kStored)) return true;
    for (const int64_t a : r.avg)
        if (a < INT32_MIN || a > INT32_MAX) return false;
    for (uint64_t cells = r.cell_mask; cells; cells &= cells - 1) {
        const uint32_t c = uint32_t(__builtin_ctzll(cells));
        for (uint64_t m = r.coef_mask[c]; m; m &= m - 1) {
            const int64_t v = r.q[c * kCoefsPerCell + __builtin_ctzll(m)];
            if (v < -int64_t(kMaxDetailMagnitude) || v > int64_t(kMaxDetailMagnitude)) return false;
        }
    }
    return true;
}

}  // namespace

bool model_encode_chunk(const uint8_t* raw, const std::vector<uint32_t>& sizes, std::vector<uint8_t>& out) {
    auto model = std::make_unique<ChunkModel>();
    auto rec = std::make_unique<Record>();
    std::vector<uint8_t> check;
    EncodeIo io;
    int prev = 5;
    size_t at = 0;
    for (const uint32_t size : sizes) {
        if (!parse_record(raw + at, size, *rec) || !within_model_limits(*rec)) return false;
        check.clear();
        serialize_record(*rec, check);
        if (check.size() != size || std::memcmp(check.data(), raw + at, size) != 0) return false;
        code_record(io, *model, prev, *rec, size, size);
        at += size;
    }
    out = std::move(io.rc.finish());
    return true;
}

Status model_decode_chunk(const uint8_t* stored, size_t n, const std::vector<uint32_t>& sizes,
                          const std::vector<uint32_t>& stored_sizes, std::vector<uint8_t>& raw) {
    WVOL_CORRUPT_IF(n > 0 && stored[n - 1] == 0, "modelled chunk ends in a zero byte");
    auto model = std::make_unique<ChunkModel>();
    auto rec = std::make_unique<Record>();
    DecodeIo io{RangeDecoder(stored, n)};
    int prev = 5;
    raw.clear();
    for (size_t b = 0; b < sizes.size(); ++b) {
        code_record(io, *model, prev, *rec, sizes[b], stored_sizes[b]);
        WVOL_CORRUPT_IF(io.bad, "modelled chunk decodes a value out of range, or a stored record of the wrong size, at record ", b);
        const size_t before = raw.size();
        serialize_record(*rec, raw);
        WVOL_CORRUPT_IF(raw.size() - before != sizes[b], "modelled chunk's record ", b, " has ",
                              raw.size() - before, " bytes, the block index says ", sizes[b]);
    }
    WVOL_CORRUPT_IF(!io.rc.at_end(), "modelled chunk has bytes after its records");
    return Status::Ok();
}

}  // namespace wvol::detail
