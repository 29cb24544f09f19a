// A block record's content apart from its bytes (formats/wvol.md, "Block records"), for the
// modelled entropy stage: the encoder parses its records into this form to model them, the
// decoder rebuilds the record bytes from it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "layout.h"

namespace wvol::detail {

struct Record {
    uint8_t kind = 0;               // the kind byte, kLiftingRecordFlag included
    int64_t avg[kCellsPerBlock];    // kind 0: all equal
    uint64_t cell_mask = 0;         // cells with stored details
    uint64_t coef_mask[kCellsPerBlock];  // per listed cell: bit i set when detail i is stored
    int64_t q[kBlockVoxels];        // [64 c + i]: the stored details of listed cells (where
                                    // coef_mask says); anything elsewhere
    std::vector<uint8_t> stored;    // kind 2: the voxel bytes after the kind byte

    uint8_t base_kind() const { return uint8_t(kind & ~kLiftingRecordFlag); }
    bool lifting() const { return kind & kLiftingRecordFlag; }
};

// Parses the n bytes at p. False when they are not a record this form rebuilds byte for
// byte: an unknown kind, a truncated or non-canonical field, trailing bytes (the encoder
// then keeps that chunk in zstd). Values are not range-checked: the reader does that.
bool parse_record(const uint8_t* p, size_t n, Record& r);

// Appends the bytes of `r` to `out`: canonical varints, the record kinds' layouts. For a
// record parse_record accepted, the bytes are the ones it parsed.
void serialize_record(const Record& r, std::vector<uint8_t>& out);

}  // namespace wvol::detail
