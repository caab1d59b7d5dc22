// The bench's own numbers (the quick bench's computations, through the library API): the error
// ordering on Marschner-Lobb 41^3 is the expected one, the fitted convergence orders are within
// 0.1 of the theory (docs/bspline.md §6), and the closed forms it measures against are right. No
// timed assertions.
#include <splinevdb/bench/Bench.h>
#include <splinevdb/sample/Sampler.h>

#include "TestSupport.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

using namespace splinevdb;
using namespace splinevdb::bench;
using openvdb::Vec3d;

namespace {

const AccuracyRow& row(const std::vector<AccuracyRow>& rows, Filter f, Gradient g)
{
    for (const auto& r : rows)
        if (r.method.filter == f && r.method.gradient == g) return r;
    throw std::runtime_error("no row");
}

/// Central finite difference of the field's closed-form value.
Vec3d numericGradient(const TestField& f, const Vec3d& p)
{
    const double e = 1e-6;
    Vec3d g;
    for (int a = 0; a < 3; ++a) {
        Vec3d d(0.0);
        d[a] = e;
        g[a] = (f.value(p + d) - f.value(p - d)) / (2 * e);
    }
    return g;
}

} // namespace

TEST(BenchFields, ClosedFormsAreConsistent)
{
    for (const TestField& f : {marschnerLobb(41), sphereDistance(), bandLimited()}) {
        const auto pts = f.isoPoints(200, 3);
        ASSERT_EQ(pts.size(), 200u);
        for (const Vec3d& p : pts) {
            EXPECT_NEAR(f.value(p), f.iso, 1e-12) << f.name; // exactly on the surface
            const Vec3d g = f.gradient(p), n = numericGradient(f, p);
            EXPECT_LT((g - n).length(), 1e-5 * std::max(1.0, n.length()))
                << f.name; // analytic gradient
        }
    }
    // Marschner-Lobb gradient at r = 0 is finite (sinc form).
    const Vec3d g0 = marschnerLobb(41).gradient(Vec3d(0.0, 0.0, 0.3));
    EXPECT_TRUE(std::isfinite(g0[0]) && std::isfinite(g0[2]));
}

TEST(BenchFields, SampledGridHitsTheNodes)
{
    const TestField f = marschnerLobb(41);
    auto grid = sampleField(f);
    EXPECT_DOUBLE_EQ(f.spacing, 0.05);
    // Voxel (i,j,k) holds rho at -1 + 0.05 (i,j,k) (docs/bspline.md §5), margin included.
    auto acc = grid->getConstAccessor();
    for (const openvdb::Coord c :
         {openvdb::Coord(0, 0, 0), openvdb::Coord(40, 20, 7), openvdb::Coord(-16, 56, 3)}) {
        const Vec3d w = grid->transform().indexToWorld(c);
        EXPECT_NEAR(w[0], -1 + 0.05 * c.x(), 1e-12);
        EXPECT_NEAR(acc.getValue(c), f.value(w), 1e-6);
    }
}

TEST(BenchHelpers, AngleAndOrder)
{
    EXPECT_NEAR(angleBetween(Vec3d(1, 0, 0), Vec3d(0, 1, 0)), M_PI / 2, 1e-15);
    // atan2 keeps tiny angles
    EXPECT_NEAR(angleBetween(Vec3d(1, 0, 0), Vec3d(1, 1e-9, 0)), 1e-9, 1e-20);
    EXPECT_NEAR(angleBetween(Vec3d(1, 0, 0), Vec3d(-2, 0, 0)), M_PI, 1e-15);
    EXPECT_NEAR(fittedOrder({0.1, 0.05, 0.025}, {3e-3, 3e-3 / 16, 3e-3 / 256}), 4.0, 1e-12);
    // all but nearest/analytic
    EXPECT_EQ(allMethods().size(), allFilters().size() * allGradients().size() - 1);
}

TEST(BenchNumbers, MarschnerLobbOrderingMatchesTheory)
{
    const auto rows = measureAccuracy(marschnerLobb(41), allMethods(), 4000, 2000);
    const AccuracyRow& interp = row(rows, Filter::BSplineInterp, Gradient::Analytic);
    const AccuracyRow& approx = row(rows, Filter::BSplineApprox, Gradient::Analytic);
    for (const auto& r : rows) {
        std::printf("%-32s value RMS %.3e max %.3e  normal mean %6.2f p95 %6.2f max %6.1f deg\n",
                    methodName(r.method).c_str(), r.valueRms, r.valueMax, r.angleMean, r.angleP95,
                    r.angleMax);
        // Interpolating B-spline best: lowest value error of every filter, lowest normal error of
        // every pair.
        if (r.method.filter != Filter::BSplineInterp) {
            EXPECT_LT(interp.valueRms, r.valueRms) << methodName(r.method);
            EXPECT_LT(interp.valueMax, r.valueMax) << methodName(r.method);
        }
        if (r.method.filter != interp.method.filter
            || r.method.gradient != interp.method.gradient) {
            EXPECT_LT(interp.angleMean, r.angleMean) << methodName(r.method);
        }
        // Approximating B-spline worst in value among the filters that reconstruct (order >= 2;
        // nearest is order 1).
        if (r.method.filter != Filter::BSplineApprox && r.method.filter != Filter::Nearest) {
            EXPECT_GT(approx.valueRms, r.valueRms) << methodName(r.method);
        }
    }
    // The paper's point on the interpolating spline: analytic < improved central < central (normal
    // error).
    EXPECT_LT(interp.angleMean,
              row(rows, Filter::BSplineInterp, Gradient::ImprovedCentral).angleMean);
    EXPECT_LT(row(rows, Filter::BSplineInterp, Gradient::ImprovedCentral).angleMean,
              row(rows, Filter::BSplineInterp, Gradient::Central).angleMean);
}

TEST(BenchNumbers, ConvergenceOrdersWithinTenthOfTheory)
{
    const auto rows = measureConvergence(false);
    int checked = 0;
    for (const auto& c : rows) {
        std::printf("%-32s %-8s order %.3f (theory %.0f)\n", methodName(c.method).c_str(),
                    c.ofValue ? "value" : "gradient", c.order, c.theory);
        ASSERT_GT(c.theory, 0.0);
        EXPECT_NEAR(c.order, c.theory, 0.1)
            << methodName(c.method) << (c.ofValue ? " value" : " gradient");
        ++checked;
    }
    // interp value/gradient, approx value/gradient, 2 central differences, Catmull-Rom
    EXPECT_EQ(checked, 7);
}

TEST(BenchNumbers, ToleranceSweepIsMonotone)
{
    TestField f = marschnerLobb(41);
    f.margin = 0;
    auto grid = sampleField(f);
    const auto rows = measureTolerance(*grid, {1e-2, 1e-4, 1e-6}, 5000);
    ASSERT_EQ(rows.size(), 3u);
    for (std::size_t i = 0; i < rows.size(); ++i) {
        EXPECT_LE(rows[i].maxError, rows[i].tolerance) << rows[i].tolerance;
        if (i) {
            EXPECT_GT(rows[i].activeVoxels, rows[i - 1].activeVoxels);
            EXPECT_LE(rows[i].maxError, rows[i - 1].maxError);
        }
    }
}

TEST(BenchNumbers, FloatAgreesWithDouble)
{
    const TestField f = marschnerLobb(41);
    auto grid = sampleField(f);
    openvdb::FloatGrid::Ptr c;
    measureGrid(f.name, *grid, &c);
    for (const auto& p : measurePrecision(*grid, *c, allMethods(), 2000)) {
        EXPECT_LT(p.valueMax, 1e-5) << methodName(p.method);
        EXPECT_LT(p.gradientMax, 1e-5) << methodName(p.method);
    }
}

// The subcommand end to end: Markdown on stdout, the CSV files, quiet when not on a terminal,
// and the plots when /usr/bin/python3 has matplotlib. Nothing is timed.
TEST(BenchCli, QuickWritesTableCsvAndPlots)
{
    const std::string cli = testsupport::cliPath();
    if (cli.empty()) GTEST_SKIP() << "the CLI is not built";
    const std::string dir = testsupport::tempDir("bench_cli");
    const std::string py = testsupport::systemPython("matplotlib");
    const auto r = testsupport::run(cli + " bench --quick --no-ct --out " + dir + "/out"
                                    + (py.empty() ? std::string(" --no-plots") : std::string()));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_NE(r.out.find("| filter | gradient | value RMS"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("| bspline-interp | analytic |"), std::string::npos);
    EXPECT_EQ(r.err.find('%'), std::string::npos)
        << "progress printed although stderr is not a terminal: " << r.err;
    for (const char* f : {"accuracy.csv", "speed.csv", "precision.csv", "grids.csv",
                          "convergence.csv", "tolerance.csv"})
        EXPECT_TRUE(testsupport::exists(dir + "/out/" + f)) << f;
    // One accuracy row per field x valid pair, plus the header.
    const std::string acc = testsupport::readFile(dir + "/out/accuracy.csv");
    EXPECT_EQ(std::count(acc.begin(), acc.end(), '\n'),
              std::ptrdiff_t(1 + 4 * allMethods().size()));
    if (!py.empty()) {
        for (const char* f : {"pareto.png", "convergence.png", "tolerance.png"})
            EXPECT_TRUE(testsupport::exists(dir + "/out/" + f)) << f;
    }
}
