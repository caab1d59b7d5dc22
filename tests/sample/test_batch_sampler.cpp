// BatchSampler: every result bit-for-bit the Sampler's at that point, in the caller's order.
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/sample/BatchSampler.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/util/Error.h>

#include "GridFixtures.h"

#include <gtest/gtest.h>

#include <openvdb/math/Maps.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

using namespace splinevdb;

namespace {

openvdb::FloatGrid::Ptr rotatedGrid()
{
    auto g = fixtures::gridFromFunction(
        [](int i, int j, int k) {
            return std::sin(0.3 * i) * std::cos(0.2 * j + 0.1 * k) + 0.01 * k;
        },
        openvdb::Coord(-5, 0, 3), openvdb::Coord(30, 26, 40));
    openvdb::Mat4d m = openvdb::Mat4d::identity();
    m.setToRotation(openvdb::Vec3d(1, 2, 0.5).unit(), 0.7);
    m.preScale(openvdb::Vec3d(0.5, 1.5, 2.0));
    m.setTranslation(openvdb::Vec3d(3, -1, 2));
    g->setTransform(openvdb::math::Transform::Ptr(new openvdb::math::Transform(
        openvdb::math::MapBase::Ptr(new openvdb::math::AffineMap(m)))));
    return g;
}

bool same(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expectSameAsSampler(const Sampler& proto, const std::vector<openvdb::Vec3d>& pts, bool world)
{
    const std::size_t n = pts.size();
    BatchSampler batch(proto);
    std::vector<float> v(n), g(3 * n), vh(n), gh(3 * n), h(9 * n), vo(n);
    batch.evaluate(pts.data(), n, world, v.data(), g.data());
    batch.evaluate(pts.data(), n, world, vo.data());
    const bool hess = hasHessian(proto.filter());
    if (hess) batch.evaluate(pts.data(), n, world, vh.data(), gh.data(), h.data());
    Sampler s(proto);
    for (std::size_t i = 0; i < n; ++i) {
        const Sample e = world ? s.sampleWorld(pts[i]) : s.sample(pts[i]);
        ASSERT_TRUE(same(v[i], e.value)) << i << ": " << v[i] << " vs " << e.value;
        for (int c = 0; c < 3; ++c) ASSERT_TRUE(same(g[3 * i + c], e.gradient[c])) << i;
        const float ev =
            s.value(world ? proto.dataGrid().transform().worldToIndex(pts[i]) : pts[i]);
        ASSERT_TRUE(same(vo[i], ev)) << i;
        if (!hess) continue;
        const SampleHessian eh = world ? s.sampleHessianWorld(pts[i]) : s.sampleHessian(pts[i]);
        ASSERT_TRUE(same(vh[i], eh.value)) << i;
        for (int c = 0; c < 3; ++c) ASSERT_TRUE(same(gh[3 * i + c], eh.gradient[c])) << i;
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b)
                ASSERT_TRUE(same(h[9 * i + 3 * a + b], eh.hessian(a, b))) << i;
    }
}

} // namespace

TEST(BatchSampler, DensePointsMatchTheSamplerInIndexAndWorldSpace)
{
    const auto grid = rotatedGrid();
    const auto coeff = buildCoefficients(*grid);
    const auto pts =
        fixtures::randomPoints(50000, openvdb::Vec3d(-8, -3, 0), openvdb::Vec3d(34, 30, 44), 3);
    for (Filter f : {Filter::BSplineInterp, Filter::Trilinear, Filter::CatmullRom}) {
        for (Gradient g : {Gradient::Analytic, Gradient::Central, Gradient::None}) {
            const Sampler proto(*grid, coeff.get(), f, g);
            expectSameAsSampler(proto, pts, false);
            std::vector<openvdb::Vec3d> world(pts.size());
            for (std::size_t i = 0; i < pts.size(); ++i)
                world[i] = grid->transform().indexToWorld(pts[i]);
            expectSameAsSampler(proto, world, true);
        }
    }
}

TEST(BatchSampler, DenseLeafBlocksEqualTheSamplerAcrossLeavesTilesAndBackground)
{
    // The cubic B-spline paths evaluate on dense copies of each leaf and its neighbours' first
    // voxels: stencils that cross leaf boundaries, read active tiles (a 32^3 tile region beside
    // the leaves) or the background far away, all bit-for-bit the Sampler's.
    auto grid = fixtures::gridFromFunction(
        [](int i, int j, int k) { return std::cos(0.4 * i + 0.1 * j) - 0.02 * k; },
        openvdb::Coord(-9, -4, 1), openvdb::Coord(21, 19, 30), 0.5f);
    grid->tree().fill(openvdb::CoordBBox(openvdb::Coord(32, 0, 0), openvdb::Coord(63, 31, 31)),
                      2.0f, true);
    ASSERT_GT(grid->tree().activeTileCount(), 0u);
    const auto coeff = buildCoefficients(*grid);
    auto pts =
        fixtures::randomPoints(40000, openvdb::Vec3d(-14, -9, -4), openvdb::Vec3d(70, 36, 36), 11);
    // Points on and near leaf faces and voxel centres (t = 0 exactly, and just below a face).
    for (int i = -16; i <= 40; ++i) {
        pts.emplace_back(double(i), 3.0, 7.0);
        pts.emplace_back(i * 8.0 - 1e-9, 8.0 + 1e-12, i * 0.5);
        pts.emplace_back(7.999999999, double(i) + 0.25, 15.0);
    }
    for (int i = 0; i < 64; ++i)
        pts.emplace_back(200.0 + 0.1 * i, -100.0, 3.0); // background only, one leaf
    grid->setTransform(openvdb::math::Transform::createLinearTransform(0.75));
    for (Filter f : {Filter::BSplineInterp, Filter::BSplineApprox})
        for (Gradient g : {Gradient::Analytic, Gradient::None}) {
            const Sampler proto(*grid, coeff.get(), f, g);
            expectSameAsSampler(proto, pts, false);
            std::vector<openvdb::Vec3d> world(pts.size());
            for (std::size_t i = 0; i < pts.size(); ++i)
                world[i] = grid->transform().indexToWorld(pts[i]);
            expectSameAsSampler(proto, world, true);
        }
}

TEST(BatchSampler, RayOrderedPointsAndAFrustumMapEqualTheSampler)
{
    // Points in the order a ray marcher asks for them, through a non-linear (frustum) map: the
    // inverse map and the gradient's mapping are the virtual ones there.
    auto grid = rotatedGrid();
    const auto coeff = buildCoefficients(*grid);
    std::vector<openvdb::Vec3d> pts;
    for (int r = 0; r < 200; ++r)
        for (int s = 0; s < 60; ++s)
            pts.emplace_back(-3.0 + 0.5 * s, 0.13 * r, 40.0 - 0.21 * r - 0.4 * s);
    const Sampler linear(*grid, coeff.get(), Filter::BSplineInterp, Gradient::Analytic);
    expectSameAsSampler(linear, pts, false);
    grid->setTransform(openvdb::math::Transform::createFrustumTransform(
        openvdb::BBoxd(openvdb::Vec3d(-8, -3, 0), openvdb::Vec3d(34, 30, 44)), 0.8, 10.0, 0.5));
    const Sampler frustum(*grid, coeff.get(), Filter::BSplineInterp, Gradient::Analytic);
    std::vector<openvdb::Vec3d> world(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) world[i] = grid->transform().indexToWorld(pts[i]);
    expectSameAsSampler(frustum, world, true);
}

TEST(BatchSampler, SpreadPointsTakeTheSortAndKeepTheCallersOrder)
{
    // A few points spread over far more leaves than there are points (the sort path), some
    // repeated.
    const auto grid = rotatedGrid();
    const auto coeff = buildCoefficients(*grid);
    auto pts = fixtures::randomPoints(300, openvdb::Vec3d(-1e5, -2e4, -3e5),
                                      openvdb::Vec3d(1e5, 5e4, 1e5), 5);
    const auto near =
        fixtures::randomPoints(300, openvdb::Vec3d(-8, -3, 0), openvdb::Vec3d(34, 30, 44), 6);
    pts.insert(pts.end(), near.begin(), near.end());
    pts.push_back(pts[7]);
    pts.push_back(pts[400]);
    const Sampler proto(*grid, coeff.get(), Filter::BSplineInterp, Gradient::Analytic);
    expectSameAsSampler(proto, pts, false);
}

TEST(BatchSampler, BadPointIsNamedAndNothingIsWritten)
{
    const auto grid = rotatedGrid();
    const Sampler proto(*grid, nullptr, Filter::Trilinear, Gradient::Analytic);
    BatchSampler batch(proto);
    std::vector<openvdb::Vec3d> pts =
        fixtures::randomPoints(10000, openvdb::Vec3d(0), openvdb::Vec3d(20), 7);
    pts[6000][1] = std::numeric_limits<double>::quiet_NaN();
    pts[9000][0] = 1e300;
    std::vector<float> v(pts.size(), -7.0f), g(3 * pts.size(), -7.0f);
    try {
        batch.evaluate(pts.data(), pts.size(), false, v.data(), g.data());
        FAIL() << "a NaN point was accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("point 6000 "), std::string::npos) << e.what();
    }
    for (float x : v) ASSERT_EQ(x, -7.0f);
    pts[6000][1] = 1.0;
    EXPECT_THROW(batch.evaluate(pts.data(), pts.size(), true, v.data(), g.data()), Error);
    batch.evaluate(pts.data(), 0, false, v.data()); // no points: nothing to do
}
