// The .vdb structure walk (src/io/VdbStructure.cpp) that readVdbFile runs before OpenVDB reads
// a file rejects the corruptions OpenVDB 10 would overrun, with errors that name the file and
// the problem. (test_vdb_structure_types.cpp: it accepts every layout OpenVDB writes.)
#include <splinevdb/util/Error.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/write/GridFile.h>
#include <splinevdb/pipeline/GridInfo.h>

#include "TestSupport.h"
#include "VdbTestGrids.h"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

using namespace splinevdb;
using testsupport::contains;
using testsupport::errorOf;
using vdbtestgrids::featureGrid;

namespace {

/// The error readVdbFile gives for a file of @a bytes written to @a path.
std::string errorReading(const std::string& path, const std::string& bytes)
{
    std::ofstream(path, std::ios::binary) << bytes;
    return errorOf([&] { readVdbFile(path); });
}

template <typename T> T at(const std::string& b, std::size_t pos)
{
    T v;
    std::memcpy(&v, b.data() + pos, sizeof(T));
    return v;
}

template <typename T> void put(std::string& b, std::size_t pos, T v)
{
    std::memcpy(&b[pos], &v, sizeof(T));
}

/// The position of the first occurrence of @a needle in @a b, failing the test when absent.
std::size_t find(const std::string& b, const std::string& needle, std::size_t from = 0)
{
    const std::size_t p = b.find(needle, from);
    EXPECT_NE(p, std::string::npos) << "pattern not found in the file";
    return p;
}

} // namespace

/// Found by fuzz_vdb: a block whose negative ("stored uncompressed") size exceeds its node made
/// OpenVDB 10's bloscFromStream and unzipFromStream copy past the node's buffer (a heap overflow).
TEST(VdbStructure, RejectsStoredBlocksLargerThanTheirNode)
{
    initialize();
    const std::string dir = testsupport::tempDir("vdbstructure_blocks");
    // Random int32 values in a full leaf: zlib cannot shrink them, so the leaf is stored as a
    // block of size -2048.
    std::mt19937 rng(1);
    auto g = openvdb::Int32Grid::create(0);
    g->setName("noise");
    auto acc = g->getAccessor();
    for (int k = 0; k < 8; ++k)
        for (int j = 0; j < 8; ++j)
            for (int i = 0; i < 8; ++i) acc.setValue(openvdb::Coord(i, j, k), std::int32_t(rng()));
    const std::string path = dir + "/zip.vdb";
    writeGridsAtomic(path, {g}, openvdb::MetaMap(), openvdb::io::COMPRESS_ZIP);
    ASSERT_NO_THROW(readVdbFile(path));
    std::string b = testsupport::readFile(path);
    std::string needle(8, '\0');
    put<std::int64_t>(needle, 0, -2048);
    const std::size_t p = find(b, needle);
    ASSERT_NE(p, std::string::npos);
    for (const std::int64_t lie : {std::int64_t(-4096), std::int64_t(-1024), INT64_MIN}) {
        put<std::int64_t>(b, p, lie);
        const std::string m = errorReading(dir + "/bad.vdb", b);
        EXPECT_TRUE(contains(m, "bad.vdb") && contains(m, "uncompressed bytes, expected 2048"))
            << m;
    }
}

TEST(VdbStructure, RejectsBloscHeadersThatOverstateTheirBlock)
{
    initialize();
    const std::string dir = testsupport::tempDir("vdbstructure_blosc");
    auto g = featureGrid<openvdb::FloatGrid>("density");
    const std::string path = dir + "/blosc.vdb";
    writeGridsAtomic(path, {g}, openvdb::MetaMap(), openvdb::io::COMPRESS_BLOSC);
    ASSERT_NO_THROW(readVdbFile(path));
    const std::string good = testsupport::readFile(path);
    // The full leaf's block: int64 size n, then a blosc header with nbytes 2048 and cbytes n.
    std::size_t p = std::string::npos;
    for (std::size_t q = 0; q + 24 <= good.size(); ++q) {
        const std::int64_t n = at<std::int64_t>(good, q);
        if (n >= 16 && n < 4096 && at<std::uint32_t>(good, q + 12) == 2048
            && at<std::uint32_t>(good, q + 20) == n) {
            p = q;
            break;
        }
    }
    ASSERT_NE(p, std::string::npos) << "no blosc block of a full leaf found";
    const std::int64_t n = at<std::int64_t>(good, p);
    {
        std::string b = good;
        put<std::uint32_t>(b, p + 20, std::uint32_t(n + 64)); // cbytes past the block
        const std::string m = errorReading(dir + "/bad.vdb", b);
        EXPECT_TRUE(contains(m, "blosc header claims")) << m;
    }
    {
        std::string b = good;
        put<std::uint32_t>(b, p + 12, 4096); // more bytes than the leaf holds
        const std::string m = errorReading(dir + "/bad.vdb", b);
        EXPECT_TRUE(contains(m, "blosc block of 4096 bytes, expected 2048")) << m;
    }
    {
        std::string b = good;
        put<std::int64_t>(b, p, 8); // shorter than blosc's own header
        const std::string m = errorReading(dir + "/bad.vdb", b);
        EXPECT_TRUE(contains(m, "8-byte blosc block")) << m;
    }
}

TEST(VdbStructure, RejectsRepeatedAndMisalignedRootOrigins)
{
    initialize();
    const std::string dir = testsupport::tempDir("vdbstructure_root");
    auto g = openvdb::FloatGrid::create(0.0f);
    g->setName("density");
    g->tree().setValue(openvdb::Coord(1, 1, 1), 1.0f);
    g->tree().setValue(openvdb::Coord(4100, 5, 5), 2.0f);
    const std::string path = dir + "/two.vdb";
    // no block bytes to match the key
    writeGridsAtomic(path, {g}, openvdb::MetaMap(), openvdb::io::COMPRESS_NONE);
    const std::string good = testsupport::readFile(path);
    std::string key(12, '\0');
    put<std::int32_t>(key, 0, 4096);
    const std::size_t p = find(good, key);
    ASSERT_NE(p, std::string::npos);
    {
        std::string b = good;
        put<std::int32_t>(b, p, 0);
        const std::string m = errorReading(dir + "/dup.vdb", b);
        EXPECT_TRUE(contains(m, "two nodes at origin (0, 0, 0)")) << m;
    }
    {
        std::string b = good;
        put<std::int32_t>(b, p, 4097);
        const std::string m = errorReading(dir + "/odd.vdb", b);
        EXPECT_TRUE(contains(m, "(4097, 0, 0) is not a multiple of 4096")) << m;
    }
}

TEST(VdbStructure, RejectsCorruptDelayedLoadAndHalfFloatMetadata)
{
    initialize();
    const std::string dir = testsupport::tempDir("vdbstructure_meta");
    auto g = featureGrid<openvdb::FloatGrid>("density");
    g->setSaveFloatAsHalf(true);
    const std::string path = dir + "/half.vdb";
    writeGridsAtomic(path, {g}, openvdb::MetaMap());
    const std::string good = testsupport::readFile(path);
    {
        // io::DelayedLoadMetadata: type name, u32 size, then u32 leaf count.
        std::string b = good;
        const std::size_t p = find(b, "__delayedload");
        ASSERT_NE(p, std::string::npos);
        put<std::uint32_t>(b, p + 13 + 4, 0x7ffffff0u);
        const std::string m = errorReading(dir + "/dl.vdb", b);
        EXPECT_TRUE(contains(m, "declares 2147483632 leaves")) << m;
    }
    {
        // The half-float flag says full floats while the type says half.
        std::string b = good;
        const std::string name = openvdb::GridBase::META_SAVE_HALF_FLOAT;
        const std::size_t p = find(b, name);
        ASSERT_NE(p, std::string::npos);
        ASSERT_EQ(b.substr(p + name.size(), 8), std::string("\x04\0\0\0bool", 8));
        b[p + name.size() + 12] = 0;
        const std::string m = errorReading(dir + "/flag.vdb", b);
        EXPECT_TRUE(contains(m, "does not say half float")) << m;
    }
}
