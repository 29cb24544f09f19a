// Opening lazily (OpenOptions::lazy): the header and tables now, the chunks on first touch.
#pragma once

#include <memory>

#include "chunk_cache.h"
#include "volume_impl.h"

namespace wvol::detail {

// The volume in `src` (`size` bytes), its chunks left to a ChunkCache of opt.cache_bytes.
Result<std::shared_ptr<VolumeImpl>> open_lazy(std::unique_ptr<ByteSource> src, uint64_t size,
                                              const OpenOptions& opt);

}  // namespace wvol::detail
