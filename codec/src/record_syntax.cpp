// A block record's content to and from its bytes (record_syntax.h).
#include "record_syntax.h"

#include <cstring>

#include "kernels.h"

namespace wvol::detail {
namespace {

bool parse_general(ByteReader& rd, Record& r) {
    int64_t prev = 0;
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        prev = int64_t(uint64_t(prev) + uint64_t(rd.svarint()));  // wraps, as the writer's deltas do
        r.avg[c] = prev;
    }
    r.cell_mask = rd.u64();
    uint64_t* masks = r.coef_mask;
    for (uint32_t c = 0; c < kCellsPerBlock && !rd.bad; ++c) {
        if (!(r.cell_mask >> c & 1)) continue;
        const uint8_t l2 = rd.u8(), presence = rd.u8();
        if (l2 & 0x80) return false;
        uint64_t m = uint64_t(l2) << 1;
        for (int g = 0; g < 8; ++g) {
            if (!(presence >> g & 1)) continue;
            const uint8_t gm = rd.u8();
            if (gm == 0 || (gm & 0x80)) return false;
            m |= uint64_t(gm) << (8 + 7 * g);
        }
        if (m == 0) return false;
        masks[c] = m;
    }
    for (uint32_t c = 0; c < kCellsPerBlock && !rd.bad; ++c) {
        if (!(r.cell_mask >> c & 1)) continue;
        int64_t* cq = r.q + c * kCoefsPerCell;
        for (int i = 1; i < kCoefsPerCell; ++i) {
            cq[i] = masks[c] >> i & 1 ? rd.svarint() : 0;
            if ((masks[c] >> i & 1) && cq[i] == 0) return false;
        }
    }
    return !rd.bad;
}

}  // namespace

bool parse_record(const uint8_t* p, size_t n, Record& r) {
    ByteReader rd{p, p + n};
    r.kind = rd.u8();
    r.cell_mask = 0;
    r.stored.clear();
    switch (r.base_kind()) {
        case uint8_t(RecordKind::kConstant): {
            const int64_t a = rd.svarint();
            for (auto& v : r.avg) v = a;
            break;
        }
        case uint8_t(RecordKind::kGeneral):
            if (!parse_general(rd, r)) return false;
            break;
        case uint8_t(RecordKind::kStored):
            if (r.lifting() || n < 1) return false;
            r.stored.assign(p + 1, p + n);
            return true;
        default:
            return false;
    }
    return !rd.bad && rd.p == rd.end;
}

void serialize_record(const Record& r, std::vector<uint8_t>& out) {
    out.push_back(r.kind);
    switch (r.base_kind()) {
        case uint8_t(RecordKind::kConstant):
            put_varint(out, zigzag(r.avg[0]));
            return;
        case uint8_t(RecordKind::kStored):
            out.insert(out.end(), r.stored.begin(), r.stored.end());
            return;
        default:
            break;
    }
    int64_t prev = 0;
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        put_varint(out, zigzag(int64_t(uint64_t(r.avg[c]) - uint64_t(prev))));
        prev = r.avg[c];
    }
    const size_t at = out.size();
    out.resize(at + 8);
    put_u64(out.data() + at, r.cell_mask);
    for (uint64_t cells = r.cell_mask; cells; cells &= cells - 1) {
        const uint64_t m = r.coef_mask[__builtin_ctzll(cells)];
        uint8_t presence = 0;
        for (int g = 0; g < 8; ++g)
            if (m >> (8 + 7 * g) & 0x7F) presence |= uint8_t(1 << g);
        out.push_back(uint8_t(m >> 1 & 0x7F));
        out.push_back(presence);
        for (int g = 0; g < 8; ++g)
            if (presence >> g & 1) out.push_back(uint8_t(m >> (8 + 7 * g) & 0x7F));
    }
    for (uint64_t cells = r.cell_mask; cells; cells &= cells - 1) {
        const uint32_t c = uint32_t(__builtin_ctzll(cells));
        const int64_t* cq = r.q + c * kCoefsPerCell;
        for (uint64_t m = r.coef_mask[c]; m; m &= m - 1) put_varint(out, zigzag(cq[__builtin_ctzll(m)]));
    }
}

}  // namespace wvol::detail
