// Runtime voxel type to C++ type, for the templates of encoder and decoder alike.
#pragma once

#include <cstdint>

#include "wvol/types.h"

namespace wvol::detail {

// Calls fn(T{}) for the C++ type T of `type` (float for kF32 and for any other value:
// callers check the type first where an unknown one can reach them).
template <class Fn>
auto by_type(VoxelType type, Fn&& fn) {
    switch (type) {
        case VoxelType::kU8: return fn(uint8_t{});
        case VoxelType::kI16: return fn(int16_t{});
        case VoxelType::kU16: return fn(uint16_t{});
        case VoxelType::kF32: break;
    }
    return fn(float{});
}

}  // namespace wvol::detail
