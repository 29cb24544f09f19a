// wvol: a wavelet codec for 3D volumes with fast random access.
//
// The volume is cut into 16^3 unit blocks; each 4^3 cell of a block is a two-level 3D
// Haar transform (1 average, 7 level-2 and 56 level-1 details), so any cell or voxel
// decodes from its own coefficients alone. Files are described in formats/wvol.md.
//
// Thread safety: a CompressedVolume is immutable after open(); every const member may be
// called from any number of threads at once.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "wvol/status.h"
#include "wvol/types.h"

namespace wvol {

// The newest format version this library reads and writes. Files without exact blocks
// (formats/wvol.md) are written as major 1, which 1.0 readers understand; minor 1 only
// for a placement other than the default, minor 2 only for a scene.
inline constexpr int kFormatMajor = 2;
inline constexpr int kFormatMinor = 2;

// ---------------------------------------------------------------------------------
// Encoding
// ---------------------------------------------------------------------------------

// A closed interval [lo, hi] of voxel values; lo may be -inf, hi +inf, never NaN.
struct ValueInterval {
    double lo = 0, hi = 0;
};

// What a file will be shown with ("scene-aware encoding", formats/wvol.md, "Scene"):
// the voxel values that some transfer function of the scene can make visible. The codec
// knows nothing of transfer functions; it only compares block ranges with `visible`.
struct Scene {
    // Closed intervals, lo <= hi, no NaN (at most 1024). Empty: no scene.
    std::vector<ValueInterval> visible;
    // UTF-8 without NUL, carried through unread (the CLI writes JSON naming the transfer
    // functions). 16 bytes per interval plus the text: at most 65524 bytes.
    std::string description;
};

// How chunks are stored (formats/wvol.md, "Chunk table").
enum class EntropyStage : uint8_t { kModel, kZstd };

struct EncodeOptions {
    // Percentage of detail coefficients kept (0 < keep <= 100), chosen by one global
    // threshold on L2-weighted magnitudes. Cell averages are always kept.
    double keep_percent = 7.0;
    // Lossy quality targets (0: off; at most one), reached in one call: the keep percentage
    // is chosen so that the file's RMSE, as measured against the input, is within 1% of
    // target_rmse and at or below it where the keep's granularity allows; target_psnr_db
    // is the RMSE (max - min of the input) / 10^(psnr / 20). keep_percent is then ignored
    // and the file records the keep chosen. The steps are then 1.5 x step_ratio x the
    // threshold, which is 4-5% smaller at equal RMSE on CT. Not with spend_on_visible.
    double target_rmse = 0;
    double target_psnr_db = 0;
    // A size target (0: off): the keep is chosen so that the file is at most target_bytes
    // and, where the keep's granularity allows, within 1% of it (1.5 x step_ratio steps, as
    // for a quality target). kInvalidArgument when even averages alone would not fit.
    // Not with another target or spend_on_visible.
    uint64_t target_bytes = 0;
    // A guaranteed bound (0: off): every decoded voxel is within max_error of the input
    // (value units; for float32, of every finite voxel, non-finite ones being exact). The
    // encoder decodes each cell as the decoder will; a cell over the bound keeps all its
    // details, and a block that is still over is coded exactly. The file records the bound
    // (format 3.0). With keep_percent 0 the encoder chooses the keep (and steps) giving
    // the smallest file, else it bounds the encode at that keep; with a quality or size
    // target, the target's search runs among bounded encodes.
    double max_error = 0;
    // Integer-reversible transform; integer volumes round-trip bit for bit, float32 too.
    bool lossless = false;
    int threads = 0;                  // 0: all cores
    // The entropy stage for storage: kModel codes the records under a context model
    // (format 3.0; a chunk it would not shrink stays zstd); kZstd alone writes the files
    // that 2.x readers read.
    EntropyStage entropy = EntropyStage::kModel;
    int zstd_level = 1;               // zstd's level (1..22); higher buys ~2%
    uint32_t blocks_per_chunk = 64;   // blocks per zstd frame (1..1024)
    uint64_t max_voxels = uint64_t(1) << 34;
    // Quantization step of kept details as a fraction of the threshold (lossy only).
    double step_ratio = 1.0;
    // Lossy only. A block is hidden when the value range of its original voxels joined
    // with those of its (up to 26) neighbouring blocks meets no `scene.visible` interval:
    // a renderer's trilinear samples and central-difference gradients that read the block
    // read only that neighbourhood, so nothing its details change can show. Hidden blocks
    // keep only their cell averages (and the min-max header of those); every other block
    // is coded exactly as without a scene (same threshold, same record). Blocks that must
    // be exact (NaN, Inf, |v| > 1e37) stay exact; one coded exactly only because its record
    // would outgrow its voxels is hidden like the others. The file (minor 2) records the scene.
    Scene scene;
    // With a scene: choose the threshold over the blocks that are not hidden, so the
    // details a normal encode at keep_percent keeps buy more detail where it shows.
    bool spend_on_visible = false;
    // Called with the fraction done, from the calling thread only.
    std::function<void(double)> progress;
};

// Error of the decoded volume against the input (lossy); all zero for lossless.
struct ErrorStats {
    double rmse = 0;
    double max_abs_error = 0;
    double psnr_db = 0;  // 20 log10((max - min of original) / RMSE); +inf when RMSE = 0
    double snr_db = 0;   // 10 log10(variance of original / MSE); +inf when MSE = 0
    double original_min = 0, original_max = 0, original_variance = 0;
};

struct EncodeStats {
    uint64_t original_bytes = 0;
    uint64_t file_bytes = 0;
    uint64_t detail_slots = 0;     // detail coefficients in the volume (63 per cell)
    double keep_percent = 0;       // lossy: the keep used (chosen, for a quality target)
    uint64_t kept_details = 0;     // stored nonzero details
    // Blocks coded exactly (formats/wvol.md, "Exact blocks"): lossy float blocks with NaN,
    // Inf or |v| > 1e37, constant blocks (so that they decode to their value), and blocks
    // whose coded form would outgrow their voxels (noise);
    // `stored_blocks` of them verbatim. Same count as VolumeInfo::exact_blocks.
    uint64_t exact_blocks = 0;
    uint64_t stored_blocks = 0;
    double threshold = 0;          // weighted-magnitude threshold (lossy)
    // With a scene: blocks hidden from it whose details were dropped (exact blocks keep
    // theirs and are not counted), and the details a normal encode at the same keep would
    // have kept in them (with spend_on_visible, spent on the other blocks instead).
    uint64_t hidden_blocks = 0;
    uint64_t dropped_details = 0;
    // Lossy: cells given all their details, and blocks coded exactly, so that every decoded
    // voxel stays inside the input's range [min, max] and within max_error of it.
    uint64_t limited_cells = 0;
    uint64_t limited_blocks = 0;
    double seconds = 0;
    ErrorStats error;
};

struct Encoded {
    std::vector<uint8_t> bytes;  // a complete .wvol file
    EncodeStats stats;
};

// Lossy float32 input may hold NaN and Inf: the blocks that do are coded exactly, so
// every non-finite voxel comes back bit for bit. No file exceeds the voxels' raw size
// by more than 17 bytes per block plus 32 per chunk plus 136 (232 when the volume has an
// origin or direction other than the default, which makes a minor-1 file; 240 plus the
// scene section's size, 16 bytes per interval plus the text plus 12, rounded up to 8,
// with a scene, which makes minor 2;
// formats/wvol.md). A scene with `lossless` is kInvalidArgument.
Result<Encoded> encode(const VolumeView& volume, const EncodeOptions& options);

// Streaming encode, for volumes larger than memory. The volume is read in z order, a slab
// of whole xy slices at a time, and the file written chunk by chunk: memory holds one
// 16-slice slab (two: the next is read meanwhile), its coefficients and records, 16 bytes
// a block (33 with a scene), and 32 to 80 MB of the threshold's low bits.
//
// A volume's voxels, slab by slab. A lossless encode reads it once; a lossy one twice (the
// input's range, the threshold's first digit and, for the digits it is likely to have,
// its last bits; then the records), with a pass between them over the first layers when
// the likely digits moved there (and over all for spend_on_visible's threshold, after a
// first pass over the blocks' ranges), each pass from z = 0 upward in slabs of 16 slices
// (fewer at the end); the pass between may stop before the end.
class SlabReader {
public:
    virtual ~SlabReader() = default;
    // Slices [z0, z0 + nz) into `out`: nz * dims.x * dims.y voxels, x fastest, native order.
    virtual Status read(uint32_t z0, uint32_t nz, void* out) = 0;
};

// Where a streaming encode writes its file: the chunks at increasing offsets past the
// tables, then the header and tables at offset 0. Every byte of the file is written once.
class FileSink {
public:
    virtual ~FileSink() = default;
    virtual Status write_at(uint64_t offset, const void* data, size_t n) = 0;
};

// The file encode() gives for this volume, byte for byte, read through `reader` and
// written to `sink`. `shape` gives dims, type and geometry; its data pointer is unused.
// Lossless, or lossy at a keep_percent (with max_error, a scene, or both). Quality and size
// targets and a bound without a keep need the whole volume: kUnsupported. The stats are
// encode()'s but for rounding in the error's last digits (sums in another order).
Result<EncodeStats> encode_streaming(const VolumeView& shape, SlabReader& reader, FileSink& sink,
                                     const EncodeOptions& options);

// The collective steps of a streaming encode spread over a group of processes (the tools
// implement them over MPI; the codec knows no MPI). Every member calls each in the same
// order; a failed one fails the encode on every member.
class EncodeGroup {
public:
    virtual ~EncodeGroup() = default;
    virtual int rank() const = 0;
    virtual int size() const = 0;
    // Element-wise over the members, the result on every member.
    virtual Status sum(uint64_t* values, size_t n) = 0;
    virtual Status max(float* values, size_t n) = 0;
    virtual Status min(uint32_t* values, size_t n) = 0;
    // Every member's n values in rank order (size() * n), on every member.
    virtual Status all_gather(const double* values, size_t n, double* all) = 0;
    // The sum of `value` over the members ranked below this one.
    virtual Status exclusive_sum(uint64_t value, uint64_t& below) = 0;
    // Every member's bytes, concatenated in rank order, on rank 0 (empty elsewhere).
    virtual Status gather_bytes(const std::vector<uint8_t>& mine, std::vector<uint8_t>& all) = 0;
};

// encode_streaming spread over `group`: each member reads its share of the layers of
// blocks through its own reader, so that each writes whole chunks, and writes their bytes
// to its sink at their place in the file; rank 0 writes the header and tables last. The
// sinks write into one file (each member's bytes once). The file is encode()'s, byte for
// byte, for any group size; every member returns the same stats.
Result<EncodeStats> encode_streaming(const VolumeView& shape, SlabReader& reader, FileSink& sink,
                                     const EncodeOptions& options, EncodeGroup& group);

// Upper bounds of the memory an encode of `shape` with `options` holds besides its input,
// for a caller choosing between the two (wvol-encode --memory): encode() holds every
// coefficient (4 bytes a voxel), every record and the file; encode_streaming one slab, its
// layer's coefficients and records, 16 bytes a block, 32 a chunk and each thread's chunk
// buffers.
uint64_t encode_memory_bound(const VolumeView& shape, const EncodeOptions& options);
uint64_t encode_streaming_memory_bound(const VolumeView& shape, const EncodeOptions& options);

// Computes ErrorStats of `decoded` against `original` (same dims and type), over the
// voxels whose original is finite; a finite voxel decoded as NaN counts as infinite error.
ErrorStats compare_volumes(const VolumeView& original, const VolumeView& decoded);

// ---------------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------------

struct OpenOptions {
    int threads = 0;                          // for decompressing chunks at open
    uint64_t max_voxels = uint64_t(1) << 34;  // refuse larger headers before allocating
    uint64_t max_file_bytes = uint64_t(1) << 40;
    // Per-cell decoded min-max for cell_min()/cell_max(): one decode pass at open and
    // 8 bytes per cell. Without it those calls return the block's range.
    bool cell_ranges = true;
    // Lazy open, for files whose random-access form does not fit in memory: open() reads
    // and checks only the header and tables (16 bytes a block); a chunk is read, checked
    // against its checksum and expanded when a read first touches it, into a cache of at
    // most cache_bytes of expanded chunks, the least recently used evicted. Every read
    // works as on an eagerly opened volume and gives the same values, from any thread. The
    // cache may exceed cache_bytes by the chunks the threads are reading (each thread keeps
    // its last four) and always holds the newest. cell_ranges does not apply: cell_min()
    // and cell_max() give the block's range. Errors in a chunk are found when it is read:
    // see read_error(). The eager form is faster where it fits.
    bool lazy = false;
    uint64_t cache_bytes = uint64_t(256) << 20;
};

// A lazily opened volume's chunk cache (OpenOptions::lazy); zeros for an eager volume.
struct CacheStats {
    uint64_t capacity = 0;
    uint64_t expansions = 0;  // chunks read and expanded (each miss)
    uint64_t evictions = 0;
    uint64_t resident_bytes = 0, peak_bytes = 0;  // expanded chunks held by the cache
    uint32_t resident_chunks = 0;
};

// A half-open box [x0, x1) x [y0, y1) x [z0, z1), in the coordinates of a level.
struct Box {
    uint32_t x0 = 0, y0 = 0, z0 = 0, x1 = 0, y1 = 0, z1 = 0;
};

struct VolumeInfo {
    int version_major = 0, version_minor = 0;
    Dims dims;
    VoxelType type = VoxelType::kI16;
    // Geometry as in VolumeView (LPS). Origin and direction come from a minor-1 header;
    // files of minor 0 have origin zero and the identity direction.
    double spacing[3] = {1, 1, 1};
    double origin[3] = {0, 0, 0};
    double direction[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    // The scene a minor-2 file was encoded for (EncodeOptions::scene); empty otherwise.
    // Hidden blocks are not marked in the file: recompute them with the same rule from
    // block_min()/block_max() (formats/wvol.md, "Scene").
    std::vector<ValueInterval> scene_visible;
    std::string scene_description;
    bool lossless = false;
    double keep_percent = 0;      // as requested at encode; 0 when lossless
    // The bound on every voxel's error the encoder guaranteed (EncodeOptions::max_error);
    // 0 when it recorded none. Lossless files are exact without one.
    double max_error = 0;
    uint64_t kept_details = 0;
    uint64_t detail_slots = 0;
    Dims block_grid;              // blocks along each axis
    uint64_t blocks = 0;
    uint64_t constant_blocks = 0; // decoded min == max
    uint64_t empty_blocks = 0;    // no detail coefficient at all
    // Blocks whose record is stored verbatim or, in a lossy file, lifting-coded: NaN/Inf
    // in lossy float, or noise cheaper verbatim (formats/wvol.md, "Exact blocks").
    uint64_t exact_blocks = 0;
    // Where the block records' bytes go before zstd: averages (with kind bytes), cell masks
    // and significance bytes, detail values, and stored (verbatim) records.
    struct RecordBytes {
        uint64_t averages = 0, significance = 0, values = 0, stored = 0;
    } record_bytes;
    uint32_t chunks = 0;
    uint64_t file_bytes = 0;
    // The random-access in-memory form; lazily opened, the tables plus the cache's bound.
    uint64_t memory_bytes = 0;
    // Opened lazily (OpenOptions::lazy): the counts that need every record expanded
    // (empty_blocks, exact_blocks, record_bytes) are then zero, and kept_details is the header's.
    bool lazy = false;
    // cell_min() and cell_max() give each cell's own range (OpenOptions::cell_ranges, eager
    // only), else its block's.
    bool cell_ranges = false;
    uint64_t original_bytes = 0;
    double ratio() const { return file_bytes ? double(original_bytes) / double(file_bytes) : 0; }
    double bits_per_voxel() const {
        uint64_t n = dims.count();
        return n ? 8.0 * double(file_bytes) / double(n) : 0;
    }
};

namespace detail { class VolumeImpl; }

class CompressedVolume {
public:
    // Reads, verifies every checksum and offset, and undoes the zstd layer once.
    static Result<CompressedVolume> open(const std::string& path, const OpenOptions& options = {});
    static Result<CompressedVolume> from_bytes(const uint8_t* data, size_t size,
                                               const OpenOptions& options = {});

    const VolumeInfo& info() const;

    // Levels of detail. Level 0 is the voxels. Level 1 is one value per 2^3 group (8^3
    // per block): the level-1 averages. Level 2 is one value per 4^3 cell (4^3 per
    // block): the cell averages. A level decodes only the coefficients it needs. Values
    // are in the volume's type. Lossy: the mean of the decoded values before rounding
    // (integer types then round it to nearest); in a lossy file's exact blocks, the mean of
    // the decoded voxels (NaN if one is NaN), padding at the volume's edge counted as the
    // nearest voxel inside it, as the encoder's edge replication counts it for the other
    // blocks' averages. Lossless: the lifting averages, nested
    // floor means of the voxels (at most 1.5 per level below the mean); for float32 they
    // average the order-preserving integer codes, so they lie between the group's extremes
    // but are not arithmetic means.
    // Coordinates at level l count in units of 2^l voxels; dims_at_level gives the grid.
    Dims dims_at_level(int level) const;

    // The whole volume at `level`, x fastest, native byte order, into `out` of exactly
    // dims_at_level(level).count() * voxel_size(type) bytes.
    Status decode(void* out, size_t out_bytes, int threads = 0, int level = 0) const;

    // An axis-aligned box of any size at `level`, decoded block by block.
    Status region(const Box& box, void* out, size_t out_bytes, int level = 0, int threads = 1) const;

    // Cell (cx, cy, cz) (cell units: 4 voxels) into `out`: 64 values at level 0 (4^3, x
    // fastest), 8 at level 1, 1 at level 2. Cells at the volume's edge include padding.
    // Coordinates must be inside the volume's cell grid, ceil(dim / 4) cells along each axis
    // (a cell wholly in an edge block's padding is outside it); no checks on this hot path.
    void cell(uint32_t cx, uint32_t cy, uint32_t cz, void* out, int level = 0) const;

    // The cells of unit block (bx, by, bz) in `cells` (bit c: the cell at cell_in_block(c),
    // block_grid.h) at level 0, as float, into `out`: the block's 16^3 values, x fastest;
    // the other cells' values are left as they were. Each value is cell()'s, converted to
    // float. For a renderer's bricks: the block is found once, and the cells' records are
    // fetched together instead of one dependent miss after another.
    void cells_as_float(uint32_t bx, uint32_t by, uint32_t bz, uint64_t cells, float* out) const;

    // Unit block (bx, by, bz): 16^3, 8^3 or 4^3 values, x fastest, padding included.
    void block(uint32_t bx, uint32_t by, uint32_t bz, void* out, int level = 0) const;

    // One value, from at most 15 coefficients (8 at level 1, 1 at level 2). Coordinates
    // are at `level` and must be inside dims_at_level(level).
    double voxel(uint32_t x, uint32_t y, uint32_t z, int level = 0) const;

    // Many voxels at once: out[i] = voxel(xyz[3i], xyz[3i+1], xyz[3i+2]), level 0. The
    // same values as voxel(), but it prefetches ahead, so the memory accesses of
    // neighbouring requests overlap instead of queueing behind each other.
    void voxels(const uint32_t* xyz, size_t n, double* out) const;

    // Decoded min and max of block (bx, by, bz), from its header.
    float block_min(uint32_t bx, uint32_t by, uint32_t bz) const;
    float block_max(uint32_t bx, uint32_t by, uint32_t bz) const;
    // Decoded min and max of cell (cx, cy, cz) over its in-volume voxels, without decoding.
    float cell_min(uint32_t cx, uint32_t cy, uint32_t cz) const;
    float cell_max(uint32_t cx, uint32_t cy, uint32_t cz) const;

    // Decodes every block and checks that its min-max header is exact (kCorrupt if not).
    Status verify_headers() const;

    // Lazily opened volumes: the first chunk that could not be read or failed its checks
    // (its voxels then read as zero coefficients, never out of bounds); Ok while none has,
    // and always for an eager volume. decode(), region() and verify_headers() return it.
    Status read_error() const;
    CacheStats cache_stats() const;

private:
    explicit CompressedVolume(std::shared_ptr<const detail::VolumeImpl> impl);
    std::shared_ptr<const detail::VolumeImpl> impl_;
};

// The one validator, shared by `wvol check` and the decode fuzzer: parses, verifies
// checksums and offsets, expands every block record, and checks every min-max header
// against the decoded voxels.
Status validate(const uint8_t* data, size_t size, const OpenOptions& options = {});

}  // namespace wvol
