// Encoder: the compact block record (write_record.h).
#include "write_record.h"

#include "kernels.h"
#include "layout.h"

namespace wvol::detail {

namespace {

// Bit i set when coefficient i (1..63) of the cell is nonzero; bit 0 (the average) clear.
uint64_t detail_mask(const int64_t* cq) {
    uint64_t m = 0;
    for (int i = 1; i < kCoefsPerCell; ++i) m |= uint64_t(cq[i] != 0) << i;
    return m;
}

}  // namespace

void write_record(const int64_t* avg_q, const int64_t* q, std::vector<uint8_t>& out, uint64_t& kept,
                  uint8_t kind_flags) {
    uint64_t masks[kCellsPerBlock];
    uint64_t cell_mask = 0;
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        masks[c] = detail_mask(q + c * kCoefsPerCell);
        cell_mask |= uint64_t(masks[c] != 0) << c;
    }
    bool constant = cell_mask == 0;
    for (uint32_t c = 1; c < kCellsPerBlock && constant; ++c) constant = avg_q[c] == avg_q[0];
    out.clear();
    if (constant) {
        out.push_back(uint8_t(RecordKind::kConstant) | kind_flags);
        put_varint(out, zigzag(avg_q[0]));
        return;
    }
    out.push_back(uint8_t(RecordKind::kGeneral) | kind_flags);
    int64_t prev = 0;
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        put_varint(out, zigzag(avg_q[c] - prev));
        prev = avg_q[c];
    }
    size_t at = out.size();
    out.resize(at + 8);
    put_u64(out.data() + at, cell_mask);
    // The significance of each detail cell: its level-2 mask, which groups have level-1
    // details, and each such group's mask; the masks' bits are the coefficients' indices
    // (coef_index_l1(g, k) = 8 + 7g + k - 1).
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        const uint64_t m = masks[c];
        if (!m) continue;
        uint8_t presence = 0, gm[8];
        for (int g = 0; g < 8; ++g) {
            gm[g] = uint8_t(m >> coef_index_l1(g, 1) & 0x7F);
            presence |= uint8_t((gm[g] != 0) << g);
        }
        out.push_back(uint8_t(m >> 1 & 0x7F));
        out.push_back(presence);
        for (int g = 0; g < 8; ++g)
            if (gm[g]) out.push_back(gm[g]);
    }
    // The values, cell by cell in coefficient order.
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        const int64_t* cq = q + c * kCoefsPerCell;
        for (uint64_t m = masks[c]; m; m &= m - 1) {
            put_varint(out, zigzag(cq[__builtin_ctzll(m)]));
            ++kept;
        }
    }
}

}  // namespace wvol::detail
