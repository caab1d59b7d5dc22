// Point parsing, output format and the probe pipeline behind `splinevdb sample`.
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/probe/PointProbe.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/write/GridFile.h>

#include "TestSupport.h"

#include <functional>
#include <sstream>

using namespace splinevdb;

namespace {

using testsupport::contains;
using testsupport::errorOf;

std::vector<openvdb::Vec3d> parse(const std::string& text)
{
    std::istringstream in(text);
    return readPoints(in, "pts.txt");
}

/// v = i + 10 j + 100 k on [0,7]^3, spacing 2 in x.
openvdb::FloatGrid::Ptr rampGrid()
{
    initialize();
    auto g = openvdb::FloatGrid::create(0.0f);
    g->setName("ramp");
    auto acc = g->getAccessor();
    for (int k = 0; k < 8; ++k)
        for (int j = 0; j < 8; ++j)
            for (int i = 0; i < 8; ++i)
                acc.setValue(openvdb::Coord(i, j, k), float(i + 10 * j + 100 * k));
    openvdb::Mat4d m = openvdb::Mat4d::identity();
    m(0, 0) = 2.0;
    g->setTransform(openvdb::math::Transform::createLinearTransform(m));
    return g;
}

} // namespace

TEST(ReadPoints, SkipsBlankLinesAndComments)
{
    const auto p =
        parse("# header\n\n1 2 3\n  4.5\t-6e-1 , 7  # trailing comment\n\r\n-0 1e3 2\r\n");
    ASSERT_EQ(p.size(), 3u);
    EXPECT_EQ(p[0], openvdb::Vec3d(1, 2, 3));
    EXPECT_EQ(p[1], openvdb::Vec3d(4.5, -0.6, 7));
    EXPECT_EQ(p[2], openvdb::Vec3d(0, 1000, 2));
    EXPECT_TRUE(parse("").empty());
}

TEST(ReadPoints, MalformedLinesNameTheLine)
{
    std::string m = errorOf([] { parse("1 2 3\n\n1 2\n"); });
    EXPECT_TRUE(contains(m, "pts.txt") && contains(m, "line 3") && contains(m, "found 2 numbers"))
        << m;
    m = errorOf([] { parse("1 2 3 4\n"); });
    EXPECT_TRUE(contains(m, "line 1") && contains(m, "more than three")) << m;
    m = errorOf([] { parse("1 2 3\n1 x 3\n"); });
    EXPECT_TRUE(contains(m, "line 2") && contains(m, "'x'")) << m;
    m = errorOf([] { parse("1 2 3abc\n"); });
    EXPECT_TRUE(contains(m, "'3abc'")) << m;
    m = errorOf([] { parse("nan 0 0\n"); });
    EXPECT_TRUE(contains(m, "finite")) << m;
    m = errorOf([] { parse("1e999 0 0\n"); });
    EXPECT_TRUE(contains(m, "finite")) << m;
}

TEST(WriteSamples, NineSignificantDigits)
{
    Sample s;
    s.value = 1.0f / 3.0f;
    s.gradient = openvdb::Vec3f(1e-8f, -2.5f, 123456789.0f);
    std::ostringstream out;
    writeSamples(out, {openvdb::Vec3d(0.1, 2, -3)}, {s});
    EXPECT_EQ(out.str(), "0.1 2 -3 0.333333343 9.99999994e-09 -2.5 123456792\n");
}

TEST(SelectDataGrid, SkipsCoefficientGrids)
{
    auto data = rampGrid();
    auto coeff = buildCoefficients(*data);
    const openvdb::GridPtrVec grids{coeff, data};
    EXPECT_EQ(selectDataGrid(grids, "", "f.vdb")->getName(), "ramp");
    EXPECT_EQ(selectDataGrid(grids, coeff->getName(), "f.vdb")->getName(), coeff->getName());
    EXPECT_THROW(selectDataGrid(grids, "nope", "f.vdb"), Error);
}

TEST(ProbeFile, TrilinearReproducesALinearFieldInBothSpaces)
{
    const std::string dir = testsupport::tempDir("probe_file");
    writeGridsAtomic(dir + "/r.vdb", {rampGrid()});
    ProbeOptions opt;
    opt.filter = Filter::Trilinear;
    opt.gradient = Gradient::Analytic;
    std::istringstream pts("1 2 3\n2.5 3.25 4.75\n");
    std::ostringstream out;
    const ProbeReport rep = probeFile(dir + "/r.vdb", pts, "pts", out, opt);
    EXPECT_EQ(rep.points, 2u);
    EXPECT_EQ(rep.gridName, "ramp");
    EXPECT_EQ(out.str(), "1 2 3 321 1 10 100\n2.5 3.25 4.75 510 1 10 100\n");

    opt.space = Space::World; // x world = 2 i: gradient along x halves
    std::istringstream wpts("5 3.25 4.75\n");
    std::ostringstream wout;
    probeFile(dir + "/r.vdb", wpts, "pts", wout, opt);
    EXPECT_EQ(wout.str(), "5 3.25 4.75 510 0.5 10 100\n");

    opt.filter = Filter::Nearest;
    opt.gradient = Gradient::Analytic;
    std::istringstream none("0 0 0\n");
    EXPECT_THROW(probeFile(dir + "/r.vdb", none, "pts", wout, opt), Error);
}

TEST(ProbeFile, ReusesStoredCoefficientsOnlyWhenTolerantEnough)
{
    const std::string dir = testsupport::tempDir("probe_coeff");
    auto data = rampGrid();
    CoefficientOptions co;
    co.relTolerance = 1e-4;
    writeGridsAtomic(dir + "/c.vdb", {data, buildCoefficients(*data, co)});
    ProbeOptions opt;
    opt.filter = Filter::BSplineInterp;
    opt.coeffTolerance = 1e-3;
    std::istringstream a("3 3 3\n");
    std::ostringstream out;
    ProbeReport rep = probeFile(dir + "/c.vdb", a, "pts", out, opt);
    EXPECT_TRUE(rep.reusedCoefficients);
    EXPECT_FALSE(rep.builtCoefficients);
    // Interpolating: the value at a node is the sample.
    float x, y, z, v;
    std::istringstream(out.str()) >> x >> y >> z >> v;
    EXPECT_NEAR(v, 333.0f, 333.0f * 1e-3f);

    opt.coeffTolerance = 1e-6; // stricter than the stored grid: build new ones
    std::istringstream b("3 3 3\n");
    rep = probeFile(dir + "/c.vdb", b, "pts", out, opt);
    EXPECT_FALSE(rep.reusedCoefficients);
    EXPECT_TRUE(rep.builtCoefficients);
}
