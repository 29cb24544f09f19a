// The digest recorded for golden files (formats/testvectors): XXH64, seed 0, of the
// decoded voxels as little-endian bytes, x fastest. The generator and the tests both
// use this one definition, so they cannot drift apart.
#pragma once

#include <xxhash.h>

#include <algorithm>
#include <bit>
#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "wvol/types.h"

namespace wvol::test {

inline uint64_t digest_le(const std::vector<uint8_t>& native, VoxelType type) {
    if constexpr (std::endian::native == std::endian::little) {
        return XXH64(native.data(), native.size(), 0);
    } else {
        std::vector<uint8_t> le = native;
        const size_t w = voxel_size(type);
        for (size_t i = 0; i + w <= le.size(); i += w) std::reverse(le.begin() + long(i), le.begin() + long(i + w));
        return XXH64(le.data(), le.size(), 0);
    }
}

inline std::string hex64(uint64_t v) {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016" PRIx64, v);
    return buf;
}

}  // namespace wvol::test
