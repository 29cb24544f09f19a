#include "wvol/types.h"

namespace wvol {

size_t voxel_size(VoxelType type) {
    switch (type) {
        case VoxelType::kU8: return 1;
        case VoxelType::kI16: return 2;
        case VoxelType::kU16: return 2;
        case VoxelType::kF32: return 4;
    }
    return 0;
}

const char* voxel_type_name(VoxelType type) {
    switch (type) {
        case VoxelType::kU8: return "u8";
        case VoxelType::kI16: return "i16";
        case VoxelType::kU16: return "u16";
        case VoxelType::kF32: return "f32";
    }
    return "?";
}

std::optional<VoxelType> parse_voxel_type(std::string_view name) {
    if (name == "u8" || name == "uint8") return VoxelType::kU8;
    if (name == "i16" || name == "int16") return VoxelType::kI16;
    if (name == "u16" || name == "uint16") return VoxelType::kU16;
    if (name == "f32" || name == "float32" || name == "float") return VoxelType::kF32;
    return std::nullopt;
}

bool is_default_placement(const double origin[3], const double direction[9]) {
    for (int i = 0; i < 3; ++i)
        if (origin[i] != 0) return false;
    for (int i = 0; i < 9; ++i)
        if (direction[i] != (i % 4 == 0 ? 1.0 : 0.0)) return false;
    return true;
}

}  // namespace wvol
