// zero_alloc.h: an allocator for large arrays that start as zeros without being written: blocks
// come straight from the kernel as fresh pages, which read as zero, and construct() leaves a
// default-constructed float as it is, so resize() writes nothing. Blocks of 8 MiB and more are
// mapped on 2 MiB boundaries and asked for transparent huge pages: a lattice of 80 MB then
// costs 40 page faults instead of 20,000 (on a virtual machine each fault is dear). Smaller
// blocks come from calloc. The lattices of core/volume.h use it. Only new storage starts as
// zeros: resize() within a vector's existing capacity leaves whatever was there, so resize an
// empty vector (or use assign(n, 0) to clear one in use).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>

#include <sys/mman.h>

namespace nephele {

template <class T>
struct ZeroInitAllocator {
    using value_type = T;
    ZeroInitAllocator() = default;
    template <class U>
    ZeroInitAllocator(const ZeroInitAllocator<U>&) noexcept {}

    static constexpr std::size_t kHuge = std::size_t(2) << 20, kMapped = std::size_t(8) << 20;

    T* allocate(std::size_t n) {
        if (n > SIZE_MAX / sizeof(T)) throw std::bad_alloc();
        const std::size_t bytes = n * sizeof(T);
        if (bytes < kMapped) {
            void* p = std::calloc(n, sizeof(T));
            if (!p && n > 0) throw std::bad_alloc();
            return static_cast<T*>(p);
        }
        // Map one huge page more than asked, keep the aligned part, give the rest back.
        const std::size_t size = roundUp(bytes, kHuge);
        void* raw = mmap(nullptr, size + kHuge, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
        if (raw == MAP_FAILED) throw std::bad_alloc();
        const auto base = reinterpret_cast<std::uintptr_t>(raw), aligned = roundUp(base, kHuge);
        if (aligned > base) munmap(raw, aligned - base);
        if (base + kHuge > aligned) munmap(reinterpret_cast<void*>(aligned + size), base + kHuge - aligned);
        void* p = reinterpret_cast<void*>(aligned);
        madvise(p, size, MADV_HUGEPAGE);  // a hint: without huge pages it still works, with 4 KiB pages
        return static_cast<T*>(p);
    }
    void deallocate(T* p, std::size_t n) noexcept {
        const std::size_t bytes = n * sizeof(T);
        if (bytes < kMapped) std::free(p);
        else munmap(p, roundUp(bytes, kHuge));
    }
    // Default construction is default initialisation: the zero the block came with stays, untouched.
    template <class U>
    void construct(U* p) noexcept {
        ::new (static_cast<void*>(p)) U;
    }
    template <class U, class... Args>
    void construct(U* p, Args&&... args) {
        ::new (static_cast<void*>(p)) U(static_cast<Args&&>(args)...);
    }
    static std::size_t roundUp(std::size_t v, std::size_t to) { return (v + to - 1) / to * to; }

    template <class U>
    bool operator==(const ZeroInitAllocator<U>&) const noexcept {
        return true;
    }
};

}  // namespace nephele
