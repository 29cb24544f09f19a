#include "page_buffer.h"

#include <cstdlib>
#include <new>
#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace wvol::render::detail {

PageBuffer::PageBuffer(size_t bytes) {
    constexpr size_t kHuge = size_t(2) << 20;
    bytes_ = (bytes + kHuge - 1) / kHuge * kHuge;
    p_ = std::aligned_alloc(kHuge, bytes_);
    if (!p_) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    madvise(p_, bytes_, MADV_HUGEPAGE);
#endif
}

PageBuffer::~PageBuffer() { std::free(p_); }

}  // namespace wvol::render::detail
