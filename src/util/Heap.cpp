#include <splinevdb/util/Heap.h>

#include <algorithm>
#include <new>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>

#if defined(__GLIBC__) && defined(__linux__)
#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace splinevdb {

HeapSetup useHugePageHeap(std::size_t reserveBytes)
{
    HeapSetup out;
#if defined(__GLIBC__) && defined(__linux__) && defined(MADV_HUGEPAGE) && defined(M_TOP_PAD)
    static bool called = false;
    if (called) {
        out.why = "already called";
        return out;
    }
    called = true;
    {
        std::ifstream f("/sys/kernel/mm/transparent_hugepage/enabled");
        std::string mode;
        std::getline(f, mode);
        if (!f || mode.find("[never]") != std::string::npos) {
            out.why = "transparent huge pages are off";
            return out;
        }
    }
    constexpr std::uintptr_t kHuge = std::uintptr_t(2) << 20;
    // The main arena (grown by brk) gets the advised range. On up to kSharedArenaThreads
    // hardware threads every thread allocates from it (M_ARENA_MAX 1): the threads' own arenas
    // are mmap'd heaps on 4 KiB pages. A 2-core render of the 256^3 sphere took 14.1-16.3k page
    // faults and 0.83-0.87 s with them, 5.6-6.0k faults and 0.77-0.84 s without (alternating
    // runs; the smoke: 0.84-0.85 against 0.78-0.81 s). On more cores glibc's own arenas stay:
    // the one arena's lock would serialise their allocations, and that was not measured here.
    if (std::thread::hardware_concurrency() <= kSharedArenaThreads) {
        mallopt(M_ARENA_MAX, 1);
        out.sharedArena = true;
    }
    // Blocks up to the largest mmap
    // threshold glibc allows (32 MiB) come from the heap; freed memory stays for reuse (no
    // trimming).
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, int(~0u >> 1));
    // Grow the heap once by the reserve: the next extension adds M_TOP_PAD beyond the request.
    mallopt(M_TOP_PAD, int(std::min<std::size_t>(reserveBytes, std::size_t(~0u >> 1))));
    const struct mallinfo2 mi = mallinfo2();
    // larger than the top chunk: extends the heap
    void* p = std::malloc(mi.keepcost + (std::size_t(1) << 16));
    void* end = sbrk(0);
    mallopt(M_TOP_PAD, 128 * 1024); // glibc's default again (mallopt(3))
    if (!p || end == reinterpret_cast<void*>(-1)) {
        std::free(p);
        out.why = "the heap could not grow";
        return out;
    }
    // From the page holding the block (the kernel backs the 2 MiB-aligned spans inside the
    // advised range with huge pages) to the new break.
    const std::uintptr_t page = std::uintptr_t(sysconf(_SC_PAGESIZE));
    const std::uintptr_t lo = reinterpret_cast<std::uintptr_t>(p) & ~(page - 1);
    const std::uintptr_t hi = reinterpret_cast<std::uintptr_t>(end) & ~(page - 1);
    std::free(p);
    if (hi <= lo || hi - lo < kHuge) {
        out.why = "the heap did not grow by the reserve (mmap used instead)";
        return out;
    }
    if (madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE) != 0) {
        out.why = "madvise(MADV_HUGEPAGE) failed";
        return out;
    }
    out.hugePages = true;
    out.bytes = std::size_t(hi - lo);
#else
    (void)reserveBytes;
    out.why = "not built with glibc on Linux";
#endif
    return out;
}

LargeBuffer::LargeBuffer(std::size_t bytes)
{
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (bytes >= kLargeBufferMin) {
        constexpr std::size_t kHuge = std::size_t(2) << 20;
        const std::size_t len = (bytes + 2 * kHuge - 1) / kHuge * kHuge; // room to align the start
        void* m = mmap(nullptr, len, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
        if (m != MAP_FAILED) {
            const std::uintptr_t start =
                (reinterpret_cast<std::uintptr_t>(m) + kHuge - 1) & ~std::uintptr_t(kHuge - 1);
            // advice only: may be refused
            madvise(reinterpret_cast<void*>(start), bytes, MADV_HUGEPAGE);
            mMap = m;
            mMapBytes = len;
            mData = reinterpret_cast<void*>(start);
            return;
        }
    }
#endif
    mData = ::operator new(bytes, std::align_val_t(64));
}

LargeBuffer::~LargeBuffer()
{
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (mMap) {
        munmap(mMap, mMapBytes);
        return;
    }
#endif
    ::operator delete(mData, std::align_val_t(64));
}

} // namespace splinevdb
