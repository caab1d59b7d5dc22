// Reading and atomic writing of .vdb files, the convert pipeline and the info report.
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/pipeline/Convert.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/write/GridFile.h>
#include <splinevdb/pipeline/GridInfo.h>
#include <splinevdb/Version.h>

#include "TestSupport.h"
#include "io/ParallelGridIo.h"

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>

#include <sys/stat.h>

namespace fs = std::filesystem;
using namespace splinevdb;

namespace {

openvdb::FloatGrid::Ptr rampGrid(const std::string& name, int n = 12)
{
    initialize();
    auto g = openvdb::FloatGrid::create(0.0f);
    g->setName(name);
    auto acc = g->getAccessor();
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i)
                acc.setValue(openvdb::Coord(i, j, k), float(i + 10 * j + 100 * k));
    return g;
}

using testsupport::contains;
using testsupport::errorOf;

/// Names in @a dir that look like our temporary files.
std::vector<std::string> tempFiles(const std::string& dir)
{
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(dir))
        if (contains(e.path().filename().string(), ".tmp-")) out.push_back(e.path().string());
    return out;
}

void writeText(const std::string& path, const std::string& text)
{
    std::ofstream(path, std::ios::binary) << text;
}

void writeRamp(const std::string& path, int nx, int ny, int nz)
{
    std::ofstream f(path, std::ios::binary);
    for (int k = 0; k < nz; ++k)
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i) {
                const float v = float(i + 10 * j + 100 * k);
                f.write(reinterpret_cast<const char*>(&v), 4);
            }
}

} // namespace

namespace {

/// A float grid with more leaves than one parallel io run or chunk holds, in several internal
/// nodes and root entries, with inactive values of every kind the mask compression tells apart,
/// and tiles.
openvdb::FloatGrid::Ptr scatteredGrid()
{
    initialize();
    auto g = openvdb::FloatGrid::create(2.0f);
    g->setName("density");
    auto acc = g->getAccessor();
    std::uint32_t h = 12345;
    auto next = [&h] { return h = h * 1664525u + 1013904223u; };
    for (int n = 0; n < 3000; ++n) {
        const openvdb::Coord c(int(next() % 200) - 100, int(next() % 200) - 100,
                               int(next() % 200) - 100);
        acc.setValue(c, float(next() % 1000) * 0.25f);
        if (n % 3 == 0) acc.setValueOff(c.offsetBy(1, 0, 0), -2.0f);
        if (n % 5 == 0) acc.setValueOff(c.offsetBy(0, 1, 0), 7.5f);
    }
    g->tree().addTile(1, openvdb::Coord(4096, 4096, 4096), 3.0f, true);
    return g;
}

/// Every leaf (origin, value mask, all 512 values bit for bit) and active tile of @a a and @a b
/// agree.
::testing::AssertionResult sameTrees(const openvdb::FloatTree& a, const openvdb::FloatTree& b)
{
    if (a.leafCount() != b.leafCount())
        return ::testing::AssertionFailure()
               << a.leafCount() << " leaves against " << b.leafCount();
    auto la = a.cbeginLeaf();
    auto lb = b.cbeginLeaf();
    for (std::size_t n = 0; la && lb; ++la, ++lb, ++n) {
        if (la->origin() != lb->origin() || la->getValueMask() != lb->getValueMask()
            || std::memcmp(la->buffer().data(), lb->buffer().data(), sizeof(float) * 512) != 0)
            return ::testing::AssertionFailure()
                   << "leaf " << n << " at " << la->origin() << " differs";
    }
    // active tiles (inactive ones are the topology's)
    auto ta = a.cbeginValueOn(), tb = b.cbeginValueOn();
    ta.setMaxDepth(openvdb::FloatTree::ValueOnCIter::LEAF_DEPTH - 1);
    tb.setMaxDepth(openvdb::FloatTree::ValueOnCIter::LEAF_DEPTH - 1);
    for (; ta && tb; ++ta, ++tb)
        if (ta.getCoord() != tb.getCoord() || *ta != *tb || ta.isValueOn() != tb.isValueOn()
            || ta.getLevel() != tb.getLevel())
            return ::testing::AssertionFailure() << "tile at " << ta.getCoord() << " differs";
    if (bool(ta) != bool(tb)) return ::testing::AssertionFailure() << "tile counts differ";
    return ::testing::AssertionSuccess();
}

} // namespace

TEST(GridFile, WritesAtomicallyAndReadsBack)
{
    const std::string dir = testsupport::tempDir("gridfile_roundtrip");
    const std::string path = dir + "/a.vdb";
    openvdb::MetaMap meta;
    meta.insertMeta("note", openvdb::StringMetadata("hello"));
    auto vec = openvdb::Vec3SGrid::create(openvdb::Vec3s(1, 2, 3));
    vec->setName("velocity");
    writeGridsAtomic(path, {rampGrid("density"), vec}, meta);
    EXPECT_TRUE(tempFiles(dir).empty());

    const VdbFileContents c = readVdbFile(path);
    ASSERT_EQ(c.grids.size(), 2u);
    EXPECT_EQ(c.grids[0]->getName(), "density");
    EXPECT_EQ(c.metadata->metaValue<std::string>("note"), "hello");
    const auto d = selectFloatGrid(c.grids, "", path);
    EXPECT_EQ(d->tree().getValue(openvdb::Coord(3, 4, 5)), 543.0f);
    EXPECT_EQ(d->activeVoxelCount(), 12u * 12u * 12u);
    EXPECT_EQ(readGrids(path).size(), 2u);

    // Overwriting keeps the existing file's permissions.
    ASSERT_EQ(::chmod(path.c_str(), 0640), 0);
    writeGridsAtomic(path, {rampGrid("other")});
    struct stat st;
    ASSERT_EQ(::stat(path.c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0640u);
    EXPECT_EQ(readGrids(path)[0]->getName(), "other");
    EXPECT_TRUE(tempFiles(dir).empty());
}

TEST(GridFile, EachGridKeepsItsOwnCompression)
{
    const std::string dir = testsupport::tempDir("gridfile_per_grid_compression");
    const std::string path = dir + "/c.vdb";
    namespace io = openvdb::io;
    const int blosc = int(io::COMPRESS_BLOSC | io::COMPRESS_ACTIVE_MASK),
              none = int(io::COMPRESS_NONE);
    writeGridsAtomic(path, {rampGrid("a"), rampGrid("b"), rampGrid("a")}, openvdb::MetaMap(),
                     {blosc, none});
    // OpenVDB's own reader: the flags each grid was written with, its values, unique names.
    io::File file(path);
    file.open();
    const openvdb::GridPtrVecPtr grids = file.getGrids();
    file.close();
    ASSERT_EQ(grids->size(), 3u);
    std::vector<std::string> flags, names;
    for (const auto& g : *grids) {
        flags.push_back(g->metaValue<std::string>(openvdb::GridBase::META_FILE_COMPRESSION));
        names.push_back(g->getName());
        EXPECT_EQ(
            openvdb::gridPtrCast<openvdb::FloatGrid>(g)->tree().getValue(openvdb::Coord(3, 4, 5)),
            543.0f);
    }
    EXPECT_EQ(flags[0], "blosc + active values");
    EXPECT_EQ(flags[1], "none");
    EXPECT_EQ(flags[2], "none") << "grids beyond the list take its last entry";
    // Through the structure check too, in file order.
    const VdbFileContents c = readVdbFile(path);
    ASSERT_EQ(c.grids.size(), 3u);
    EXPECT_EQ(c.grids[1]->getName(), "b");
    EXPECT_EQ(openvdb::gridPtrCast<openvdb::FloatGrid>(c.grids[2])->activeVoxelCount(),
              12u * 12u * 12u);
}

TEST(GridFile, LeavesSerializedInParallelGiveOpenVdbsOwnBytes)
{
    // More leaves than one serialization run holds, in several internal nodes and root entries,
    // with inactive values of every kind the mask compression tells apart, and tiles.
    namespace io = openvdb::io;
    auto g = scatteredGrid();
    ASSERT_GT(g->tree().leafCount(), 1000u);
    const std::string dir = testsupport::tempDir("gridfile_parallel_bytes");
    auto bytesOf = [](const std::string& path) {
        std::ifstream f(path, std::ios::binary);
        std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
        // The header's 36-character UUID (after magic, three versions and the offsets flag) is
        // random.
        if (s.size() > 57) std::fill(s.begin() + 21, s.begin() + 57, 'u');
        return s;
    };
    openvdb::MetaMap meta;
    meta.insertMeta("note", openvdb::StringMetadata("bytes"));
    const std::uint32_t modes[] = {io::COMPRESS_NONE, io::COMPRESS_ACTIVE_MASK,
                                   io::COMPRESS_BLOSC | io::COMPRESS_ACTIVE_MASK,
                                   io::COMPRESS_ZIP | io::COMPRESS_ACTIVE_MASK};
    for (bool half : {false, true}) {
        g->setSaveFloatAsHalf(half);
        for (std::uint32_t mode : modes) {
            const std::string ours = dir + "/ours.vdb", theirs = dir + "/theirs.vdb";
            writeGridsAtomic(ours, {g}, meta, int(mode));
            io::File file(theirs);
            file.setCompression(mode);
            file.write({g}, meta);
            const std::string a = bytesOf(ours), b = bytesOf(theirs);
            ASSERT_GT(a.size(), 100000u);
            EXPECT_TRUE(a == b) << "compression " << mode << (half ? " half" : "") << ": "
                                << a.size() << " bytes against OpenVDB's " << b.size();
        }
    }
}

TEST(GridFile, LeavesDecodedInParallelGiveOpenVdbsOwnTrees)
{
    namespace io = openvdb::io;
    auto g = scatteredGrid();
    auto other = g->deepCopy();
    other->setName("second");
    other->tree().setValue(openvdb::Coord(1, 2, 3), -9.0f);
    auto vec = openvdb::Vec3SGrid::create(openvdb::Vec3s(1, 2, 3));
    vec->setName("velocity");
    vec->tree().setValue(openvdb::Coord(5, 5, 5), openvdb::Vec3s(4, 5, 6));
    const std::string dir = testsupport::tempDir("gridfile_parallel_read");
    const std::string path = dir + "/p.vdb";
    const std::uint32_t modes[] = {io::COMPRESS_NONE, io::COMPRESS_ACTIVE_MASK,
                                   io::COMPRESS_BLOSC | io::COMPRESS_ACTIVE_MASK,
                                   io::COMPRESS_ZIP | io::COMPRESS_ACTIVE_MASK};
    // Chunks smaller than one leaf record (they grow), of a few records, and the default.
    const std::size_t chunks[] = {100, 5000, detail::kParallelReadChunkBytes};
    for (bool half : {false, true}) {
        g->setSaveFloatAsHalf(half);
        for (std::uint32_t mode : modes) {
            // OpenVDB's own serial reader (its float grid factory) for the reference.
            writeGridsAtomic(path, {g, vec, other}, openvdb::MetaMap(), int(mode));
            openvdb::FloatGrid::unregisterGrid();
            openvdb::FloatGrid::registerGrid();
            io::File file(path);
            file.open(false);
            const openvdb::GridPtrVec serial{file.readGrid("density"), file.readGrid("velocity"),
                                             file.readGrid("second")};
            file.close();
            detail::registerParallelFloatGridIo();
            for (std::size_t chunk : chunks) {
                detail::setParallelReadChunkBytes(chunk);
                const VdbFileContents c = readVdbFile(path);
                ASSERT_EQ(c.grids.size(), 3u);
                for (int i : {0, 2})
                    EXPECT_TRUE(
                        sameTrees(openvdb::gridPtrCast<openvdb::FloatGrid>(c.grids[i])->tree(),
                                  openvdb::gridPtrCast<openvdb::FloatGrid>(serial[i])->tree()))
                        << "grid " << i << ", compression " << mode << (half ? " half" : "")
                        << ", chunk " << chunk;
                const auto v = openvdb::gridPtrCast<openvdb::Vec3SGrid>(c.grids[1]);
                ASSERT_TRUE(v);
                EXPECT_EQ(v->tree().getValue(openvdb::Coord(5, 5, 5)), openvdb::Vec3s(4, 5, 6))
                    << "the grid after a parallel read starts where that read ended";
            }
        }
    }
    detail::setParallelReadChunkBytes(detail::kParallelReadChunkBytes);
}

TEST(GridFile, AutomaticCompressionUsesBloscWhereItPays)
{
    namespace io = openvdb::io;
    initialize();
    // Incompressible floats (a hash of the position) and a ramp of small integers, 64^3 each.
    auto noise = openvdb::FloatGrid::create(0.0f), ramp = openvdb::FloatGrid::create(0.0f);
    noise->setName("noise");
    ramp->setName("ramp");
    auto na = noise->getAccessor(), ra = ramp->getAccessor();
    for (int k = 0; k < 64; ++k)
        for (int j = 0; j < 64; ++j)
            for (int i = 0; i < 64; ++i) {
                std::uint32_t h = std::uint32_t(i) * 73856093u ^ std::uint32_t(j) * 19349663u
                                  ^ std::uint32_t(k) * 83492791u;
                h = (h ^ (h >> 13)) * 1274126177u;
                na.setValue(openvdb::Coord(i, j, k), float(h) * 1e-9f + 0.5f);
                ra.setValue(openvdb::Coord(i, j, k), float((i + j + k) / 8));
            }
    const std::string dir = testsupport::tempDir("gridfile_auto_compression");
    const std::string path = dir + "/auto.vdb";
    writeGridsAtomic(path, {noise, ramp}, openvdb::MetaMap(), kCompressionAuto);
    io::File file(path);
    file.open();
    const openvdb::GridPtrVecPtr grids = file.getGrids();
    file.close();
    ASSERT_EQ(grids->size(), 2u);
    for (const auto& g : *grids) {
        const std::string flags =
            g->metaValue<std::string>(openvdb::GridBase::META_FILE_COMPRESSION);
        EXPECT_EQ(flags, g->getName() == "noise" ? "active values" : "blosc + active values")
            << g->getName();
        const auto& src = g->getName() == "noise" ? noise : ramp;
        EXPECT_EQ(
            openvdb::gridPtrCast<openvdb::FloatGrid>(g)->tree().getValue(openvdb::Coord(5, 6, 7)),
            src->tree().getValue(openvdb::Coord(5, 6, 7)));
    }
    // What each choice saves or costs in bytes against blosc on both.
    const int blosc = int(io::COMPRESS_BLOSC | io::COMPRESS_ACTIVE_MASK);
    auto size = [&](const openvdb::FloatGrid::Ptr& g, int c) {
        writeGridsAtomic(dir + "/one.vdb", {g}, openvdb::MetaMap(), c);
        return double(fs::file_size(dir + "/one.vdb"));
    };
    const int mask = int(io::COMPRESS_ACTIVE_MASK);
    EXPECT_EQ(size(noise, kCompressionAuto), size(noise, mask));
    EXPECT_GT(size(noise, blosc), 0.85 * size(noise, mask)) << "blosc saves little on noise";
    EXPECT_EQ(size(ramp, kCompressionAuto), size(ramp, blosc));
    EXPECT_LT(size(ramp, blosc), 0.5 * size(ramp, mask));
}

TEST(GridFile, ReadErrorsNameTheFile)
{
    const std::string dir = testsupport::tempDir("gridfile_errors");
    std::string m = errorOf([&] { readGrids(dir + "/missing.vdb"); });
    EXPECT_TRUE(contains(m, "missing.vdb") && contains(m, "no such file")) << m;
    m = errorOf([&] { readGrids(dir); });
    EXPECT_TRUE(contains(m, "directory")) << m;
    writeText(dir + "/text.vdb", "this is not a vdb file at all");
    m = errorOf([&] { readGrids(dir + "/text.vdb"); });
    EXPECT_TRUE(contains(m, "text.vdb") && contains(m, "not a VDB file")) << m;
    writeText(dir + "/empty.vdb", "");
    EXPECT_TRUE(contains(errorOf([&] { readGrids(dir + "/empty.vdb"); }), "not a VDB file"));

    const std::string good = dir + "/good.vdb";
    writeGridsAtomic(good, {rampGrid("density", 40)});
    const std::string bytes = testsupport::readFile(good);
    ASSERT_GT(bytes.size(), 1000u);
    // Every cut, from inside the header to one byte short, is reported (OpenVDB alone reads some
    // of them as a file with no grids, and spends minutes on others).
    std::vector<std::size_t> cuts{8, 16, 60, 100, 150, 200, bytes.size() - 1};
    for (std::size_t n = 1; n < 40; ++n) cuts.push_back(bytes.size() * n / 40);
    for (const std::size_t len : cuts) {
        const std::string cut = dir + "/cut" + std::to_string(len) + ".vdb";
        writeText(cut, bytes.substr(0, len));
        m = errorOf([&] { readGrids(cut); });
        EXPECT_TRUE(contains(m, cut) && contains(m, "truncated"))
            << "truncated to " << len << " bytes: " << m;
    }
}

TEST(GridFile, ReadsFilesWrittenByOthers)
{
    SPLINEVDB_REQUIRE_SHARED_DATA(data);
    const VdbFileContents c = readVdbFile(data + "/smoke_houdini_half.vdb");
    ASSERT_EQ(c.grids.size(), 1u);
    EXPECT_EQ(c.grids[0]->getName(), "density");
    EXPECT_EQ(c.grids[0]->activeVoxelCount(), 1049275u);
    EXPECT_EQ(c.metadata->metaValue<std::string>("creator"), "Houdini/SOP_OpenVDB_Write");
}

TEST(GridFile, SelectFloatGridExplains)
{
    auto vec = openvdb::Vec3SGrid::create();
    vec->setName("velocity");
    const openvdb::GridPtrVec grids{vec, rampGrid("density")};
    EXPECT_EQ(selectFloatGrid(grids, "", "f.vdb")->getName(), "density");
    EXPECT_EQ(selectFloatGrid(grids, "density", "f.vdb")->getName(), "density");
    std::string m = errorOf([&] { selectFloatGrid(grids, "velocity", "f.vdb"); });
    EXPECT_TRUE(contains(m, "f.vdb") && contains(m, "vec3s") && contains(m, "float")) << m;
    m = errorOf([&] { selectFloatGrid(grids, "nope", "f.vdb"); });
    EXPECT_TRUE(contains(m, "'nope'") && contains(m, "'velocity'") && contains(m, "'density'"))
        << m;
    EXPECT_THROW(selectFloatGrid({}, "", "f.vdb"), Error);
}

TEST(GridFile, FailedWritesLeaveNoTraceAndTheTargetUntouched)
{
    const std::string dir = testsupport::tempDir("gridfile_fail");
    const std::string path = dir + "/keep.vdb";
    writeText(path, "original");
    EXPECT_THROW(writeGridsAtomic(path, {rampGrid("a"), openvdb::GridBase::ConstPtr()}), Error);
    EXPECT_EQ(testsupport::readFile(path), "original");
    EXPECT_TRUE(tempFiles(dir).empty());
    std::string m = errorOf([&] { writeGridsAtomic(dir + "/no/such/dir/x.vdb", {rampGrid("a")}); });
    EXPECT_TRUE(contains(m, "does not exist")) << m;
    m = errorOf([&] { writeGridsAtomic(dir, {rampGrid("a")}); });
    EXPECT_TRUE(contains(m, "directory")) << m;
}

TEST(Convert, WritesTheGridAndFileMetadata)
{
    const std::string dir = testsupport::tempDir("convert_meta");
    writeRamp(dir + "/in.raw", 6, 5, 4);
    ConvertOptions opt;
    opt.read.dims = std::array<std::uint64_t, 3>{{6, 5, 4}};
    opt.read.type = ScalarType::F32;
    opt.read.spacing = openvdb::Vec3d(0.5, 0.5, 2.0);
    opt.grid.name = "ct";
    const ConvertResult r = convertToVdb(dir + "/in.raw", dir + "/out.vdb", opt);
    EXPECT_EQ(r.dims, (std::array<std::size_t, 3>{{6, 5, 4}}));
    EXPECT_EQ(r.minValue, 0.0);
    EXPECT_EQ(r.maxValue, 345.0);
    // voxel (0,0,0) equals the background
    EXPECT_EQ(r.activeVoxels, openvdb::Index64(6 * 5 * 4 - 1));
    const VdbFileContents c = readVdbFile(dir + "/out.vdb");
    ASSERT_EQ(c.grids.size(), 1u);
    EXPECT_EQ(c.grids[0]->getName(), "ct");
    EXPECT_TRUE(c.grids[0]->voxelSize().eq(openvdb::Vec3d(0.5, 0.5, 2.0)));
    const openvdb::MetaMap& m = *c.metadata;
    EXPECT_EQ(m.metaValue<std::string>(filemeta::kVersion), SPLINEVDB_VERSION);
    // the name only: no directory leaks
    EXPECT_EQ(m.metaValue<std::string>(filemeta::kSourceFile), "in.raw");
    EXPECT_EQ(m.metaValue<std::string>(filemeta::kSourceFormat), "raw");
    EXPECT_EQ(m.metaValue<std::string>(filemeta::kSourceType), "f32");
    EXPECT_EQ(m.metaValue<openvdb::Vec3i>(filemeta::kSourceDims), openvdb::Vec3i(6, 5, 4));
    EXPECT_EQ(m.metaValue<double>(filemeta::kValueMin), 0.0);
    EXPECT_EQ(m.metaValue<double>(filemeta::kValueMax), 345.0);
}

TEST(Convert, KeepSourcePathRecordsThePathAsGiven)
{
    const std::string dir = testsupport::tempDir("convert_source_path");
    writeRamp(dir + "/in.raw", 6, 5, 4);
    ConvertOptions opt;
    opt.read.dims = std::array<std::uint64_t, 3>{{6, 5, 4}};
    opt.read.type = ScalarType::F32;
    opt.keepSourcePath = true;
    convertToVdb(dir + "/in.raw", dir + "/out.vdb", opt);
    EXPECT_EQ(readVdbFile(dir + "/out.vdb").metadata->metaValue<std::string>(filemeta::kSourceFile),
              dir + "/in.raw");
}

TEST(Convert, SourceFileNameIsTheLastComponent)
{
    EXPECT_EQ(sourceFileName("/data/scans/ct.nii.gz"), "ct.nii.gz");
    EXPECT_EQ(sourceFileName("ct.npy"), "ct.npy");
    EXPECT_EQ(sourceFileName("/data/dicom/series1/"), "series1");
    EXPECT_EQ(sourceFileName("./series1//"), "series1");
    EXPECT_EQ(sourceFileName("/data/ct/slices/z*.tif"), "slices/z*.tif");
    EXPECT_EQ(sourceFileName("z*.tif"), "z*.tif");
}

TEST(Convert, CoefficientsAreStoredBesideTheirSource)
{
    const std::string dir = testsupport::tempDir("convert_coeff");
    writeRamp(dir + "/in.raw", 6, 5, 4);
    ConvertOptions opt;
    opt.read.dims = std::array<std::uint64_t, 3>{{6, 5, 4}};
    opt.read.type = ScalarType::F32;
    opt.coefficients = true;
    opt.coeff.relTolerance = 1e-5;
    const ConvertResult r = convertToVdb(dir + "/in.raw", dir + "/out.vdb", opt);
    EXPECT_GT(r.coefficientVoxels, r.activeVoxels);
    const VdbFileContents c = readVdbFile(dir + "/out.vdb");
    ASSERT_EQ(c.grids.size(), 2u);
    const auto coeff = findCoefficients(c.grids, "density", 1e-5);
    ASSERT_TRUE(coeff);
    CoefficientInfo info;
    ASSERT_TRUE(coefficientInfo(*coeff, info));
    EXPECT_EQ(info.sourceGrid, "density");
    EXPECT_DOUBLE_EQ(info.relTolerance, 1e-5);
    const std::string report = formatSummary(summarizeFile(dir + "/out.vdb"));
    EXPECT_TRUE(contains(report, "coefficients of grid 'density'")) << report;
}

TEST(Convert, RefusesBadOutputsBeforeReading)
{
    const std::string dir = testsupport::tempDir("convert_outputs");
    writeRamp(dir + "/in.raw", 2, 2, 2);
    ConvertOptions opt;
    opt.read.dims = std::array<std::uint64_t, 3>{{2, 2, 2}};
    opt.read.type = ScalarType::F32;
    std::string m = errorOf([&] { convertToVdb(dir + "/in.raw", dir + "/out.raw", opt); });
    EXPECT_TRUE(contains(m, ".vdb")) << m;
    m = errorOf([&] { convertToVdb(dir + "/in.raw", dir + "/missing/out.vdb", opt); });
    EXPECT_TRUE(contains(m, "does not exist")) << m;
    // The input itself, reached through another name.
    fs::copy_file(dir + "/in.raw", dir + "/in.vdb");
    fs::create_symlink(dir + "/in.vdb", dir + "/alias.vdb");
    m = errorOf([&] { checkOutputPath(dir + "/in.vdb", dir + "/alias.vdb"); });
    EXPECT_TRUE(contains(m, "input")) << m;
    // An input error leaves an existing output untouched.
    writeText(dir + "/out.vdb", "previous");
    opt.read.dims = std::array<std::uint64_t, 3>{{3, 3, 3}};
    EXPECT_THROW(convertToVdb(dir + "/in.raw", dir + "/out.vdb", opt), Error);
    EXPECT_EQ(testsupport::readFile(dir + "/out.vdb"), "previous");
    EXPECT_TRUE(tempFiles(dir).empty());
}

TEST(GridInfo, ReportsGeometryAndDimsAsXYZ)
{
    const std::string dir = testsupport::tempDir("gridinfo");
    initialize();
    auto g = openvdb::FloatGrid::create(1.5f);
    g->setName("box");
    g->tree().setValue(openvdb::Coord(-2, 3, 10), 4.0f);
    g->tree().setValue(openvdb::Coord(5, 4, 13), 4.0f);
    openvdb::Mat4d m = openvdb::Mat4d::identity();
    m.setMat3(openvdb::Mat3d(0.0, 2.0, 0.0, -2.0, 0.0, 0.0, 0.0, 0.0, 3.0)); // row-vector form
    m.setTranslation(openvdb::Vec3d(7, 8, 9));
    g->setTransform(openvdb::math::Transform::createLinearTransform(m));
    g->insertMeta("units", openvdb::StringMetadata("HU"));
    writeGridsAtomic(dir + "/b.vdb", {g});

    const FileSummary s = summarizeFile(dir + "/b.vdb");
    ASSERT_EQ(s.grids.size(), 1u);
    const GridSummary& gs = s.grids[0];
    EXPECT_EQ(gs.activeVoxels, 2u);
    EXPECT_EQ(gs.bbox, openvdb::CoordBBox(openvdb::Coord(-2, 3, 10), openvdb::Coord(5, 4, 13)));
    EXPECT_EQ(gs.background, "1.5");
    EXPECT_TRUE(gs.linear);
    // Column form: world = M ijk + t, so M's first column is the world image of the i axis,
    // (0,2,0).
    const openvdb::Vec3d w =
        g->indexToWorld(openvdb::Vec3d(1, 0, 0)) - g->indexToWorld(openvdb::Vec3d(0, 0, 0));
    for (int r = 0; r < 3; ++r) EXPECT_DOUBLE_EQ(gs.matrix(r, 0), w[r]);
    EXPECT_TRUE(gs.translation.eq(openvdb::Vec3d(7, 8, 9)));
    const std::string text = formatSummary(s);
    EXPECT_TRUE(contains(text, "dims (x,y,z):   8 x 2 x 4")) << text;
    EXPECT_TRUE(contains(text, "value type:     float")) << text;
    EXPECT_TRUE(contains(text, "units: HU")) << text;
    EXPECT_TRUE(contains(text, "voxel size:     2, 2, 3")) << text;
    EXPECT_TRUE(contains(text, "AffineMap")) << text;
}
