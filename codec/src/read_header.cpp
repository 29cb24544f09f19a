// Reader, first stage: the header (read_header.h). The checks run in the order of
// formats/wvol.md's decoder validation list, so a file with several faults reports the
// first of them, as the must-fail vectors pin.
#include "read_header.h"

#include <cmath>
#include <cstring>

#include "check.h"

namespace wvol::detail {
namespace {

// Checks 1-5: the magic number, enough bytes for a minor-0 header, a major version we read.
Status read_version(const uint8_t* data, size_t size, FileHeader& fh) {
    if (size < 8 || std::memcmp(data, kMagic, 8) != 0) {
        WVOL_ERROR_IF(size < 8 && (size == 0 || std::memcmp(data, kMagic, size) == 0), ErrorCode::kTruncated,
                      "file is truncated (", size, " bytes)");
        return Status(ErrorCode::kBadMagic, "not a .wvol file (bad magic number)");
    }
    WVOL_ERROR_IF(size < kHeaderBytes + kChecksumBytes, ErrorCode::kTruncated,
                  "file is truncated inside the header (", size, " bytes)");
    fh.major = get_u16(data + hdr::kMajor);
    fh.minor = get_u16(data + hdr::kMinor);
    WVOL_ERROR_IF(fh.major < kOldestMajorVersion || fh.major > kMajorVersion, ErrorCode::kUnsupportedVersion,
                  "format version ", fh.major, ".", fh.minor,
                  " is not supported (this build reads major versions ", kOldestMajorVersion, " to ",
                  kMajorVersion, ")");
    fh.check_reserved = fh.minor <= kMinorVersion;
    return Status::Ok();
}

// Check 6: header_size for the file's minor (minor 1 appends the geometry, minor 2 the scene
// section; a later minor may append more, and the index follows header_size), and the
// scene section's size inside it.
Status read_header_size(const uint8_t* h, size_t size, FileHeader& fh, uint64_t& scene_size) {
    const uint64_t header_size = fh.header_size = get_u32(h + hdr::kHeaderSize);
    if (fh.minor <= 1) {
        const uint64_t known_size = fh.minor == 0 ? kHeaderBytes : kHeaderBytesMinor1;
        WVOL_CORRUPT_IF(
            header_size != known_size && (fh.check_reserved || header_size < known_size || header_size % 8),
            "header size ", header_size, " is invalid");
    } else {
        WVOL_CORRUPT_IF(header_size < kHeaderBytesMinor2 || header_size % 8, "header size ", header_size,
                        " is invalid");
    }
    WVOL_ERROR_IF(header_size > size, ErrorCode::kTruncated, "file is truncated inside the header");
    if (fh.minor < 2) return Status::Ok();
    scene_size = get_u32(h + hdr::kSceneSize);
    WVOL_CORRUPT_IF(scene_size % 8 || scene_size > kMaxSceneBytes, "scene size ", scene_size, " is invalid");
    const uint64_t known_size = kHeaderBytesMinor2 + scene_size;
    WVOL_CORRUPT_IF(fh.minor == 2 ? header_size != known_size : header_size < known_size, "scene size ",
                    scene_size, " does not match header size ", header_size);
    return Status::Ok();
}

Status read_placement(const uint8_t* h, FileHeader& fh);

// Checks 7-11a: dimensions, voxel type, transform, block size, reserved bits; at major 3
// the error bound and output range; then the placement.
Status read_geometry(const uint8_t* h, const OpenOptions& opt, FileHeader& fh) {
    const Dims dims{get_u32(h + hdr::kDimX), get_u32(h + hdr::kDimY), get_u32(h + hdr::kDimZ)};
    WVOL_CORRUPT_IF(!dims.x || !dims.y || !dims.z, "a dimension is zero");
    // x*y < 2^64; comparing against limit / z avoids the overflowing third product.
    WVOL_ERROR_IF(uint64_t(dims.x) * dims.y > opt.max_voxels / dims.z, ErrorCode::kTooLarge, "dimensions ",
                  dims.x, "x", dims.y, "x", dims.z, " exceed the limit of ", opt.max_voxels, " voxels");
    fh.grid = BlockGrid(dims);
    const uint8_t type = h[hdr::kVoxelType];
    WVOL_CORRUPT_IF(type < 1 || type > 4, "unknown voxel type code ", type);
    fh.type = VoxelType(type);
    const uint8_t transform = h[hdr::kTransform];
    WVOL_CORRUPT_IF(
        transform != uint8_t(Transform::kHaarAverage) && transform != uint8_t(Transform::kHaarLifting),
        "unknown transform code ", transform);
    fh.transform = Transform(transform);
    WVOL_CORRUPT_IF(h[hdr::kBlockLog2Off] != kBlockLog2, "block size must be 16");
    // Major 3 gives reserved bytes to the error bound and the output range, whatever the minor.
    const bool major3 = fh.major >= 3;
    const uint32_t flags = get_u32(h + hdr::kFlags);
    WVOL_CORRUPT_IF(fh.check_reserved && (h[hdr::kReserved31] || (flags & ~(major3 ? kFlagClamp : 0u)) ||
                                          !(major3 ? all_zero(h + hdr::kReservedTail3, 4)
                                                   : all_zero(h + hdr::kReservedTail, 20))),
                    "reserved header bits are not zero");
    if (!major3) return read_placement(h, fh);
    fh.max_error = get_f64(h + hdr::kMaxError);
    WVOL_CORRUPT_IF(!(fh.max_error >= 0) || !std::isfinite(fh.max_error),
                    "error bound is not finite and non-negative");
    if (flags & kFlagClamp) {
        fh.clamp_min = get_f32(h + hdr::kClampMin);
        fh.clamp_max = get_f32(h + hdr::kClampMax);
        WVOL_CORRUPT_IF(!(fh.clamp_min <= fh.clamp_max) || !std::isfinite(fh.clamp_min) ||
                            !std::isfinite(fh.clamp_max),
                        "output range is not finite and ordered");
    } else {
        WVOL_CORRUPT_IF(fh.check_reserved && !all_zero(h + hdr::kClampMin, 8),
                        "output range is set without its flag");
    }
    return read_placement(h, fh);
}

// Checks 12-13: spacing, and the geometry of minor 1.
Status read_placement(const uint8_t* h, FileHeader& fh) {
    for (int i = 0; i < 3; ++i) {
        fh.spacing[i] = get_f64(h + hdr::kSpacing + 8 * i);
        WVOL_CORRUPT_IF(!(fh.spacing[i] > 0) || !std::isfinite(fh.spacing[i]),
                        "spacing is not finite and positive");
    }
    if (fh.minor < 1) return Status::Ok();
    for (int i = 0; i < 3; ++i) {
        fh.origin[i] = get_f64(h + hdr::kOrigin + 8 * i);
        WVOL_CORRUPT_IF(!std::isfinite(fh.origin[i]), "origin is not finite");
    }
    for (int i = 0; i < 9; ++i) fh.direction[i] = get_f64(h + hdr::kDirection + 8 * i);
    WVOL_CORRUPT_IF(!valid_direction(fh.direction), "direction is not finite and non-singular");
    return Status::Ok();
}

// Check 13a: the scene section (formats/wvol.md, "Scene"), whose size read_header_size has
// checked against header_size and the file. Reserved words and padding are checked at
// minor 2 only.
Status read_scene(const uint8_t* h, uint64_t scene_size, bool check_reserved, FileHeader& fh) {
    const uint8_t* p = h + hdr::kScene;
    WVOL_CORRUPT_IF(check_reserved && get_u32(h + hdr::kSceneReserved), "reserved scene bytes are not zero");
    WVOL_CORRUPT_IF(scene_size < scene_content_bytes(1, 0), "scene size ", scene_size, " is too small");
    const uint64_t n = get_u32(p);
    WVOL_CORRUPT_IF(n < 1 || n > kMaxSceneIntervals, "scene interval count ", n, " is not in 1..",
                    kMaxSceneIntervals);
    WVOL_CORRUPT_IF(scene_content_bytes(n, 0) > scene_size, "scene interval count ", n,
                    " does not fit the scene size");
    WVOL_CORRUPT_IF(check_reserved && get_u32(p + 4), "reserved scene bytes are not zero");
    std::vector<ValueInterval> visible(n);
    for (uint64_t i = 0; i < n; ++i) {
        visible[i] = {get_f64(p + 8 + 16 * i), get_f64(p + 16 + 16 * i)};
        WVOL_CORRUPT_IF(!(visible[i].lo <= visible[i].hi), "scene interval ", i, " has NaN or lo > hi");
    }
    const uint8_t* t = p + 8 + 16 * n;
    const uint64_t text_bytes = get_u32(t);
    WVOL_CORRUPT_IF(text_bytes > scene_size - scene_content_bytes(n, 0), "scene text of ", text_bytes,
                    " bytes overruns the scene");
    const char* text = reinterpret_cast<const char*>(t + 4);
    WVOL_CORRUPT_IF(std::memchr(text, 0, text_bytes), "scene text holds a NUL byte");
    const uint64_t used = scene_content_bytes(n, text_bytes);
    WVOL_CORRUPT_IF(check_reserved && !all_zero(p + used, scene_size - used), "scene padding is not zero");
    fh.scene_visible = std::move(visible);
    fh.scene_description.assign(text, text_bytes);
    return Status::Ok();
}

// Checks 14-18: steps, keep percentage, kept details, and the chunking of the blocks.
Status read_coding(const uint8_t* h, FileHeader& fh) {
    fh.step_avg = get_f32(h + hdr::kStepAverage);
    fh.step_l2 = get_f32(h + hdr::kStepLevel2);
    fh.step_l1 = get_f32(h + hdr::kStepLevel1);
    for (float s : {fh.step_avg, fh.step_l2, fh.step_l1})
        WVOL_CORRUPT_IF(!(s > 0) || !std::isfinite(s), "quantization step is not finite and positive");
    fh.keep_percent = get_f32(h + hdr::kKeepPercent);
    WVOL_CORRUPT_IF(!(fh.keep_percent >= 0 && fh.keep_percent <= 100), "keep percentage out of range");
    fh.kept_details = get_u64(h + hdr::kKeptDetails);
    fh.blocks_per_chunk = get_u32(h + hdr::kBlocksPerChunk);
    fh.chunk_count = get_u32(h + hdr::kChunkCount);
    fh.payload_bytes = get_u64(h + hdr::kPayloadBytes);
    fh.file_bytes = get_u64(h + hdr::kFileBytes);
    const uint64_t nblocks = fh.grid.count();
    const uint32_t bpc = fh.blocks_per_chunk;
    WVOL_CORRUPT_IF(fh.kept_details > nblocks * kDetailsPerBlock, "more kept details than coefficients");
    WVOL_CORRUPT_IF(bpc == 0 || bpc > kMaxBlocksPerChunk, "blocks per chunk must be in 1..",
                    kMaxBlocksPerChunk);
    WVOL_CORRUPT_IF(uint64_t(fh.chunk_count) != (nblocks + bpc - 1) / bpc,
                    "chunk count does not match the block count");
    return Status::Ok();
}

}  // namespace

Result<FileHeader> read_header(const uint8_t* data, size_t size, const OpenOptions& options) {
    FileHeader fh;
    uint64_t scene_size = 0;
    WVOL_RETURN_IF_ERROR(read_version(data, size, fh));
    WVOL_RETURN_IF_ERROR(read_header_size(data, size, fh, scene_size));
    WVOL_RETURN_IF_ERROR(read_geometry(data, options, fh));
    if (fh.minor >= 2) WVOL_RETURN_IF_ERROR(read_scene(data, scene_size, fh.minor == 2, fh));
    WVOL_RETURN_IF_ERROR(read_coding(data, fh));
    return fh;
}

}  // namespace wvol::detail
