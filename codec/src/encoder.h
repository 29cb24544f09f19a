// Encoder internals shared by its files (encode.cpp drives them):
//
//   encode_lossy.cpp   transform, one global threshold (threshold.h), quantize, per block
//   exact_block.h      blocks coded exactly: lifting records, or stored voxels
//   scene_encode.h     which blocks a scene hides, and the scene's header section
//   write_record.h     the compact block record
//   write_file.cpp     chunks, header, index and chunk table: the file
//   error_stats.h      the error of the decoded volume against the input
//
// Encoder files never include decoder internals: what both need lives in kernels.h,
// layout.h and block_gather.h.
#pragma once

#include <cstdint>
#include <vector>

#include "layout.h"
#include "wvol/block_grid.h"
#include "wvol/wvol.h"

namespace wvol::detail {

// What coding one block produces, gathered by the parallel passes.
struct BlockOut {
    std::vector<uint8_t> record;
    bool exact = false;  // a stored record, or a lifting record in a lossy file (major 2)
    bool stored = false;
    float min = 0, max = 0;  // the min-max header
    uint64_t kept = 0;       // coded detail values
    bool hidden = false;     // hidden from the scene: details dropped
    uint64_t dropped = 0;    // details the threshold chose here and the scene dropped
    double sum_sq_err = 0;
    double max_err = 0;
};

// The file being written: its grid and type, and the header fields the passes choose.
struct Plan {
    BlockGrid grid;
    VoxelType type = VoxelType::kI16;
    Transform transform = Transform::kHaarAverage;
    float step_avg = 1, step_l2 = 1, step_l1 = 1;
    float keep = 0;
    uint16_t minor = 0;
    uint32_t header_bytes = kHeaderBytes;
};

// Every block of `src` coded lossily: steps and threshold chosen into `plan`, detail
// counts into `stats`. Instantiated for the four voxel types.
template <class T>
std::vector<BlockOut> encode_lossy(const T* src, Plan& plan, const EncodeOptions& opt, EncodeStats& stats);

// The file of `blocks`: chunks compressed, then header (with `vol`'s geometry and the
// options' scene), block index, chunk table and index checksum.
Result<std::vector<uint8_t>> write_file(const Plan& plan, const VolumeView& vol, const EncodeOptions& opt,
                                        const std::vector<BlockOut>& blocks, EncodeStats& stats);

}  // namespace wvol::detail
