// The .vdb structure walk (src/write/VdbStructure.cpp) that readVdbFile runs before OpenVDB reads
// a file: it must accept every layout OpenVDB writes (value types, half floats, compressions,
// tiles, stream archives) and reject the corruptions OpenVDB 10 would overrun.
#include <splinevdb/util/Error.h>
#include <splinevdb/write/GridFile.h>
#include <splinevdb/write/GridInfo.h>

#include "TestSupport.h"

#include <openvdb/io/Stream.h>
#include <openvdb/points/PointConversion.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <random>

using namespace splinevdb;
using testsupport::contains;
using testsupport::errorOf;

namespace {

template <typename T> T valueFrom(std::uint32_t r)
{
    if constexpr (std::is_same<T, bool>::value) return (r & 1) != 0;
    else if constexpr (std::is_floating_point<T>::value) return T(double(r % 100000) / 997.0 - 50.0);
    else if constexpr (std::is_integral<T>::value) return T(std::int32_t(r));
    else {
        using E = typename T::value_type;
        return T(valueFrom<E>(r), valueFrom<E>(r * 2654435761u + 1), valueFrom<E>(r * 40503u + 7));
    }
}

/// A grid with the features the layout depends on: two root children (one at negative
/// coordinates), a full leaf of noise, partly active leaves with inactive values that differ
/// from the background (both signs, and others), and an active tile at the lower internal level.
template <typename GridT> typename GridT::Ptr featureGrid(const std::string& name)
{
    using T = typename GridT::ValueType;
    std::mt19937 rng(42);
    auto grid = GridT::create(valueFrom<T>(7));
    grid->setName(name);
    auto acc = grid->getAccessor();
    for (int k = 0; k < 8; ++k)
        for (int j = 0; j < 8; ++j)
            for (int i = 0; i < 8; ++i) acc.setValue(openvdb::Coord(i, j, k), valueFrom<T>(rng()));
    for (int n = 0; n < 40; ++n) {
        const openvdb::Coord c(8 + int(rng() % 16), int(rng() % 16), int(rng() % 16));
        if (n % 3 == 0) acc.setValueOff(c, valueFrom<T>(rng()));
        else acc.setValue(c, valueFrom<T>(rng()));
    }
    acc.setValue(openvdb::Coord(4100, 5, 5), valueFrom<T>(3));
    acc.setValue(openvdb::Coord(-5000, -3, 20), valueFrom<T>(5));
    grid->tree().addTile(/*level=*/1, openvdb::Coord(256, 0, 0), valueFrom<T>(9), /*active=*/true);
    return grid;
}

std::string readBytes(const std::string& path)
{
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

void writeBytes(const std::string& path, const std::string& b) { std::ofstream(path, std::ios::binary) << b; }

template <typename T> T at(const std::string& b, std::size_t pos)
{
    T v;
    std::memcpy(&v, b.data() + pos, sizeof(T));
    return v;
}

template <typename T> void put(std::string& b, std::size_t pos, T v) { std::memcpy(&b[pos], &v, sizeof(T)); }

template <typename GridT> void expectSameGrid(const GridT& want, const openvdb::GridBase::Ptr& got, bool exact)
{
    auto g = openvdb::gridPtrCast<GridT>(got);
    ASSERT_TRUE(g) << want.getName() << " came back as " << got->type();
    EXPECT_EQ(g->activeVoxelCount(), want.activeVoxelCount()) << want.getName();
    EXPECT_EQ(g->tree().leafCount(), want.tree().leafCount()) << want.getName();
    EXPECT_TRUE(g->tree().hasSameTopology(want.tree())) << want.getName();
    if (!exact) return;
    auto acc = g->getConstAccessor();
    for (auto it = want.cbeginValueAll(); it; ++it) {
        if (!it.isVoxelValue()) continue;
        if (!(acc.getValue(it.getCoord()) == *it)) {
            ADD_FAILURE() << want.getName() << " differs at " << it.getCoord();
            return;
        }
    }
}

/// The position of the first occurrence of @a needle in @a b, failing the test when absent.
std::size_t find(const std::string& b, const std::string& needle, std::size_t from = 0)
{
    const std::size_t p = b.find(needle, from);
    EXPECT_NE(p, std::string::npos) << "pattern not found in the file";
    return p;
}

} // namespace

TEST(VdbStructure, AcceptsEveryStandardTypeCompressionAndHalfFloat)
{
    initialize();
    const std::string dir = testsupport::tempDir("vdbstructure_types");
    using namespace openvdb::io;
    const int compressions[] = {COMPRESS_NONE, COMPRESS_ZIP, COMPRESS_ZIP | COMPRESS_ACTIVE_MASK, COMPRESS_BLOSC,
                                COMPRESS_BLOSC | COMPRESS_ACTIVE_MASK};
    for (const bool half : {false, true}) {
        auto f = featureGrid<openvdb::FloatGrid>("f");
        auto d = featureGrid<openvdb::DoubleGrid>("d");
        auto i32 = featureGrid<openvdb::Int32Grid>("i32");
        auto i64 = featureGrid<openvdb::Int64Grid>("i64");
        auto v3s = featureGrid<openvdb::Vec3SGrid>("v3s");
        auto v3d = featureGrid<openvdb::Vec3DGrid>("v3d");
        auto v3i = featureGrid<openvdb::Vec3IGrid>("v3i");
        auto b = featureGrid<openvdb::BoolGrid>("b");
        auto m = openvdb::MaskGrid::create();
        m->setName("m");
        m->topologyUnion(*f);
        // Level-set-like: inactive values are +-background only, the case mask compression
        // stores as a selection mask (or as -background alone in the leaves inside).
        auto ls = openvdb::FloatGrid::create(1.5f);
        ls->setName("ls");
        ls->setGridClass(openvdb::GRID_LEVEL_SET);
        for (int i = 0; i < 24; ++i)
            for (int j = 0; j < 24; ++j) {
                ls->tree().setValueOn(openvdb::Coord(i, j, 10), float(i - j) * 0.05f);
                ls->tree().setValueOff(openvdb::Coord(i, j, 12), i < j ? -1.5f : 1.5f);
                ls->tree().setValueOff(openvdb::Coord(i, j, 30), -1.5f);
            }
        const openvdb::GridBase::Ptr all[] = {f, d, i32, i64, v3s, v3d, v3i, b, m, ls};
        for (const auto& g : all) g->setSaveFloatAsHalf(half);
        // Two grids of one name: the second is stored as "f\x1e1".
        auto f2 = featureGrid<openvdb::FloatGrid>("f");
        for (const int c : compressions) {
            const std::string path = dir + "/c" + std::to_string(c) + (half ? "_half" : "") + ".vdb";
            writeGridsAtomic(path, {f, d, i32, i64, v3s, v3d, v3i, b, m, ls, f2}, openvdb::MetaMap(), c);
            SCOPED_TRACE(path);
            VdbFileContents got;
            ASSERT_NO_THROW(got = readVdbFile(path));
            ASSERT_EQ(got.grids.size(), 11u);
            expectSameGrid(*f, got.grids[0], !half);
            expectSameGrid(*d, got.grids[1], !half);
            expectSameGrid(*i32, got.grids[2], true);
            expectSameGrid(*i64, got.grids[3], true);
            expectSameGrid(*v3s, got.grids[4], !half);
            expectSameGrid(*v3d, got.grids[5], !half);
            expectSameGrid(*v3i, got.grids[6], true);
            expectSameGrid(*b, got.grids[7], true);
            expectSameGrid(*m, got.grids[8], true);
            expectSameGrid(*ls, got.grids[9], !half);
            expectSameGrid(*f2, got.grids[10], !half);
        }
    }
}

TEST(VdbStructure, AcceptsStreamArchivesWithoutGridOffsets)
{
    initialize();
    const std::string dir = testsupport::tempDir("vdbstructure_stream");
    auto f = featureGrid<openvdb::FloatGrid>("density");
    auto v = featureGrid<openvdb::Vec3SGrid>("vel");
    {
        std::ofstream os(dir + "/s.vdb", std::ios::binary);
        openvdb::io::Stream(os).write({f, v});
    }
    const VdbFileContents got = readVdbFile(dir + "/s.vdb");
    ASSERT_EQ(got.grids.size(), 2u);
    expectSameGrid(*f, got.grids[0], true);
    expectSameGrid(*v, got.grids[1], true);
}

TEST(VdbStructure, PointGridsKeepTheirMetadataAndTheirTreesAreNotRead)
{
    initialize();
    const std::string dir = testsupport::tempDir("vdbstructure_points");
    const std::vector<openvdb::Vec3R> pos = {{0, 0, 0}, {1, 2, 3}, {-4.5, 0.25, 7}, {1.1, 2.1, 3.1}};
    const openvdb::points::PointAttributeVector<openvdb::Vec3R> wrapper(pos);
    auto xf = openvdb::math::Transform::createLinearTransform(0.5);
    auto index = openvdb::tools::createPointIndexGrid<openvdb::tools::PointIndexGrid>(wrapper, *xf);
    auto points = openvdb::points::createPointDataGrid<openvdb::points::NullCodec, openvdb::points::PointDataGrid>(
        *index, wrapper, *xf);
    points->setName("points");
    auto f = featureGrid<openvdb::FloatGrid>("density");
    openvdb::io::File(dir + "/p.vdb").write({points, f});
    const VdbFileContents got = readVdbFile(dir + "/p.vdb");
    ASSERT_EQ(got.grids.size(), 2u);
    EXPECT_TRUE(got.grids[0]->getMetadata<openvdb::StringMetadata>(kMetaTreeNotLoaded));
    EXPECT_EQ(got.grids[0]->getName(), "points");
    EXPECT_EQ(got.grids[0]->transform(), *xf);
    expectSameGrid(*f, got.grids[1], true);
    const FileSummary s = summarizeFile(dir + "/p.vdb");
    ASSERT_EQ(s.grids.size(), 2u);
    EXPECT_FALSE(s.grids[0].treeLoaded);
    EXPECT_EQ(s.grids[0].activeVoxels, points->activeVoxelCount());
    EXPECT_EQ(s.grids[0].bbox, points->evalActiveVoxelBoundingBox());
    EXPECT_TRUE(s.grids[1].treeLoaded);
    EXPECT_TRUE(contains(formatSummary(s), "not read")) << formatSummary(s);
    // A stream archive cannot be read grid by grid: such a file is refused, not read blindly.
    {
        std::ofstream os(dir + "/ps.vdb", std::ios::binary);
        openvdb::io::Stream(os).write({points, f});
    }
    const std::string m = errorOf([&] { readVdbFile(dir + "/ps.vdb"); });
    EXPECT_TRUE(contains(m, "ps.vdb") && contains(m, "ptdataidx")) << m;
}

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
    std::string b = readBytes(path);
    std::string needle(8, '\0');
    put<std::int64_t>(needle, 0, -2048);
    const std::size_t p = find(b, needle);
    ASSERT_NE(p, std::string::npos);
    for (const std::int64_t lie : {std::int64_t(-4096), std::int64_t(-1024), INT64_MIN}) {
        put<std::int64_t>(b, p, lie);
        writeBytes(dir + "/bad.vdb", b);
        const std::string m = errorOf([&] { readVdbFile(dir + "/bad.vdb"); });
        EXPECT_TRUE(contains(m, "bad.vdb") && contains(m, "uncompressed bytes, expected 2048")) << m;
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
    const std::string good = readBytes(path);
    // The full leaf's block: int64 size n, then a blosc header with nbytes 2048 and cbytes n.
    std::size_t p = std::string::npos;
    for (std::size_t q = 0; q + 24 <= good.size(); ++q) {
        const std::int64_t n = at<std::int64_t>(good, q);
        if (n >= 16 && n < 4096 && at<std::uint32_t>(good, q + 12) == 2048 && at<std::uint32_t>(good, q + 20) == n) {
            p = q;
            break;
        }
    }
    ASSERT_NE(p, std::string::npos) << "no blosc block of a full leaf found";
    const std::int64_t n = at<std::int64_t>(good, p);
    {
        std::string b = good;
        put<std::uint32_t>(b, p + 20, std::uint32_t(n + 64)); // cbytes past the block
        writeBytes(dir + "/bad.vdb", b);
        const std::string m = errorOf([&] { readVdbFile(dir + "/bad.vdb"); });
        EXPECT_TRUE(contains(m, "blosc header claims")) << m;
    }
    {
        std::string b = good;
        put<std::uint32_t>(b, p + 12, 4096); // more bytes than the leaf holds
        writeBytes(dir + "/bad.vdb", b);
        const std::string m = errorOf([&] { readVdbFile(dir + "/bad.vdb"); });
        EXPECT_TRUE(contains(m, "blosc block of 4096 bytes, expected 2048")) << m;
    }
    {
        std::string b = good;
        put<std::int64_t>(b, p, 8); // shorter than blosc's own header
        writeBytes(dir + "/bad.vdb", b);
        const std::string m = errorOf([&] { readVdbFile(dir + "/bad.vdb"); });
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
    writeGridsAtomic(path, {g}, openvdb::MetaMap(), openvdb::io::COMPRESS_NONE); // no block bytes to match the key
    const std::string good = readBytes(path);
    std::string key(12, '\0');
    put<std::int32_t>(key, 0, 4096);
    const std::size_t p = find(good, key);
    ASSERT_NE(p, std::string::npos);
    {
        std::string b = good;
        put<std::int32_t>(b, p, 0);
        writeBytes(dir + "/dup.vdb", b);
        const std::string m = errorOf([&] { readVdbFile(dir + "/dup.vdb"); });
        EXPECT_TRUE(contains(m, "two nodes at origin (0, 0, 0)")) << m;
    }
    {
        std::string b = good;
        put<std::int32_t>(b, p, 4097);
        writeBytes(dir + "/odd.vdb", b);
        const std::string m = errorOf([&] { readVdbFile(dir + "/odd.vdb"); });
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
    const std::string good = readBytes(path);
    {
        // io::DelayedLoadMetadata: type name, u32 size, then u32 leaf count.
        std::string b = good;
        const std::size_t p = find(b, "__delayedload");
        ASSERT_NE(p, std::string::npos);
        put<std::uint32_t>(b, p + 13 + 4, 0x7ffffff0u);
        writeBytes(dir + "/dl.vdb", b);
        const std::string m = errorOf([&] { readVdbFile(dir + "/dl.vdb"); });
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
        writeBytes(dir + "/flag.vdb", b);
        const std::string m = errorOf([&] { readVdbFile(dir + "/flag.vdb"); });
        EXPECT_TRUE(contains(m, "does not say half float")) << m;
    }
}
