// Large scratch arrays backed by transparent huge pages where the kernel offers them.
// On the VMs we measure on, 4 KiB page faults on a fresh 256 MB array cost more than
// the transform itself; 2 MiB pages cut them 512-fold. Memory arrives zeroed.
// Below one huge page the heap serves instead: a huge page cannot back such an array
// anyway, a small volume's encode or open then costs no mmap/munmap pair (each unmap a
// TLB flush), and AddressSanitizer sees heap arrays' bounds, where it cannot see a mapping's.
#pragma once

#include <sys/mman.h>

#include <cstddef>
#include <cstdlib>
#include <new>
#include <utility>

namespace wvol::detail {

template <class T>
class HugeBuffer {
public:
    HugeBuffer() = default;
    explicit HugeBuffer(size_t n) : n_(n) {
        if (!n) return;
        bytes_ = n * sizeof(T);
        if (bytes_ < kHugePage) {
            p_ = static_cast<T*>(std::calloc(n, sizeof(T)));
            if (!p_) throw std::bad_alloc();
            return;
        }
        void* p = mmap(nullptr, bytes_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
        if (p == MAP_FAILED) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
        madvise(p, bytes_, MADV_HUGEPAGE);
#endif
        p_ = static_cast<T*>(p);
    }
    ~HugeBuffer() {
        if (!p_) return;
        if (bytes_ < kHugePage)
            std::free(p_);
        else
            munmap(p_, bytes_);
    }
    HugeBuffer(const HugeBuffer&) = delete;
    HugeBuffer& operator=(const HugeBuffer&) = delete;
    HugeBuffer(HugeBuffer&& o) noexcept { swap(o); }
    HugeBuffer& operator=(HugeBuffer&& o) noexcept {
        swap(o);
        return *this;
    }
    T* data() { return p_; }
    const T* data() const { return p_; }
    size_t size() const { return n_; }
    T& operator[](size_t i) { return p_[i]; }
    const T& operator[](size_t i) const { return p_[i]; }

private:
    static constexpr size_t kHugePage = size_t(2) << 20;
    void swap(HugeBuffer& o) noexcept {
        std::swap(p_, o.p_);
        std::swap(n_, o.n_);
        std::swap(bytes_, o.bytes_);
    }
    T* p_ = nullptr;
    size_t n_ = 0, bytes_ = 0;
};

}  // namespace wvol::detail
