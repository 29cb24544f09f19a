// The chunk cache of lazily opened volumes (chunk_cache.h).
#include "chunk_cache.h"

#include <unistd.h>
#include <xxhash.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <new>
#include <thread>

#include "check.h"
#include "read_chunks.h"

namespace wvol::detail {
namespace {

class FileSource final : public ByteSource {
public:
    explicit FileSource(int fd) : fd_(fd) {}
    ~FileSource() override { ::close(fd_); }
    Status read(uint64_t offset, size_t n, uint8_t* out) const override {
        size_t got = 0;
        while (got < n) {
            const ssize_t r = ::pread(fd_, out + got, n - got, off_t(offset + got));
            if (r < 0 && errno == EINTR) continue;
            if (r < 0) return Status(ErrorCode::kIo, message("read failed: ", std::strerror(errno)));
            WVOL_ERROR_IF(r == 0, ErrorCode::kTruncated, "file is truncated at byte ", offset + got,
                          " (changed since it was opened?)");
            got += size_t(r);
        }
        return Status::Ok();
    }

private:
    int fd_;
};

class MemorySource final : public ByteSource {
public:
    explicit MemorySource(std::vector<uint8_t> bytes) : bytes_(std::move(bytes)) {}
    Status read(uint64_t offset, size_t n, uint8_t* out) const override {
        WVOL_ERROR_IF(offset > bytes_.size() || n > bytes_.size() - offset, ErrorCode::kTruncated,
                      "read past the end of the bytes");
        if (n) std::memcpy(out, bytes_.data() + offset, n);
        return Status::Ok();
    }

private:
    std::vector<uint8_t> bytes_;
};

std::atomic<uint64_t> next_cache_id{1};

struct DctxFree {
    void operator()(ZSTD_DCtx* d) const { ZSTD_freeDCtx(d); }
};

}  // namespace

std::unique_ptr<ByteSource> file_source(int fd) { return std::make_unique<FileSource>(fd); }
std::unique_ptr<ByteSource> memory_source(std::vector<uint8_t> bytes) {
    return std::make_unique<MemorySource>(std::move(bytes));
}

ChunkCache::ChunkCache(std::unique_ptr<ByteSource> source, FileHeader header, FileTables tables, uint64_t capacity)
    : source_(std::move(source)),
      h_(std::move(header)),
      t_(std::move(tables)),
      capacity_(capacity),
      bpc_(h_.blocks_per_chunk),
      layout_(bpc_),
      id_(next_cache_id.fetch_add(1)),
      shards_(new Shard[kShards]),
      slots_(new Slot[h_.chunk_count]) {
    stats_.capacity = capacity;
}

ChunkCache::ThreadPins& ChunkCache::thread_pins() {
    thread_local ThreadPins pins;
    return pins;
}

const ChunkForm& ChunkCache::pin_slow(uint32_t ci) const {
    std::shared_ptr<const ChunkForm> f;
    Slot& slot = slots_[ci];
    {
        // One thread expands a chunk; the others that want it meanwhile wait for its form
        // (threads decoding neighbouring blocks want the same chunk at the same moment).
        std::unique_lock<std::mutex> lock(shard(ci));
        while (!slot.owner && slot.loading) shards_[ci % kShards].loaded.wait(lock);
        f = slot.owner;
        if (!f) slot.loading = true;
    }
    if (f) {
        slot.stamp.store(clock_.fetch_add(1, std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    } else {
        try {
            f = insert(ci, expand(ci));
        } catch (...) {  // out of memory even for a zero form: the waiters must not hang
            {
                std::lock_guard<std::mutex> lock(shard(ci));
                slot.loading = false;
            }
            shards_[ci % kShards].loaded.notify_all();
            throw;
        }
    }
    ThreadPins& tp = thread_pins();
    Pin& p = tp.pin[tp.next];
    tp.next = (tp.next + 1) % kThreadPins;
    p.owner = id_;
    p.ci = ci;
    p.form = std::move(f);
    return *p.form;
}

// A thread's scratch for one chunk's expansion, reused: only the form is allocated anew.
struct ChunkScratch {
    std::vector<uint8_t> stored;
    std::unique_ptr<ZSTD_DCtx, DctxFree> dctx;
    std::vector<CellEntry> cells;
    std::vector<BlockRef> refs;
    std::vector<uint8_t> code;
};

Status ChunkCache::read_and_expand(uint32_t ci, ChunkForm& f) const {
    const ChunkEntry& c = t_.chunks[ci];
    thread_local ChunkScratch scratch;
    ChunkScratch& sc = scratch;
    const uint64_t b0 = uint64_t(ci) * bpc_, nb = std::min(h_.grid.count(), b0 + bpc_) - b0;
    sc.stored.resize(c.stored);
    WVOL_RETURN_IF_ERROR(source_->read(c.offset, c.stored, sc.stored.data()));
    WVOL_ERROR_IF(XXH64(sc.stored.data(), c.stored, 0) != c.hash, ErrorCode::kChecksumMismatch, "chunk ", ci,
                  " checksum mismatch");
    sc.cells.assign(nb * kCellsPerBlock, CellEntry{});
    sc.refs.assign(nb, BlockRef{});
    sc.code.assign(nb, 0);
    ZSTD_DCtx* dctx = sc.dctx.get();
    ChunkExpansion ex;
    const Status s =
        expand_chunk(sc.stored.data(), h_, t_, ci, dctx, {sc.cells.data(), sc.refs.data(), sc.code.data()}, ex);
    if (dctx != sc.dctx.get()) sc.dctx.reset(dctx);
    // A large scratch buffer (an exact chunk of float blocks) is not kept between reads.
    if (sc.stored.capacity() > (size_t(8) << 20)) std::vector<uint8_t>().swap(sc.stored);
    WVOL_RETURN_IF_ERROR(s);
    // Into the form's one buffer (FormLayout), the payload pointers into its arena.
    f.byte_size = layout_.arena_at + ex.arena.size() * 8;
    f.storage.reset(new std::byte[f.byte_size]());
    uint8_t* base = reinterpret_cast<uint8_t*>(f.storage.get());
    const uint8_t* arena = base + layout_.arena_at;
    auto* blocks = reinterpret_cast<FormBlock*>(base);
    for (size_t i = 0; i < nb; ++i) blocks[i] = {arena + ex.offsets[i] * 8, sc.code[i]};
    std::memcpy(base + layout_.cells_at, sc.cells.data(), nb * kCellsPerBlock * sizeof(CellEntry));
    if (!ex.arena.empty()) std::memcpy(base + layout_.arena_at, ex.arena.data(), ex.arena.size() * 8);
    return Status::Ok();
}

std::shared_ptr<const ChunkForm> ChunkCache::expand(uint32_t ci) const {
    auto f = std::make_shared<ChunkForm>();
    Status s;
    try {
        s = read_and_expand(ci, *f);
    } catch (const std::bad_alloc&) {
        s = Status(ErrorCode::kOutOfMemory, message("out of memory while expanding chunk ", ci));
    }
    if (!s.ok()) {
        // Its blocks read as zero coefficients, so that no read can fault; first_error says why.
        f->byte_size = layout_.arena_at + kArenaPadWords * 8;
        f->storage.reset(new std::byte[f->byte_size]());
        auto* cells = reinterpret_cast<CellEntry*>(f->storage.get() + layout_.cells_at);
        for (uint64_t c = 0; c < bpc_ * kCellsPerBlock; ++c) cells[c].offset = kNoDetails;
        std::lock_guard<std::mutex> lock(mu_);
        if (first_error_.ok()) first_error_ = s;
    }
    return f;
}

std::shared_ptr<const ChunkForm> ChunkCache::insert(uint32_t ci, std::shared_ptr<const ChunkForm> form) const {
    std::lock_guard<std::mutex> lock(mu_);
    Slot& slot = slots_[ci];
    {
        std::lock_guard<std::mutex> slot_lock(shard(ci));
        slot.loading = false;
        slot.owner = form;
    }
    shards_[ci % kShards].loaded.notify_all();
    slot.form.store(form->base(), std::memory_order_seq_cst);
    slot.stamp.store(clock_.fetch_add(1, std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    ++resident_;
    slot.resident = true;
    by_age_.push({slot.stamp.load(std::memory_order_relaxed), ci});
    bytes_ += form->bytes();
    ++stats_.expansions;
    while (bytes_ > capacity_ && resident_ > 1) evict_oldest(ci);
    stats_.peak_bytes = std::max(stats_.peak_bytes, bytes_);
    return form;
}

// Under mu_: the least recently read chunk but `keep` out of the cache, once no unpinned
// read is in it. Reads move stamps without the lock, so by_age_ holds each chunk's stamp as
// it was when pushed: an entry older than its chunk's stamp goes back in with the new one,
// and entries of chunks gone since are dropped; each read costs at most one such push.
void ChunkCache::evict_oldest(uint32_t keep) const {
    std::vector<Age> kept;
    uint32_t victim = 0;
    for (;;) {
        const Age top = by_age_.top();
        by_age_.pop();
        Slot& s = slots_[top.ci];
        if (!s.resident) continue;
        const uint64_t now = s.stamp.load(std::memory_order_relaxed);
        if (top.ci == keep) {
            kept.push_back({now, top.ci});
        } else if (now != top.stamp) {
            by_age_.push({now, top.ci});
        } else {
            victim = top.ci;
            break;
        }
    }
    for (const Age& k : kept) by_age_.push(k);
    Slot& slot = slots_[victim];
    slot.resident = false;
    --resident_;
    slot.form.store(nullptr, std::memory_order_seq_cst);
    while (slot.readers.load(std::memory_order_seq_cst) != 0) std::this_thread::yield();
    std::shared_ptr<const ChunkForm> gone;
    {
        std::lock_guard<std::mutex> slot_lock(shard(victim));
        gone.swap(slot.owner);
    }
    bytes_ -= gone->bytes();
    ++stats_.evictions;
}

Status ChunkCache::first_error() const {
    std::lock_guard<std::mutex> lock(mu_);
    return first_error_;
}

CacheStats ChunkCache::stats() const {
    std::lock_guard<std::mutex> lock(mu_);
    CacheStats s = stats_;
    s.resident_bytes = bytes_;
    s.resident_chunks = resident_;
    return s;
}

}  // namespace wvol::detail
