// NanoVDB output: convert to .nvdb, read back with NanoVDB's own reader and compared with the .vdb
// grid (exact for float, within the quantisation bound for fp16 and fpn); nanovdb_validate; atomic
// write.
#include <splinevdb/pipeline/Convert.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/write/GridFile.h>
#include <splinevdb/write/NanoVdbWriter.h>
#include <splinevdb/util/Error.h>

#include "TestSupport.h"

#include <nanovdb/util/IO.h>

#include <openvdb/tools/Count.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

using namespace splinevdb;

namespace {

constexpr int NX = 40, NY = 36, NZ = 30;

/// A smooth bump (values 0..1000) in a zero background, written as raw f32.
void writeBump(const std::string& path)
{
    std::vector<float> v(std::size_t(NX) * NY * NZ);
    for (int k = 0; k < NZ; ++k)
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i) {
                const double r2 =
                    (i - 20.0) * (i - 20.0) + (j - 17.0) * (j - 17.0) + (k - 14.0) * (k - 14.0);
                v[std::size_t(i) + NX * (std::size_t(j) + NY * std::size_t(k))] =
                    r2 < 144 ? float(1000.0 * std::exp(-r2 / 50.0)) : 0.0f;
            }
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * 4));
}

ConvertOptions bumpOptions()
{
    ConvertOptions o;
    o.read.dims = std::array<std::uint64_t, 3>{{NX, NY, NZ}};
    o.read.type = ScalarType::F32;
    o.read.spacing = openvdb::Vec3d(0.5, 0.5, 2.0);
    o.read.origin = openvdb::Vec3d(-3, 4, 5);
    return o;
}

/// Largest |nano - vdb| over every voxel of the source grid's leaves and active tiles (active or
/// not), and each voxel's error against @a bound(leaf) for the leaf it is in.
template <typename NanoBuildT, typename BoundF>
double compare(const openvdb::FloatGrid& src, const nanovdb::NanoGrid<NanoBuildT>& nano,
               BoundF bound)
{
    auto acc = nano.getAccessor();
    double worst = 0.0;
    for (auto leaf = src.tree().cbeginLeaf(); leaf; ++leaf) {
        float lo = leaf->getValue(0), hi = lo;
        for (openvdb::Index n = 0; n < openvdb::FloatTree::LeafNodeType::SIZE; ++n)
            lo = std::min(lo, leaf->getValue(n)), hi = std::max(hi, leaf->getValue(n));
        const double b = bound(lo, hi);
        for (openvdb::Index n = 0; n < openvdb::FloatTree::LeafNodeType::SIZE; ++n) {
            const openvdb::Coord c = leaf->offsetToGlobalCoord(n);
            const double e = std::abs(double(acc.getValue(nanovdb::Coord(c.x(), c.y(), c.z())))
                                      - double(leaf->getValue(n)));
            EXPECT_LE(e, b) << c;
            if (e > b) return e;
            EXPECT_EQ(acc.isActive(nanovdb::Coord(c.x(), c.y(), c.z())), leaf->isValueOn(n)) << c;
            worst = std::max(worst, e);
        }
    }
    // Outside the leaves: the background.
    EXPECT_EQ(acc.getValue(nanovdb::Coord(-500, 7, 9)), src.background());
    return worst;
}

template <typename NanoBuildT>
void expectSameGeometry(const openvdb::FloatGrid& src, const nanovdb::NanoGrid<NanoBuildT>& g)
{
    EXPECT_EQ(std::string(g.gridName()), src.getName());
    const nanovdb::Map& map = g.map();
    const openvdb::Vec3d w = src.indexToWorld(openvdb::Vec3d(3, 4, 5));
    const nanovdb::Vec3d n = map.applyMap(nanovdb::Vec3d(3, 4, 5));
    EXPECT_NEAR(n[0], w[0], 1e-9);
    EXPECT_NEAR(n[1], w[1], 1e-9);
    EXPECT_NEAR(n[2], w[2], 1e-9);
}

/// nanovdb_validate on @a path must succeed; skipped with a message when the tool is not installed.
void expectValid(const std::string& path)
{
    if (!testsupport::exists("/usr/bin/nanovdb_validate")) {
        std::printf(
            "nanovdb_validate (libnanovdb-tools) is not installed: validation of %s skipped\n",
            path.c_str());
        return;
    }
    const auto r = testsupport::run("/usr/bin/nanovdb_validate '" + path + "'");
    EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
    EXPECT_FALSE(testsupport::contains(r.out + r.err, "FAILED")) << r.out << r.err;
}

} // namespace

TEST(NanoVdb, FloatGridIsExactAndCarriesNameAndTransform)
{
    const std::string dir = testsupport::tempDir("nanovdb_float");
    writeBump(dir + "/in.raw");
    const ConvertOptions o = bumpOptions();
    convertToVdb(dir + "/in.raw", dir + "/ref.vdb", o);
    const ConvertResult r = convertToVdb(dir + "/in.raw", dir + "/out.nvdb", o);
    const openvdb::FloatGrid::Ptr src =
        openvdb::gridPtrCast<openvdb::FloatGrid>(readGrids(dir + "/ref.vdb").at(0));
    EXPECT_EQ(r.activeVoxels, src->activeVoxelCount());
    expectValid(dir + "/out.nvdb");
    const auto handle = nanovdb::io::readGrid(dir + "/out.nvdb");
    const nanovdb::NanoGrid<float>* g = handle.grid<float>();
    ASSERT_NE(g, nullptr);
    EXPECT_EQ(g->activeVoxelCount(), src->activeVoxelCount());
    EXPECT_EQ(compare(*src, *g, [](float, float) { return 0.0; }), 0.0);
    expectSameGeometry(*src, *g);
    // no coefficients unless asked
    EXPECT_EQ(nanovdb::io::readGridMetaData(dir + "/out.nvdb").size(), 1u);
}

TEST(NanoVdb, Fp16AndFpnStayWithinTheirQuantisationBound)
{
    const std::string dir = testsupport::tempDir("nanovdb_quantised");
    writeBump(dir + "/in.raw");
    ConvertOptions o = bumpOptions();
    convertToVdb(dir + "/in.raw", dir + "/ref.vdb", o);
    const openvdb::FloatGrid::Ptr src =
        openvdb::gridPtrCast<openvdb::FloatGrid>(readGrids(dir + "/ref.vdb").at(0));
    double lo = 0, hi = 0;
    {
        const auto mm = openvdb::tools::minMax(src->tree());
        lo = std::min(double(mm.min()), double(src->background())),
        hi = std::max(double(mm.max()), double(src->background()));
    }

    o.output.nanovdb = true; // any name but .vdb with the flag
    o.output.nano.precision = NanoVdbPrecision::Fp16;
    convertToVdb(dir + "/in.raw", dir + "/fp16.nano", o);
    expectValid(dir + "/fp16.nano");
    {
        const auto handle = nanovdb::io::readGrid(dir + "/fp16.nano");
        const nanovdb::NanoGrid<nanovdb::Fp16>* g = handle.grid<nanovdb::Fp16>();
        ASSERT_NE(g, nullptr);
        // Half a 16-bit step of the leaf's range, plus float rounding of the decoded value.
        const double worst = compare(*src, *g, [](float a, float b) {
            return 0.5 * (double(b) - double(a)) / 65535.0 * (1 + 1e-3)
                   + 1e-6 * std::max(std::abs(a), std::abs(b));
        });
        EXPECT_GT(worst, 0.0); // it is quantised
        EXPECT_LT(worst, 1000.0 / 65535.0);
    }

    for (const double tol : {1e-2, 1e-4}) {
        SCOPED_TRACE(tol);
        o.output.nano.precision = NanoVdbPrecision::FpN;
        o.output.nano.tolerance = tol;
        convertToVdb(dir + "/in.raw", dir + "/fpn.nvdb", o);
        expectValid(dir + "/fpn.nvdb");
        const auto handle = nanovdb::io::readGrid(dir + "/fpn.nvdb");
        const nanovdb::NanoGrid<nanovdb::FpN>* g = handle.grid<nanovdb::FpN>();
        ASSERT_NE(g, nullptr);
        const double bound = tol * (hi - lo) * (1 + 1e-6);
        const double worst = compare(*src, *g, [&](float, float) { return bound; });
        EXPECT_GT(worst, 0.0);
    }
    const std::uintmax_t fp16 = std::filesystem::file_size(dir + "/fp16.nano"),
                         fpn = std::filesystem::file_size(dir + "/fpn.nvdb");
    EXPECT_GT(fp16, 0u);
    EXPECT_GT(fpn, 0u);
}

TEST(NanoVdb, ConstantLeavesStayExactInFp16AndFpn)
{
    // A leaf whose 512 values are all equal has a quantisation range of zero: its values must come
    // back exactly and finite, whatever the activity of its voxels, next to a varying leaf.
    openvdb::FloatGrid::Ptr g = openvdb::FloatGrid::create(0.0f);
    g->setName("density");
    g->setTransform(openvdb::math::Transform::createLinearTransform(0.5));
    {
        auto acc = g->getAccessor();
        for (int k = 0; k < 8; ++k)
            for (int j = 0; j < 8; ++j)
                for (int i = 0; i < 8; ++i) {
                    acc.setValue(openvdb::Coord(i, j, k), 3.25f); // constant, all active
                    const openvdb::Coord m(i + 8, j, k);          // constant, half active
                    acc.setValue(m, -1234.5f);
                    if ((i + j + k) % 2) acc.setValueOff(m);
                    acc.setValue(openvdb::Coord(i + 16, j, k), 0.0f); // the background, active
                    // varying
                    acc.setValue(openvdb::Coord(i + 24, j, k), float(i + 0.5 * j + 0.25 * k));
                    acc.setValue(openvdb::Coord(i, j + 8, k), 1.0e6f); // constant, large
                }
    }
    ASSERT_EQ(g->tree().leafCount(), 5u);
    const std::string dir = testsupport::tempDir("nanovdb_constant");
    for (const NanoVdbPrecision p : {NanoVdbPrecision::Fp16, NanoVdbPrecision::FpN}) {
        SCOPED_TRACE(nanoVdbPrecisionName(p));
        NanoVdbOptions o;
        o.precision = p;
        o.tolerance = 1e-3;
        const std::string path = dir + "/c_" + nanoVdbPrecisionName(p) + ".nvdb";
        writeNanoVdbAtomic(path, {g}, o);
        expectValid(path);
        // The varying leaf (range 12.25): half a 16-bit step, or FpN's tolerance relative to the
        // grid's range.
        const double bound = p == NanoVdbPrecision::Fp16
                                 ? 0.5 * 12.25 / 65535.0 * (1 + 1e-3) + 1e-6 * 12.25
                                 : o.tolerance * (1.0e6 + 1234.5) * (1 + 1e-6);
        const auto handle = nanovdb::io::readGrid(path);
        auto check = [&](const auto* ng) {
            ASSERT_NE(ng, nullptr);
            auto acc = ng->getAccessor();
            for (auto leaf = g->tree().cbeginLeaf(); leaf; ++leaf) {
                const bool varying = leaf->origin().x() == 24;
                for (openvdb::Index n = 0; n < openvdb::FloatTree::LeafNodeType::SIZE; ++n) {
                    const openvdb::Coord c = leaf->offsetToGlobalCoord(n);
                    const nanovdb::Coord nc(c.x(), c.y(), c.z());
                    const float v = acc.getValue(nc);
                    ASSERT_TRUE(std::isfinite(v)) << c;
                    if (varying)
                        EXPECT_NEAR(v, leaf->getValue(n), bound) << c;
                    else
                        ASSERT_EQ(v, leaf->getValue(n)) << c;
                    EXPECT_EQ(acc.isActive(nc), leaf->isValueOn(n)) << c;
                }
            }
        };
        if (p == NanoVdbPrecision::Fp16)
            check(handle.grid<nanovdb::Fp16>());
        else
            check(handle.grid<nanovdb::FpN>());
    }
}

TEST(NanoVdb, CoefficientsOnlyOnRequestAsASecondNamedGrid)
{
    const std::string dir = testsupport::tempDir("nanovdb_coeff");
    writeBump(dir + "/in.raw");
    ConvertOptions o = bumpOptions();
    o.coefficients = true;
    o.grid.name = "ct";
    convertToVdb(dir + "/in.raw", dir + "/ref.vdb", o);
    convertToVdb(dir + "/in.raw", dir + "/out.nvdb", o);
    expectValid(dir + "/out.nvdb");
    const auto metas = nanovdb::io::readGridMetaData(dir + "/out.nvdb");
    ASSERT_EQ(metas.size(), 2u);
    EXPECT_EQ(metas[0].gridName, "ct");
    EXPECT_EQ(metas[1].gridName, "ct_bspline_coeff");
    const openvdb::GridPtrVec ref = readGrids(dir + "/ref.vdb");
    const openvdb::FloatGrid::Ptr coeff = openvdb::gridPtrCast<openvdb::FloatGrid>(ref.at(1));
    ASSERT_EQ(coeff->getName(), "ct_bspline_coeff");
    const auto handle = nanovdb::io::readGrid(dir + "/out.nvdb", "ct_bspline_coeff");
    const nanovdb::NanoGrid<float>* g = handle.grid<float>();
    ASSERT_NE(g, nullptr);
    EXPECT_EQ(g->activeVoxelCount(), coeff->activeVoxelCount());
    EXPECT_EQ(compare(*coeff, *g, [](float, float) { return 0.0; }), 0.0);
}

TEST(NanoVdb, BadOptionsAndFailedWritesLeaveNothing)
{
    const std::string dir = testsupport::tempDir("nanovdb_bad");
    writeBump(dir + "/in.raw");
    std::ofstream(dir + "/keep.nvdb") << "existing";
    ConvertOptions o = bumpOptions();
    o.output.half = true;
    std::string m =
        testsupport::errorOf([&] { convertToVdb(dir + "/in.raw", dir + "/keep.nvdb", o); });
    EXPECT_TRUE(
        testsupport::contains(m, "keep.nvdb: --half and --compression apply to .vdb output"))
        << m;
    o = bumpOptions();
    o.output.nano.precision = NanoVdbPrecision::FpN;
    o.output.nano.tolerance = 0.0;
    m = testsupport::errorOf([&] { convertToVdb(dir + "/in.raw", dir + "/keep.nvdb", o); });
    EXPECT_TRUE(testsupport::contains(m, "keep.nvdb: NanoVDB fpn tolerance")) << m;
    o = bumpOptions();
    o.output.nanovdb = true;
    m = testsupport::errorOf([&] { convertToVdb(dir + "/in.raw", dir + "/x.vdb", o); });
    EXPECT_TRUE(testsupport::contains(m, "x.vdb: --nanovdb writes a NanoVDB file, not a .vdb"))
        << m;
    EXPECT_EQ(testsupport::readFile(dir + "/keep.nvdb"), "existing");
    for (const auto& e : std::filesystem::directory_iterator(dir))
        EXPECT_FALSE(testsupport::contains(e.path().filename().string(), ".tmp-")) << e.path();
    EXPECT_EQ(parseNanoVdbPrecision("fp16"), NanoVdbPrecision::Fp16);
    m = testsupport::errorOf([&] { parseNanoVdbPrecision("fp8"); });
    EXPECT_TRUE(testsupport::contains(m, "expected float, fp16 or fpn")) << m;
    // An interrupt before the rename leaves the old file.
    struct Stop : openvdb::util::NullInterrupter {
        bool wasInterrupted(int) override { return true; }
    } stop;
    o = bumpOptions();
    m = testsupport::errorOf([&] { convertToVdb(dir + "/in.raw", dir + "/keep.nvdb", o, &stop); });
    EXPECT_FALSE(m == "(no error)") << m;
    EXPECT_EQ(testsupport::readFile(dir + "/keep.nvdb"), "existing");
}
