// Encoder internals shared by its files (encode.cpp drives them):
//
//   encode_targets.cpp the lossy path: at a keep, or searched for a quality or size target
//   encode_lossy.cpp   its passes (lossy_passes.h): transform, one global threshold
//                      (threshold.h), quantize, per block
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
#include <cstring>
#include <new>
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
    // Meeting the cell limits (lossy_passes.h): cells given all their details, and whether
    // the block was then coded exactly.
    uint32_t limited_cells = 0;
    bool limited_exact = false;
};

// The file being written: its grid and type, and the header fields the passes choose.
struct Plan {
    BlockGrid grid;
    VoxelType type = VoxelType::kI16;
    Transform transform = Transform::kHaarAverage;
    float step_avg = 1, step_l2 = 1, step_l1 = 1;
    float keep = 0;
    double max_error = 0;  // the bound the file records (major 3); 0 for none
    bool clamp = false;    // transform-1 output clamped to [clamp_min, clamp_max] (major 3)
    float clamp_min = 0, clamp_max = 0;
    uint16_t minor = 0;
    uint32_t header_bytes = kHeaderBytes;
};

// The caller's volume and options (kInvalidArgument, or kTooLarge for the voxel limit);
// `need_data` false for a streaming encode, which reads the voxels itself.
Status check_options(const VolumeView& vol, const EncodeOptions& opt, bool need_data);

// The file's grid, transform and header size: minor 2 for a scene, minor 1 for a placement
// other than the default, else minor 0 (formats/wvol.md, "Header").
Plan plan_file(const VolumeView& vol, const EncodeOptions& opt);

// The statistics summed over coded blocks, for EncodeStats.
struct BlockTally {
    double sum_sq = 0, max_err = 0;
    uint64_t exact = 0, stored = 0, hidden = 0, dropped = 0, limited_cells = 0, limited_blocks = 0;
    void add(const BlockOut& b);
    // Into stats, with the error against the original (stats.error holding the input's
    // statistics over its `finite` finite voxels).
    void finish(uint64_t finite, uint64_t original_bytes, EncodeStats& stats) const;
};

// Every block of `src` coded lossily: steps and threshold chosen into `plan`, detail
// counts into `stats`, whose `error` holds the input's statistics (original_stats, over its
// `finite` finite voxels) on the way in. Instantiated for the four voxel types.
template <class T>
Result<std::vector<BlockOut>> encode_lossy(const T* src, Plan& plan, const EncodeOptions& opt, uint64_t finite,
                                           EncodeStats& stats);

// Whether chunk ci of nchunks is among those a sampled estimate reads (every `every`-th,
// when there are at least 4 of them; all otherwise).
inline bool chunk_sampled(uint64_t ci, uint64_t nchunks, uint32_t every) {
    return every <= 1 || nchunks < 4 * uint64_t(every) || ci % every == 0;
}

// The size write_file would give `blocks` at most: the entropy stage run on every chunk
// (kModel without zstd's try, which only ever shrinks a chunk further), tables included.
// With sample_every = n > 1, on every n-th chunk only, scaled up: an estimate to compare.
Result<uint64_t> estimate_file_bytes(const Plan& plan, const EncodeOptions& opt,
                                     const std::vector<BlockOut>& blocks, uint32_t sample_every = 1);

// Chunks of nblocks blocks, bpc a chunk.
inline uint64_t chunk_count(uint64_t nblocks, uint32_t bpc) { return (nblocks + bpc - 1) / bpc; }

// Where a file's tables end (its index checksum follows, then the chunks).
uint64_t table_end_offset(const Plan& plan, uint64_t nblocks, uint64_t nchunks);

// Where the chunks of a file of nblocks blocks begin: past the tables and the checksum.
inline uint64_t chunks_start(const Plan& plan, uint64_t nblocks, uint32_t bpc) {
    return table_end_offset(plan, nblocks, chunk_count(nblocks, bpc)) + kChecksumBytes;
}

// What the header says of the blocks and chunks.
struct FileTotals {
    bool any_exact = false;  // major 2 then, else 1
    bool any_model = false;  // major 3 then
    uint64_t kept = 0;
    uint32_t chunks = 0;
    uint64_t payload_bytes = 0, file_bytes = 0;
    // Another part's blocks and chunks (a member of a group encode).
    void merge(const FileTotals& o);
};

// A file in memory: chunks land past the tables, the tables last at offset 0.
class MemorySink final : public FileSink {
public:
    Status write_at(uint64_t offset, const void* data, size_t n) override {
        try {
            if (bytes.size() < offset + n) bytes.resize(offset + n);
        } catch (const std::bad_alloc&) {
            return Status(ErrorCode::kOutOfMemory, "cannot allocate the output file");
        }
        std::memcpy(bytes.data() + offset, data, n);
        return Status::Ok();
    }
    std::vector<uint8_t> bytes;
};

// The file written as its blocks arrive, in block order, all at once (write_file) or a
// layer at a time (encode_stream.cpp): each complete chunk is compressed, in parallel,
// and written past the tables at once; finish() writes the last chunk, then the header,
// the block index, the chunk table and the index checksum at offset 0. Holds 16 bytes a
// block and 32 a chunk, and the records of one incomplete chunk.
class FileWriter {
public:
    FileWriter(const Plan& plan, const EncodeOptions& opt, FileSink& sink, uint64_t nblocks);
    // A part of the file (a member of a group encode): blocks_here of the nblocks, a whole
    // number of chunks, whose bytes go to `sink` from data_offset on.
    FileWriter(const EncodeOptions& opt, FileSink& sink, uint64_t nblocks, uint64_t blocks_here,
               uint64_t data_offset);
    // The next n blocks (only those of an incomplete chunk are copied).
    Status add(const BlockOut* blocks, uint64_t n);
    // The last chunk written; all blocks_here must have been added.
    Status flush();
    // `plan` with its steps, `vol` for the geometry; stats.kept_details and file_bytes set.
    Status finish(const Plan& plan, const VolumeView& vol, EncodeStats& stats);

    // A part's tables, and its chunks' offsets moved by `by` (to where its bytes land).
    const std::vector<uint8_t>& index() const { return index_; }
    const std::vector<uint8_t>& chunk_table() const { return chunk_table_; }
    const FileTotals& totals() const { return totals_; }
    void shift_chunks(uint64_t by);

private:
    Status write_chunks(const BlockOut* blocks, uint64_t n);

    const EncodeOptions& opt_;
    FileSink& sink_;
    uint64_t blocks_here_, nchunks_;
    std::vector<uint8_t> index_, chunk_table_;
    std::vector<BlockOut> pending_;
    uint64_t next_block_ = 0, next_chunk_ = 0, at_ = 0;
    FileTotals totals_;
};

// The header, the block index, the chunk table (all of the file's) and the index checksum,
// at offset 0 of `sink`.
Status write_head(const Plan& plan, const VolumeView& vol, const EncodeOptions& opt, FileSink& sink,
                  const FileTotals& totals, const std::vector<uint8_t>& index,
                  const std::vector<uint8_t>& chunk_table);

// The file of `blocks`: chunks compressed, then header (with `vol`'s geometry and the
// options' scene), block index, chunk table and index checksum.
Result<std::vector<uint8_t>> write_file(const Plan& plan, const VolumeView& vol, const EncodeOptions& opt,
                                        const std::vector<BlockOut>& blocks, EncodeStats& stats);

}  // namespace wvol::detail
