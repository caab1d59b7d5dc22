// LargeBuffer: aligned, writable blocks; large ones are mappings of their own advised for huge
// pages.
#include <splinevdb/util/Heap.h>

#include "TestSupport.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

namespace {} // namespace

TEST(LargeBuffer, SmallAndLargeBlocksAreAlignedAndWritable)
{
    using splinevdb::LargeBuffer;
    for (std::size_t bytes : {std::size_t(0), std::size_t(100), LargeBuffer::kLargeBufferMin - 1,
                              LargeBuffer::kLargeBufferMin, std::size_t(37) << 20}) {
        LargeBuffer b(bytes);
        ASSERT_NE(b.data(), nullptr) << bytes;
        EXPECT_EQ(reinterpret_cast<std::uintptr_t>(b.data()) % 64, 0u) << bytes;
        if (bytes == 0) continue;
        std::memset(b.data(), 0x5a, bytes);
        const unsigned char* c = b.as<unsigned char>();
        EXPECT_EQ(c[0], 0x5a);
        EXPECT_EQ(c[bytes - 1], 0x5a);
        if (bytes >= LargeBuffer::kLargeBufferMin) {
#if defined(__linux__)
            EXPECT_EQ(reinterpret_cast<std::uintptr_t>(b.data()) % (std::uintptr_t(2) << 20), 0u)
                << bytes;
            const std::string flags = testsupport::vmFlagsOf(b.data());
            EXPECT_NE(flags.find(" hg"), std::string::npos)
                << "not advised for huge pages: " << flags;
#endif
        }
    }
}
