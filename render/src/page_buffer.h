// Scratch memory for the renderer's caches (internal to wvol_render), on huge pages
// where the kernel allows: a render touches tens of MB per thread, and on a VM each
// 4 KiB page fault costs microseconds and serializes the threads on the address-space
// lock.
#pragma once

#include <cstddef>

namespace wvol::render::detail {

class PageBuffer {
public:
    // At least `bytes`, aligned to 2 MiB; throws std::bad_alloc.
    explicit PageBuffer(size_t bytes);
    ~PageBuffer();
    PageBuffer(const PageBuffer&) = delete;
    PageBuffer& operator=(const PageBuffer&) = delete;
    void* get() const { return p_; }

private:
    void* p_ = nullptr;
    size_t bytes_ = 0;
};

}  // namespace wvol::render::detail
