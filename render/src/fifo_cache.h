// The renderer's cache (internal to wvol_render), after zfp's Cache
// (include/zfp/internal/array/cache.hpp): lookup() finds the line holding a key,
// access() finds it or claims one for it.
//
// Keys are small integers (block numbers, or a block and a level), so a table as long as
// the key space maps each key to its line: a probe is one load, a hit never compares
// keys. Lines are replaced first in, first out: tiles come from the pool as compact
// patches, so consecutive tiles of a thread share most blocks and a line that has aged
// out of a few tiles is seldom wanted again. Each line holds a Line of data on huge
// pages (PageBuffer) and a Tag saying which parts of it are filled; the Tag is reset when
// the line is claimed, the data is not.
//
// A caller that holds pointers into several lines at once (a brick reads up to 27 blocks)
// opens a scope first: lines accessed in the current scope are never claimed for another
// key, else a hit on the oldest line followed by a miss would hand that line over while
// it is still being read. A scope may hold up to lines() - 1 keys; a cache with as many
// lines as keys never claims a held line at all. A cache whose caller never opens a scope
// is plain first in, first out.
#pragma once

#include <algorithm>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "page_buffer.h"

namespace wvol::render::detail {

template <class Line, class Tag>
class FifoCache {
    static_assert(std::is_trivially_copyable_v<Line> && std::is_trivially_default_constructible_v<Line>,
                  "lines live in raw pages");

public:
    // A line for each of min(capacity, keys) keys at a time, for keys 0 .. keys - 1.
    FifoCache(uint64_t keys, uint32_t capacity)
        : line_of_(keys, -1),
          key_in_(std::min<uint64_t>(capacity, keys), -1),
          tags_(key_in_.size()),
          scope_of_(key_in_.size(), 0),
          pages_(key_in_.size() * sizeof(Line)) {}

    uint32_t lines() const { return uint32_t(key_in_.size()); }

    // The line holding `key`, or -1.
    int32_t lookup(uint64_t key) const { return line_of_[key]; }

    struct Access {
        uint32_t line;
        bool claimed;  // the key was not held: its line is new to it, with a reset Tag
    };
    // Lines accessed from here on stay with their keys until the next begin_scope().
    void begin_scope() {
        ++scope_;
        scoped_ = true;
    }

    // The line holding `key`; when none does, the oldest line not used in this scope is
    // taken from its key.
    Access access(uint64_t key) {
        if (line_of_[key] >= 0) {
            const uint32_t l = uint32_t(line_of_[key]);
            scope_of_[l] = scope_;
            return {l, false};
        }
        uint32_t l = next_;
        for (uint32_t tries = 1; scoped_ && scope_of_[l] == scope_ && tries < lines(); ++tries)
            l = (l + 1) % lines();
        next_ = (l + 1) % lines();
        if (key_in_[l] >= 0) line_of_[size_t(key_in_[l])] = -1;
        key_in_[l] = int64_t(key);
        line_of_[key] = int32_t(l);
        tags_[l] = Tag{};
        scope_of_[l] = scope_;
        return {l, true};
    }

    Line& line(uint32_t l) const { return static_cast<Line*>(pages_.get())[l]; }
    Tag& tag(uint32_t l) { return tags_[l]; }
    const Tag& tag(uint32_t l) const { return tags_[l]; }

    // Forgets every key, and starts claiming from line 0 again.
    void clear() {
        for (int64_t& k : key_in_)
            if (k >= 0) line_of_[size_t(k)] = -1, k = -1;
        std::fill(tags_.begin(), tags_.end(), Tag{});
        std::fill(scope_of_.begin(), scope_of_.end(), 0);
        scope_ = 1;
        next_ = 0;
    }

private:
    std::vector<int32_t> line_of_;  // per key: its line, or -1
    std::vector<int64_t> key_in_;   // per line: its key, or -1
    std::vector<Tag> tags_;
    std::vector<uint32_t> scope_of_;  // per line: the last scope that accessed it
    PageBuffer pages_;
    uint32_t next_ = 0;   // the line claimed next
    uint32_t scope_ = 1;  // the current scope (0: no line accessed yet)
    bool scoped_ = false; // whether the caller opens scopes (until then, no line is held)
};

}  // namespace wvol::render::detail
