// Opening lazily (OpenOptions::lazy, chunk_cache.h): the header and tables read and checked
// as an eager open checks them (read_header.h, read_tables.h), the chunks left in the file.
#include "open_lazy.h"

#include <algorithm>

#include "check.h"
#include "read_chunks.h"
#include "read_header.h"

namespace wvol::detail {
namespace {

// A header larger than this (a later minor's) is not read lazily.
constexpr uint64_t kMaxLazyHeaderBytes = uint64_t(1) << 20;

Status read_prefix(const ByteSource& src, uint64_t file_size, uint64_t n, std::vector<uint8_t>& prefix) {
    n = std::min(n, file_size);
    const size_t have = prefix.size();
    if (n <= have) return Status::Ok();
    prefix.resize(size_t(n));
    return src.read(have, size_t(n - have), prefix.data() + have);
}

}  // namespace

Result<std::shared_ptr<VolumeImpl>> open_lazy(std::unique_ptr<ByteSource> src, uint64_t size,
                                              const OpenOptions& opt) {
    WVOL_ERROR_IF(size > opt.max_file_bytes, ErrorCode::kTooLarge, "file is larger than the limit");
    // The fixed header first, then as much as its header_size says, then the tables: each
    // read is bounded by what the bytes before it were checked to claim.
    std::vector<uint8_t> prefix;
    WVOL_RETURN_IF_ERROR(read_prefix(*src, size, kHeaderBytes + kChecksumBytes, prefix));
    if (prefix.size() >= hdr::kHeaderSize + 4) {
        const uint64_t header_size = get_u32(prefix.data() + hdr::kHeaderSize);
        WVOL_ERROR_IF(header_size > kMaxLazyHeaderBytes, ErrorCode::kUnsupported, "header of ", header_size,
                      " bytes is larger than a lazy open reads");
        WVOL_RETURN_IF_ERROR(read_prefix(*src, size, header_size, prefix));
    }
    auto header = read_header(prefix.data(), size, opt);
    if (!header.ok()) return header.status();
    const FileHeader& h = *header;
    const uint64_t tables_end = h.header_size + h.grid.count() * kIndexEntryBytes +
                                uint64_t(h.chunk_count) * kChunkEntryBytes + kChecksumBytes;
    WVOL_RETURN_IF_ERROR(read_prefix(*src, size, tables_end, prefix));
    auto tables = read_tables(prefix.data(), size, h);
    if (!tables.ok()) return tables.status();
    std::vector<uint8_t>().swap(prefix);

    std::shared_ptr<VolumeImpl> vol = new_volume(h, *tables, false);
    VolumeInfo& info = vol->info;
    const uint64_t nblocks = vol->grid.count();
    for (uint64_t b = 0; b < nblocks; ++b) info.constant_blocks += vol->block_min[b] == vol->block_max[b];
    info.lazy = true;
    info.chunks = h.chunk_count;
    info.file_bytes = size;
    info.original_bytes = info.dims.count() * voxel_size(info.type);
    info.memory_bytes = nblocks * (kIndexEntryBytes + 8) + uint64_t(h.chunk_count) * 64 + opt.cache_bytes;
    vol->lazy = std::make_shared<ChunkCache>(std::move(src), h, std::move(*tables), opt.cache_bytes);
    return vol;
}

}  // namespace wvol::detail
