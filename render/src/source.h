// The volume as the renderer sees it (internal to wvol_render): unit blocks of float
// voxels, cell by cell or as a level's averages, with the value ranges of every block
// and cell known before anything is decoded. A .wvol file gives the ranges from its
// headers; a raw volume is scanned once for them.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "wvol/block_grid.h"
#include "wvol/types.h"
#include "wvol/wvol.h"

namespace wvol::render::detail {

class Source {
public:
    virtual ~Source() = default;
    BlockGrid grid;  // the volume's dims and its blocks
    double spacing[3] = {1, 1, 1};
    // Where the volume lies in the patient frame, the camera's (placement.h).
    double origin[3] = {0, 0, 0};
    double direction[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    std::vector<float> bmin, bmax;  // per block, from the headers (compressed) or a scan (raw)
    // Per cell, index 64 b + c (c: x fastest in the block): the range of its in-volume
    // voxels (+inf, -inf for none). A volume without cell ranges (VolumeInfo::cell_ranges)
    // has one per block, index b: range_shift 0 (16 bytes a block where per cell 4 KiB would
    // be; a 16 GiB volume's would not fit beside it).
    std::vector<float> cmin, cmax;
    int range_shift = 6;

    uint64_t blocks() const { return grid.count(); }
    // The cells of block b in `cells` (bit c: cell c) as floats, written into `block_out`,
    // the block's 16^3 layout; its other cells are left as they were.
    virtual void cells(uint64_t b, uint64_t cells, float* block_out) const = 0;
    // Block b at level 1 (8^3 averages of 2^3 voxels) or 2 (4^3 cell averages), x fastest.
    virtual void coarse_block(uint64_t b, int level, float* coarse_out) const = 0;
    // Cell c's eight level-1 averages into their places in the block's 8^3 layout.
    virtual void level1_cell(uint64_t b, int c, float* coarse_out) const = 0;
    // One voxel (the ray-order reference).
    virtual float voxel(uint32_t x, uint32_t y, uint32_t z) const = 0;
    // A lazily opened file's first unreadable chunk (CompressedVolume::read_error).
    virtual Status read_error() const { return Status::Ok(); }
};

// Through the volume's public random-access API; `volume` must outlive the source.
std::unique_ptr<Source> make_source(const CompressedVolume& volume);
// Over the voxels of `volume` (data not null), which must outlive the source.
std::unique_ptr<Source> make_source(const VolumeView& volume);

}  // namespace wvol::render::detail
