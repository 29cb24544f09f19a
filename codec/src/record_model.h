// The modelled entropy stage (formats/wvol.md, "Modelled chunks"; chunk codec 2): a chunk's
// block records coded with an adaptive binary range coder under contexts that know what
// each field is: averages predicted from their neighbouring cells, significance by the
// neighbouring and parent coefficients, magnitudes and signs by their parents. Decoding
// gives back the chunk's record bytes exactly, which the reader then expands as it expands
// every other chunk, so random access pays nothing for it after open.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "wvol/status.h"

namespace wvol::detail {

// Codes the records of one chunk (`sizes[i]` bytes each, concatenated in `raw`). False when
// some record is not one the model rebuilds byte for byte (the chunk then stays zstd).
bool model_encode_chunk(const uint8_t* raw, const std::vector<uint32_t>& sizes, std::vector<uint8_t>& out);

// Decodes the n stored bytes of a modelled chunk into `raw`, its records' bytes. The reader
// knows each record's size from the block index (`sizes`, summing to raw_size), and the
// size a stored record of each block has (`stored_sizes`: 1 + its in-volume voxels' bytes);
// a stream that does not rebuild records of exactly those sizes, or leaves bytes unread,
// is corrupt.
Status model_decode_chunk(const uint8_t* stored, size_t n, const std::vector<uint32_t>& sizes,
                          const std::vector<uint32_t>& stored_sizes, std::vector<uint8_t>& raw);

}  // namespace wvol::detail
