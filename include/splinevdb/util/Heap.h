/// @file Heap.h
/// @brief Heap set-up for allocation-heavy work: malloc's main heap backed by transparent huge
/// pages.
/// @par Example
/// @code
/// int main() {
///     splinevdb::useHugePageHeap();              // first thing, before the heap fills
///     splinevdb::LargeBuffer buf(256u << 20);    // a mapping of its own, on huge pages
///     float* values = buf.as<float>();
/// }
/// @endcode
#pragma once

#include <cstddef>

namespace splinevdb {

/// @brief What useHugePageHeap() set up.
struct HeapSetup {
    bool hugePages = false; ///< a heap range is advised for transparent huge pages (MADV_HUGEPAGE)
    /// size of that range (address space only: pages are touched as allocations use them)
    std::size_t bytes = 0;
    bool sharedArena = false; ///< every thread allocates from that heap (M_ARENA_MAX 1: at most
                              ///< kSharedArenaThreads hardware threads)
    const char* why = "";     ///< why not, when hugePages is false
};

/// @brief Hardware threads up to which useHugePageHeap() makes all threads share the main heap.
constexpr unsigned kSharedArenaThreads = 8;

/// @brief Makes glibc malloc's main heap reserved ahead (@a reserveBytes of address space) and
/// advised for transparent huge pages, and keeps freed memory for reuse instead of returning
/// it to the system.
///
/// A tree build touches its memory once, leaf by leaf: with 4 KiB pages that is a page fault
/// per 4 KiB, which costs more than the arithmetic on it (a 256^3 level-set render takes about
/// 45 000 faults; with the main heap on huge pages about 16 000). It is the main-heap part of
/// glibc's `GLIBC_TUNABLES=glibc.malloc.hugetlb=1`, set up from inside the process. Threads'
/// own arenas would keep 4 KiB pages, so on machines with up to kSharedArenaThreads hardware
/// threads all threads share the main heap (mallopt(M_ARENA_MAX, 1)); on more, glibc's
/// per-thread arenas stay. Call it first in main(), before other threads start; once per process.
/// Does nothing (and says why) without glibc, without transparent huge pages (mode "never"),
/// or when the heap cannot grow. The memory a process frees is not returned until it exits:
/// meant for tools that run one job, not for long-lived processes.
HeapSetup useHugePageHeap(std::size_t reserveBytes = std::size_t(1) << 30);

/// @brief An uninitialised block for a large, short-lived array (e.g. per-call scratch or a result
/// handed to numpy), on transparent huge pages when it can be.
/// @details From @a kLargeBufferMin bytes on Linux, the block is its own anonymous mapping, 2 MiB
/// aligned and advised MADV_HUGEPAGE: the first touch then faults once per 2 MiB instead of once
/// per 4 KiB, which dominated filling fresh arrays of tens of MB (each call maps new memory, as
/// malloc returns such blocks to the system). Smaller blocks, and systems without it, use operator
/// new.
class LargeBuffer
{
public:
    /// @brief Size from which a LargeBuffer is a mapping of its own.
    static constexpr std::size_t kLargeBufferMin = std::size_t(4) << 20;
    /// @brief Allocates @a bytes (throws std::bad_alloc when it cannot).
    explicit LargeBuffer(std::size_t bytes);
    ~LargeBuffer();
    LargeBuffer(const LargeBuffer&) = delete;
    LargeBuffer& operator=(const LargeBuffer&) = delete;
    /// @brief The block, aligned to at least 64 bytes.
    void* data() const { return mData; }
    /// @brief The block as an array of T.
    template <typename T> T* as() const { return static_cast<T*>(mData); }

private:
    void* mData = nullptr;
    void* mMap = nullptr;      ///< the mapping (null when from operator new)
    std::size_t mMapBytes = 0; ///< its length
};

} // namespace splinevdb
