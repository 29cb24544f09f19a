// Lazily opened volumes (OpenOptions::lazy): only the header and tables are read at open;
// a chunk is read, checked against its checksum and expanded into the random-access form
// (read_chunks.h) when a read first touches one of its blocks, and kept in a cache of at
// most `cache_bytes` of expanded chunks, the least recently used evicted (a read's time is
// the cache's clock, which ticks at each miss and each pin).
//
// Reads of resident chunks take no lock: a read counts itself in the chunk's slot, which
// eviction waits out. A thread that reads one chunk again pins it (shared ownership): its
// last kThreadPins chunks are then read without even the count, and eviction never frees
// them under it. So the cache may exceed its bound by those chunks, at most kThreadPins a
// thread, and always holds at least the newest chunk.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <queue>
#include <utility>
#include <vector>

#include "expand_record.h"
#include "read_tables.h"
#include "volume_impl.h"

namespace wvol::detail {

// A file's bytes, read at any offset from any thread.
class ByteSource {
public:
    virtual ~ByteSource() = default;
    virtual Status read(uint64_t offset, size_t n, uint8_t* out) const = 0;
};
// Reads through pread(2); owns and closes `fd`.
std::unique_ptr<ByteSource> file_source(int fd);
std::unique_ptr<ByteSource> memory_source(std::vector<uint8_t> bytes);

// One chunk's blocks in the random-access form (volume_impl.h), in one buffer, so that a
// read goes from the cache's slot to the entries it wants without another pointer:
//   +0             FormBlock[bpc]       (16 bytes a block: its payload and block_code)
//   +cells_at      CellEntry[64 bpc]    (8 bytes a cell)
//   +arena_at      the payloads, 8-byte words, kArenaPadWords of zeros after them
// bpc places every chunk's parts alike; the last chunk leaves its unused blocks' parts unset.
struct FormBlock {
    const uint8_t* payload;  // into the arena
    uint64_t code;           // block_code, in one cache line with the payload pointer
};
struct FormLayout {
    uint64_t cells_at = 0, arena_at = 0;
    explicit FormLayout(uint64_t bpc = 0)
        : cells_at(bpc * sizeof(FormBlock)), arena_at(cells_at + bpc * kCellsPerBlock * sizeof(CellEntry)) {}
};
struct ChunkForm {
    // Bytes (new'd as such, so that the FormBlock and CellEntry objects live in them).
    std::unique_ptr<std::byte[]> storage;
    uint64_t byte_size = 0;
    const uint8_t* base() const { return reinterpret_cast<const uint8_t*>(storage.get()); }
    uint64_t bytes() const { return byte_size + sizeof(ChunkForm); }
};

class ChunkCache {
public:
    ChunkCache(std::unique_ptr<ByteSource> source, FileHeader header, FileTables tables, uint64_t capacity);

    // fn(BlockData) with block b's entries, valid while fn runs. fn reads that block alone.
    template <class Fn>
    decltype(auto) visit(uint64_t b, Fn&& fn) const {
        const uint32_t ci = uint32_t(b / bpc_);
        const uint64_t i = b - uint64_t(ci) * bpc_;
        ThreadPins& tp = thread_pins();
        for (const Pin& p : tp.pin)
            if (p.owner == id_ && p.ci == ci) {
                touch(ci);
                return fn(entries(p.form->base(), i));
            }
        // Resident: read under the slot's reader count, which eviction waits out (a read
        // that sees the form counted before eviction took it, so eviction sees the count).
        Slot& slot = slots_[ci];
        if (!(tp.free_owner == id_ && tp.free_ci == ci)) {
            slot.readers.fetch_add(1, std::memory_order_seq_cst);
            if (const uint8_t* base = slot.form.load(std::memory_order_seq_cst)) {
                struct Leave {
                    std::atomic<uint32_t>& readers;
                    ~Leave() { readers.fetch_sub(1, std::memory_order_release); }
                } leave{slot.readers};
                tp.free_owner = id_;
                tp.free_ci = ci;
                touch(ci);
                return fn(entries(base, i));
            }
            slot.readers.fetch_sub(1, std::memory_order_release);
        }
        // A miss, or the second read of a chunk in a row: pinned for this thread's next reads.
        return fn(entries(pin_slow(ci).base(), i));
    }
    // The first chunk that could not be read or expanded (its blocks then read as zero
    // coefficients); Ok while there is none.
    Status first_error() const;
    CacheStats stats() const;
    uint64_t blocks_per_chunk() const { return bpc_; }

    static constexpr int kThreadPins = 4;

private:
    struct Pin {
        uint64_t owner = 0;  // the cache's id_: addresses are reused, ids never
        uint32_t ci = 0;
        std::shared_ptr<const ChunkForm> form;
    };
    struct ThreadPins {
        Pin pin[kThreadPins];
        int next = 0;
        uint64_t free_owner = 0;  // the chunk last read without a pin
        uint32_t free_ci = 0;
    };
    // Chunk ci's state; one cache line each, so that threads reading neighbouring chunks
    // do not contend.
    struct alignas(64) Slot {
        std::shared_ptr<const ChunkForm> owner;  // under shard(ci), as is loading
        bool loading = false;  // a thread is expanding it: the others wait for its form
        std::atomic<const uint8_t*> form{nullptr};  // owner's base(), while resident
        std::atomic<uint32_t> readers{0};
        std::atomic<uint64_t> stamp{0};  // clock_ at the last read
        bool resident = false;           // under mu_
    };
    static ThreadPins& thread_pins();
    BlockData entries(const uint8_t* base, uint64_t i) const {
        const FormBlock& block = reinterpret_cast<const FormBlock*>(base)[i];
        const auto* cells = reinterpret_cast<const CellEntry*>(base + layout_.cells_at);
        return {cells + i * kCellsPerBlock, block.payload, uint8_t(block.code)};
    }
    void touch(uint32_t ci) const {
        const uint64_t now = clock_.load(std::memory_order_relaxed);
        std::atomic<uint64_t>& stamp = slots_[ci].stamp;
        if (stamp.load(std::memory_order_relaxed) != now) stamp.store(now, std::memory_order_relaxed);
    }
    const ChunkForm& pin_slow(uint32_t ci) const;
    std::shared_ptr<const ChunkForm> expand(uint32_t ci) const;
    Status read_and_expand(uint32_t ci, ChunkForm& form) const;
    std::shared_ptr<const ChunkForm> insert(uint32_t ci, std::shared_ptr<const ChunkForm> form) const;
    void evict_oldest(uint32_t keep) const;
    struct Shard {
        std::mutex mu;
        std::condition_variable loaded;
    };
    std::mutex& shard(uint32_t ci) const { return shards_[ci % kShards].mu; }

    static constexpr uint32_t kShards = 64;
    const std::unique_ptr<ByteSource> source_;
    const FileHeader h_;
    const FileTables t_;
    const uint64_t capacity_;
    const uint64_t bpc_;
    const FormLayout layout_;
    const uint64_t id_;
    // A chunk's stamp when pushed, oldest first.
    struct Age {
        uint64_t stamp;
        uint32_t ci;
        bool operator>(const Age& o) const { return stamp > o.stamp; }
    };
    // by_age_, resident_, bytes_, stats_, first_error_ and Slot::resident under mu_, taken
    // before a shard.
    mutable std::unique_ptr<Shard[]> shards_;
    mutable std::unique_ptr<Slot[]> slots_;
    mutable std::atomic<uint64_t> clock_{1};
    mutable std::mutex mu_;
    mutable std::priority_queue<Age, std::vector<Age>, std::greater<Age>> by_age_;
    mutable uint32_t resident_ = 0;
    mutable uint64_t bytes_ = 0;
    mutable CacheStats stats_;
    mutable Status first_error_;
};

// fn(BlockData) for block b, from the eager form or through the cache.
template <class Fn>
inline decltype(auto) with_block(const VolumeImpl& vol, uint64_t b, Fn&& fn) {
    if (!vol.lazy) [[likely]]
        return fn(BlockData{vol.cells.data() + b * kCellsPerBlock, vol.blocks[b].payload, vol.block_code[b]});
    return vol.lazy->visit(b, std::forward<Fn>(fn));
}

}  // namespace wvol::detail
