// Encoder: the compact block record (write_record.h).
#include "write_record.h"

#include "kernels.h"
#include "layout.h"

namespace wvol::detail {

void write_record(const int64_t* avg_q, const int64_t* q, std::vector<uint8_t>& out, uint64_t& kept,
                  uint8_t kind_flags) {
    uint64_t cell_mask = 0;
    for (uint32_t c = 0; c < kCellsPerBlock; ++c)
        for (int i = 1; i < kCoefsPerCell; ++i)
            if (q[c * kCoefsPerCell + i]) {
                cell_mask |= uint64_t(1) << c;
                break;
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
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        if (!(cell_mask >> c & 1)) continue;
        const int64_t* cq = q + c * kCoefsPerCell;
        uint8_t l2 = 0, presence = 0, gm[8] = {};
        for (int k = 1; k < 8; ++k)
            if (cq[k]) l2 |= uint8_t(1 << (k - 1));
        for (int g = 0; g < 8; ++g) {
            for (int k = 1; k < 8; ++k)
                if (cq[coef_index_l1(g, k)]) gm[g] |= uint8_t(1 << (k - 1));
            if (gm[g]) presence |= uint8_t(1 << g);
        }
        out.push_back(l2);
        out.push_back(presence);
        for (int g = 0; g < 8; ++g)
            if (gm[g]) out.push_back(gm[g]);
    }
    for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
        if (!(cell_mask >> c & 1)) continue;
        const int64_t* cq = q + c * kCoefsPerCell;
        for (int i = 1; i < kCoefsPerCell; ++i)
            if (cq[i]) {
                put_varint(out, zigzag(cq[i]));
                ++kept;
            }
    }
}

}  // namespace wvol::detail
