// Reader: opening a .wvol file eagerly (wvol.h, CompressedVolume::open and from_bytes; the
// lazy open is open_lazy.h's). The file is validated completely before it is used: the header (read_header.h), the tables and every
// checksum (read_tables.h); then the zstd layer is undone once, chunk by chunk in
// parallel, each record expanded into the random-access form (expand_record.h), and the
// chunks' payloads gathered into one buffer (volume_impl.h).
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zstd.h>

#include <algorithm>
#include <limits>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <new>

#include "block_decode.h"
#include "check.h"
#include "dispatch.h"
#include "open_lazy.h"
#include "read_chunks.h"
#include "parallel.h"
#include "read_header.h"
#include "read_tables.h"
#include "volume_impl.h"
#include "wvol/wvol.h"

namespace wvol {
namespace {

using namespace detail;

// Every chunk, in parallel. One status per chunk, so the error reported is the first
// chunk's whatever the timing.
Status expand_chunks(const uint8_t* data, const FileHeader& h, const FileTables& t, int workers,
                     VolumeImpl& vol, std::vector<ChunkExpansion>& chunks) {
    const uint32_t nchunks = h.chunk_count;
    chunks.resize(nchunks);
    std::vector<Status> status(nchunks);
    std::vector<ZSTD_DCtx*> dctx(size_t(workers), nullptr);
    // Out of memory in a worker is only flagged there: under an address-space limit a new
    // thread may get no malloc arena at all, so building the message there would throw again.
    std::vector<uint8_t> out_of_memory(nchunks, 0);
    parallel_for(nchunks, workers, 1, [&](uint64_t ci, int w) {
        const uint64_t b0 = ci * h.blocks_per_chunk;
        const ChunkTarget target{vol.cells.data() + b0 * kCellsPerBlock, vol.blocks.data() + b0,
                                 vol.block_code.data() + b0};
        try {
            status[ci] = expand_chunk(data + t.chunks[ci].offset, h, t, ci, dctx[size_t(w)], target, chunks[ci]);
        } catch (const std::bad_alloc&) {
            out_of_memory[ci] = 1;
        }
    });
    for (auto* d : dctx) ZSTD_freeDCtx(d);
    for (uint32_t ci = 0; ci < nchunks; ++ci) {
        WVOL_ERROR_IF(out_of_memory[ci], ErrorCode::kOutOfMemory, "out of memory while expanding chunk ", ci);
        if (!status[ci].ok()) return status[ci];
    }
    return Status::Ok();
}

// The chunks' payloads into one huge-page buffer, the blocks pointed at them, and their
// record statistics summed into info. Returns the coded values, which kept_details counts.
uint64_t gather_payloads(uint32_t blocks_per_chunk, std::vector<ChunkExpansion>& chunks, VolumeImpl& vol) {
    uint64_t values = 0, words = 0;
    for (const ChunkExpansion& c : chunks) words += c.arena.size();
    vol.payloads = HugeBuffer<uint64_t>(words);
    VolumeInfo& info = vol.info;
    uint64_t word = 0;
    for (size_t ci = 0; ci < chunks.size(); ++ci) {
        ChunkExpansion& c = chunks[ci];
        values += c.values;
        info.record_bytes.averages += c.bytes.averages;
        info.record_bytes.significance += c.bytes.significance;
        info.record_bytes.values += c.bytes.values;
        info.record_bytes.stored += c.bytes.stored;
        info.exact_blocks += c.bytes.exact_blocks;
        if (!c.arena.empty()) std::memcpy(vol.payloads.data() + word, c.arena.data(), c.arena.size() * 8);
        const uint64_t b0 = uint64_t(ci) * blocks_per_chunk;
        for (size_t i = 0; i < c.offsets.size(); ++i)
            vol.blocks[b0 + i].payload =
                reinterpret_cast<const uint8_t*>(vol.payloads.data() + word + c.offsets[i]);
        word += c.arena.size();
        std::vector<uint64_t>().swap(c.arena);
    }
    return values;
}

// The statistics of VolumeInfo that need the expanded blocks, and the sizes.
void count_blocks(VolumeImpl& vol, size_t file_bytes) {
    VolumeInfo& info = vol.info;
    const uint64_t nblocks = vol.grid.count();
    for (uint64_t b = 0; b < nblocks; ++b) {
        info.constant_blocks += vol.block_min[b] == vol.block_max[b];
        info.empty_blocks += vol.blocks[b].cell_mask == 0;
    }
    info.file_bytes = file_bytes;
    info.original_bytes = info.dims.count() * voxel_size(info.type);
    info.memory_bytes =
        vol.payloads.size() * 8 + nblocks * (sizeof(BlockRef) + 1 + 8 + kCellsPerBlock * sizeof(CellEntry));
}

Result<std::shared_ptr<VolumeImpl>> parse(const uint8_t* data, size_t size, const OpenOptions& opt) {
    auto header = read_header(data, size, opt);
    if (!header.ok()) return header.status();
    const FileHeader& h = *header;
    auto tables = read_tables(data, size, h);
    if (!tables.ok()) return tables.status();
    const int workers = resolve_threads(opt.threads);
    std::shared_ptr<VolumeImpl> vol = new_volume(h, *tables, true);
    WVOL_RETURN_IF_ERROR(verify_chunk_checksums(data, tables->chunks, workers));
    std::vector<ChunkExpansion> chunks;
    WVOL_RETURN_IF_ERROR(expand_chunks(data, h, *tables, workers, *vol, chunks));
    const uint64_t values = gather_payloads(h.blocks_per_chunk, chunks, *vol);
    WVOL_CORRUPT_IF(values != h.kept_details, "stored details do not match the header's count");
    vol->info.chunks = h.chunk_count;
    count_blocks(*vol, size);
    return vol;
}

// Per-cell decoded min and max over in-volume voxels, from one decode.
template <class T>
void compute_cell_ranges(VolumeImpl& vol, int threads) {
    vol.cell_min.assign(vol.cells.size(), INFINITY);
    vol.cell_max.assign(vol.cells.size(), -INFINITY);
    for_each_decoded_block<T>(vol, threads, [&](uint64_t b, const T* buf, const Dims& ext) {
        for (uint32_t c = 0; c < kCellsPerBlock; ++c) {
            const GridCoord k = cell_in_block(c);
            const uint32_t cx = kCellEdge * k.x, cy = kCellEdge * k.y, cz = kCellEdge * k.z;
            block_range(buf, cx, std::min(cx + 4, ext.x), cy, std::min(cy + 4, ext.y), cz,
                        std::min(cz + 4, ext.z), vol.cell_min[b * kCellsPerBlock + c],
                        vol.cell_max[b * kCellsPerBlock + c]);
        }
    });
}

struct OpenFile {
    int fd = -1;
    uint64_t size = 0;
};

// A regular file of at most max_bytes, open for reading.
Result<OpenFile> open_regular_file(const std::string& path, uint64_t max_bytes) {
    int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return Status(ErrorCode::kIo, std::string("cannot open: ") + std::strerror(errno));
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        ::close(fd);
        return Status(ErrorCode::kIo, "not a regular file");
    }
    if (uint64_t(st.st_size) > max_bytes) {
        ::close(fd);
        return Status(ErrorCode::kTooLarge, "file is larger than the limit");
    }
    return OpenFile{fd, uint64_t(st.st_size)};
}

Result<std::vector<uint8_t>> read_whole_file(const std::string& path, uint64_t max_bytes) {
    auto file = open_regular_file(path, max_bytes);
    if (!file.ok()) return file.status();
    const int fd = file->fd;
    std::vector<uint8_t> buf;
    try {
        buf.resize(size_t(file->size));
    } catch (const std::bad_alloc&) {
        ::close(fd);
        return Status(ErrorCode::kOutOfMemory, "cannot allocate memory for the file");
    }
    size_t got = 0;
    while (got < buf.size()) {
        ssize_t n = ::read(fd, buf.data() + got, buf.size() - got);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) {
            int e = errno;
            ::close(fd);
            return Status(ErrorCode::kIo, std::string("read failed: ") + std::strerror(e));
        }
        if (n == 0) break;
        got += size_t(n);
    }
    ::close(fd);
    buf.resize(got);
    return buf;
}

}  // namespace

CompressedVolume::CompressedVolume(std::shared_ptr<const detail::VolumeImpl> impl) : impl_(std::move(impl)) {}

Result<CompressedVolume> CompressedVolume::from_bytes(const uint8_t* data, size_t size,
                                                      const OpenOptions& options) {
    try {
        if (options.lazy) {
            auto impl = open_lazy(memory_source(std::vector<uint8_t>(data, data + size)), size, options);
            if (!impl.ok()) return impl.status();
            return CompressedVolume(std::move(impl).value());
        }
        auto impl = parse(data, size, options);
        if (!impl.ok()) return impl.status();
        std::shared_ptr<VolumeImpl> v = std::move(impl).value();
        if (options.cell_ranges) {
            by_type(v->info.type, [&](auto tag) { compute_cell_ranges<decltype(tag)>(*v, options.threads); });
            v->info.memory_bytes += v->cells.size() * 2 * sizeof(float);
            v->info.cell_ranges = true;
        }
        return CompressedVolume(std::move(v));
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "out of memory while opening");
    }
}

Result<CompressedVolume> CompressedVolume::open(const std::string& path, const OpenOptions& options) {
    if (options.lazy) {
        try {
            auto file = open_regular_file(path, options.max_file_bytes);
            if (!file.ok()) return file.status();
            auto impl = open_lazy(file_source(file->fd), file->size, options);
            if (!impl.ok()) return impl.status();
            return CompressedVolume(std::move(impl).value());
        } catch (const std::bad_alloc&) {
            return Status(ErrorCode::kOutOfMemory, "out of memory while opening");
        }
    }
    auto bytes = read_whole_file(path, options.max_file_bytes);
    if (!bytes.ok()) return bytes.status();
    return from_bytes(bytes->data(), bytes->size(), options);
}

}  // namespace wvol
