// `wvol-encode --stream`: the input read slab by slab (io::VolumeStream) and the file
// written chunk by chunk into the output's temporary (encode_streaming), so that a volume
// larger than memory encodes; the output appears whole or not at all. Under mpirun the
// ranks share the layers (an EncodeGroup over MPI) and write one file: rank 0 makes the
// temporary and commits it once every rank has written its chunks.
#pragma once

#include <string>

#include "wvol/distributed.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

namespace wvol::cli {

// Encodes `stream` into `output` (replacing it only with `force`). Errors name no file:
// the caller knows whether the input or the output failed from `output_failed`. With an
// active `dist`, every rank calls it; a rank that fails ends the job (Distributed::abort)
// with `tool`'s one-line message, since the others wait for it in a collective.
Result<EncodeStats> encode_streaming_to(io::VolumeStream& stream, const std::string& output, bool force,
                                        const EncodeOptions& opt, bool& output_failed, render::Distributed& dist,
                                        const std::string& tool, const std::string& input);

}  // namespace wvol::cli
