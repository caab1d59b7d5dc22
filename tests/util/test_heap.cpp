// useHugePageHeap(): the heap's allocations land in a range advised for transparent huge pages.
// Process-wide, so this module holds one test (ctest runs each test in its own process).
#include <splinevdb/util/Heap.h>

#include "TestSupport.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

std::string thpMode()
{
    std::ifstream f("/sys/kernel/mm/transparent_hugepage/enabled");
    std::string s;
    std::getline(f, s);
    return s;
}

} // namespace

TEST(Heap, AllocationsLandInTheHugePageRange)
{
    const std::string mode = thpMode();
    const splinevdb::HeapSetup s = splinevdb::useHugePageHeap(std::size_t(256) << 20);
    if (mode.empty() || mode.find("[never]") != std::string::npos) {
        EXPECT_FALSE(s.hugePages);
        GTEST_SKIP() << "transparent huge pages are off here (" << mode << "): " << s.why;
    }
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
    if (!s.hugePages) GTEST_SKIP() << "the sanitizer's allocator replaces glibc malloc: " << s.why;
#endif
    ASSERT_TRUE(s.hugePages) << s.why;
    EXPECT_GE(s.bytes, std::size_t(200) << 20);
    // Blocks like a tree's leaves and a build's scratch, from the main thread (its arena is the
    // main heap).
    std::vector<std::unique_ptr<char[]>> blocks;
    for (int i = 0; i < 64; ++i) {
        blocks.emplace_back(new char[i % 2 ? 2048 : (1 << 20)]);
        blocks.back()[0] = 1;
    }
    // Freed memory is reused, not returned: a block freed and asked for again lies in the range
    // too.
    blocks.pop_back();
    blocks.emplace_back(new char[1 << 20]);
    for (std::size_t i = 0; i < blocks.size(); ++i) {
        const std::string flags = testsupport::vmFlagsOf(blocks[i].get());
        ASSERT_FALSE(flags.empty()) << "no mapping holds a heap block";
        EXPECT_NE(flags.find(" hg"), std::string::npos)
            << "heap block " << i << " at " << (void*)blocks[i].get()
            << " outside the advised range: " << flags;
    }
    // With a shared arena, blocks another thread allocates land in the range as well.
    if (s.sharedArena) {
        std::vector<std::unique_ptr<char[]>> theirs;
        std::thread([&] {
            for (int i = 0; i < 16; ++i) {
                theirs.emplace_back(new char[i % 2 ? 2048 : (1 << 20)]);
                theirs.back()[0] = 1;
            }
        }).join();
        for (std::size_t i = 0; i < theirs.size(); ++i) {
            const std::string flags = testsupport::vmFlagsOf(theirs[i].get());
            EXPECT_NE(flags.find(" hg"), std::string::npos)
                << "another thread's block " << i << " outside the advised range: " << flags;
        }
    } else {
        EXPECT_GT(std::thread::hardware_concurrency(), splinevdb::kSharedArenaThreads);
    }
    // Once per process.
    const splinevdb::HeapSetup again = splinevdb::useHugePageHeap();
    EXPECT_FALSE(again.hugePages);
    EXPECT_STREQ(again.why, "already called");
}
