// wvol: voxel types, dimensions and a borrowed view of an uncompressed volume.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

namespace wvol {

// On-disk codes (formats/wvol.md, header field voxel_type).
enum class VoxelType : uint8_t { kU8 = 1, kI16 = 2, kU16 = 3, kF32 = 4 };

size_t voxel_size(VoxelType type);
// "u8", "i16", "u16", "f32".
const char* voxel_type_name(VoxelType type);
std::optional<VoxelType> parse_voxel_type(std::string_view name);

struct Dims {
    uint32_t x = 0, y = 0, z = 0;
    uint64_t count() const { return uint64_t(x) * y * z; }
    bool operator==(const Dims&) const = default;
};

// An uncompressed volume in memory: x fastest, then y, then z; native byte order.
//
// Geometry is in the DICOM/ITK patient frame (LPS: +x toward the patient's left, +y
// posterior, +z superior; millimetres for medical data). Voxel (i, j, k) lies at
// origin + direction * diag(spacing) * (i, j, k). Column c of `direction` (row-major:
// direction[3 * row + c]) is the world direction of index axis c, a unit vector.
struct VolumeView {
    const void* data = nullptr;
    VoxelType type = VoxelType::kI16;
    Dims dims;
    double spacing[3] = {1, 1, 1};
    double origin[3] = {0, 0, 0};
    double direction[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    size_t bytes() const { return size_t(dims.count()) * voxel_size(type); }
};

// True when origin is zero and direction the identity: what a file without geometry means.
bool is_default_placement(const double origin[3], const double direction[9]);

}  // namespace wvol
