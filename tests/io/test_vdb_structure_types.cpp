// The .vdb structure walk (src/io/VdbStructure.cpp) accepts every layout OpenVDB writes: all
// nine standard value types, half floats, every compression, tiles, repeated names, stream
// archives. Nine grid types instantiate nine trees' code: under ASan this one file takes 7 minutes
// to compile, so the sanitizer build leaves it out (tests/CMakeLists.txt); the walk itself runs
// under ASan in test_vdb_structure.cpp and in fuzz_vdb.
#include <splinevdb/util/Error.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/write/GridFile.h>
#include <splinevdb/pipeline/GridInfo.h>

#include "TestSupport.h"
#include "VdbTestGrids.h"

#include <openvdb/io/Stream.h>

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

/// A tree's topology and voxel buffers as OpenVDB writes them (uncompressed; half floats when
/// the grid saves them so): equal bytes mean equal trees, values included.
std::string treeBytes(const openvdb::GridBase& g)
{
    std::ostringstream os(std::ios::binary);
    openvdb::io::setDataCompression(os, openvdb::io::COMPRESS_NONE);
    g.writeTopology(os);
    g.writeBuffers(os);
    return os.str();
}

/// @a got (read back) holds the tree of @a want (as written, half-rounded when it saves half
/// floats).
void expectSameGrid(const openvdb::GridBase& want, const openvdb::GridBase::Ptr& got)
{
    ASSERT_TRUE(got) << want.getName();
    EXPECT_EQ(got->type(), want.type()) << want.getName();
    EXPECT_EQ(got->activeVoxelCount(), want.activeVoxelCount()) << want.getName();
    got->setSaveFloatAsHalf(want.saveFloatAsHalf());
    EXPECT_TRUE(treeBytes(*got) == treeBytes(want))
        << want.getName() << ": the tree read back differs";
}

} // namespace

TEST(VdbStructure, AcceptsEveryStandardTypeCompressionAndHalfFloat)
{
    initialize();
    const std::string dir = testsupport::tempDir("vdbstructure_types");
    using namespace openvdb::io;
    const int compressions[] = {COMPRESS_NONE, COMPRESS_ZIP, COMPRESS_ZIP | COMPRESS_ACTIVE_MASK,
                                COMPRESS_BLOSC, COMPRESS_BLOSC | COMPRESS_ACTIVE_MASK};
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
            const std::string path =
                dir + "/c" + std::to_string(c) + (half ? "_half" : "") + ".vdb";
            writeGridsAtomic(path, {f, d, i32, i64, v3s, v3d, v3i, b, m, ls, f2},
                             openvdb::MetaMap(), c);
            SCOPED_TRACE(path);
            VdbFileContents got;
            ASSERT_NO_THROW(got = readVdbFile(path));
            ASSERT_EQ(got.grids.size(), 11u);
            expectSameGrid(*f, got.grids[0]);
            expectSameGrid(*d, got.grids[1]);
            expectSameGrid(*i32, got.grids[2]);
            expectSameGrid(*i64, got.grids[3]);
            expectSameGrid(*v3s, got.grids[4]);
            expectSameGrid(*v3d, got.grids[5]);
            expectSameGrid(*v3i, got.grids[6]);
            expectSameGrid(*b, got.grids[7]);
            expectSameGrid(*m, got.grids[8]);
            expectSameGrid(*ls, got.grids[9]);
            expectSameGrid(*f2, got.grids[10]);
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
    expectSameGrid(*f, got.grids[0]);
    expectSameGrid(*v, got.grids[1]);
}
