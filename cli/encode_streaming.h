// `wvol-encode --stream`: the input read slab by slab (io::VolumeStream) and the file
// written chunk by chunk into the output's temporary (encode_streaming), so that a volume
// larger than memory encodes; the output appears whole or not at all.
#pragma once

#include <string>

#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::cli {

// Encodes `stream` into `output` (replacing it only with `force`). Errors name no file:
// the caller knows whether the input or the output failed from `output_failed`.
Result<EncodeStats> encode_streaming_to(io::VolumeStream& stream, const std::string& output, bool force,
                                        const EncodeOptions& opt, bool& output_failed);

}  // namespace wvol::cli
