// Encoder: the compact block record (formats/wvol.md, "Block records").
#pragma once

#include <cstdint>
#include <vector>

namespace wvol::detail {

// Writes the record of a block's 64 quantized averages `avg_q` and 64 x 64 quantized
// coefficients `q` (index 0 of each cell ignored) into `out`, and adds its coded values to
// `kept`: a constant record when no detail is stored and the averages agree, else a general
// one. kind_flags is kLiftingRecordFlag for an exact block in a lossy file, else 0.
void write_record(const int64_t* avg_q, const int64_t* q, std::vector<uint8_t>& out, uint64_t& kept,
                  uint8_t kind_flags = 0);

}  // namespace wvol::detail
