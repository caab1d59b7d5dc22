/// @file Heap.h
/// @brief Heap set-up for allocation-heavy work: malloc's main heap backed by transparent huge pages.
#pragma once

#include <cstddef>

namespace splinevdb {

/// @brief What useHugePageHeap() set up.
struct HeapSetup {
    bool hugePages = false;  ///< a heap range is advised for transparent huge pages (MADV_HUGEPAGE)
    std::size_t bytes = 0;   ///< size of that range (address space only: pages are touched as allocations use them)
    bool sharedArena = false; ///< every thread allocates from that heap (M_ARENA_MAX 1: at most kSharedArenaThreads hardware threads)
    const char* why = "";    ///< why not, when hugePages is false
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

} // namespace splinevdb
