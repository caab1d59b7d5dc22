// Numerical stability of the core at the extremes: huge, tiny and
// subnormal values, mixed magnitudes, thin and far-away grids, extreme voxel sizes.
#include <splinevdb/coeff/Prefilter.h>
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/grid/DenseVolume.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/util/Error.h>

#include "GridFixtures.h"

#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <limits>
#include <vector>

using namespace splinevdb;
using openvdb::Coord;
using openvdb::Vec3d;

namespace {

/// Max relative deviation from the interpolation condition at every node of a 1D float line.
double interpolationError(const std::vector<float>& f, const std::vector<float>& c)
{
    const std::size_t n = f.size();
    auto m = [&](long k) {
        const long p = 2 * (long(n) - 1);
        k = ((k % p) + p) % p;
        return double(c[std::size_t(k < long(n) ? k : p - k)]);
    };
    double err = 0, range = 0;
    for (float v : f) range = std::max(range, std::abs(double(v)));
    for (std::size_t k = 0; k < n; ++k)
        err =
            std::max(err, std::abs((m(long(k) - 1) + 4 * m(long(k)) + m(long(k) + 1)) / 6 - f[k]));
    return err / range;
}

} // namespace

TEST(Extremes, HugeTinyAndSubnormalLinesKeepTheirRelativeAccuracy)
{
    for (double scale : {1e37, 1e-30, 1e-40 /* subnormal in float */, 1.0}) {
        std::vector<float> f(200);
        for (std::size_t k = 0; k < f.size(); ++k)
            f[k] = float(scale * (1.5 + std::sin(0.37 * double(k))));
        std::vector<float> c = f;
        prefilterLine(c.data(), c.size(), 1);
        for (float v : c) ASSERT_TRUE(std::isfinite(v));
        // subnormal floats carry fewer significant bits: 1e-40 has about 17 of 24
        const double tol = scale < 1e-38 ? 1e-4 : 1e-6;
        EXPECT_LE(interpolationError(f, c), tol) << "scale " << scale;
    }
}

TEST(Extremes, OverflowIsAnErrorNotAnInfinity)
{
    // a checkerboard gains 27x in 3D: 1e37 fits float after the gain, 2e37 does not
    const std::size_t n = 6;
    for (float amp : {1e37f, 2e37f}) {
        std::vector<float> v(n * n * n);
        for (std::size_t k = 0; k < n; ++k)
            for (std::size_t j = 0; j < n; ++j)
                for (std::size_t i = 0; i < n; ++i)
                    v[i + n * (j + n * k)] = ((i + j + k) % 2 ? -amp : amp);
        if (amp == 1e37f) {
            prefilterVolume(v.data(), n, n, n);
            EXPECT_NEAR(v[0] / 27e37f, 1.0f, 1e-5f);
        } else {
            EXPECT_THROW(prefilterVolume(v.data(), n, n, n), Error);
        }
    }
}

TEST(Extremes, MixedMagnitudesStayFiniteAndBounded)
{
    // 1e30 next to 1e-30 in one sparse grid. The coefficient tolerance is relative
    // to the grid's data range, so the tiny values are exact only to tol * 1e30. The
    // coefficients are those of the whole line (the huge values' response decays as
    // |z|^d with the distance d, and so does the float rounding of its cancellation in
    // the reconstruction): at d voxels the error is below tol * 1e30 * |z|^(d - H).
    auto grid = openvdb::FloatGrid::create(0.0f);
    auto acc = grid->getAccessor();
    for (int i = 0; i < 60; ++i) acc.setValue(Coord(i, 0, 0), i < 5 ? 1e30f : 1e-30f);
    CoefficientOptions o;
    o.relTolerance = 1e-6;
    auto coeffs = buildCoefficients(*grid, o);
    const int H = coefficientHalo(o.relTolerance);
    Sampler s(*grid, coeffs.get(), Filter::BSplineInterp, Gradient::Analytic);
    for (int i = 0; i < 60; ++i) {
        const Sample r = s.sample(Vec3d(i, 0, 0));
        ASSERT_TRUE(std::isfinite(r.value) && std::isfinite(r.gradient[0])
                    && std::isfinite(r.gradient[1]));
        const double err = std::abs(double(r.value) - acc.getValue(Coord(i, 0, 0)));
        EXPECT_LE(err, o.relTolerance * 1e30) << i;
        const int d = i - 4;
        if (d > H) {
            EXPECT_LE(err, o.relTolerance * 1e30 * std::pow(-kBSplinePole, d - H)) << i;
        }
    }
}

TEST(Extremes, ThinGridsOfOneTwoThreeVoxels)
{
    for (int thickness : {1, 2, 3}) {
        auto grid =
            fixtures::gridFromFunction([](int i, int j, int) { return 1.0 + 0.1 * i - 0.05 * j; },
                                       Coord(0, 0, 0), Coord(20, 20, thickness - 1), 0.5f);
        auto coeffs = buildCoefficients(*grid);
        Sampler s(*grid, coeffs.get(), Filter::BSplineInterp, Gradient::Analytic);
        auto acc = grid->getConstAccessor();
        for (int k = -1; k <= thickness; ++k)
            for (int i = 2; i < 19; i += 4)
                ASSERT_NEAR(s.value(Vec3d(i, 7, k)), acc.getValue(Coord(i, 7, k)), 5e-6)
                    << thickness;
    }
}

TEST(Extremes, FarFromTheOriginAndNegativeCoordinates)
{
    const int far = (1 << 30) - 40;
    for (const Coord c : {Coord(far, -far, 12), Coord(-37, -5, -90)}) {
        auto grid = fixtures::gridFromFunction(
            [&](int i, int j, int k) {
                return std::sin(0.3 * (i - c.x())) + 0.1 * (j - c.y()) + 0.01 * (k - c.z());
            },
            c, c.offsetBy(15, 15, 15));
        auto coeffs = buildCoefficients(*grid);
        Sampler s(*grid, coeffs.get(), Filter::BSplineInterp, Gradient::Analytic,
                  Precision::Double);
        auto acc = grid->getConstAccessor();
        for (int i = 0; i < 16; i += 3) {
            const Coord q = c.offsetBy(i, 7, 9);
            ASSERT_NEAR(s.value(Vec3d(q.x(), q.y(), q.z())), acc.getValue(q), 2e-6) << q;
        }
        // gradient of the linear y part, at a cell centre
        const Sample r = s.sample(Vec3d(c.x() + 7.5, c.y() + 7.5, c.z() + 7.5));
        EXPECT_NEAR(r.gradient[1], 0.1, 1e-4);
    }
}

TEST(Extremes, VoxelSizesFromMicrometresToMegametres)
{
    // OpenVDB 10 cannot hold a 1e-6 voxel (its maps need a determinant >= 3e-15):
    // makeTransform says so clearly; 2e-5 (the smallest isotropic size it takes) and 1e6 work.
    VolumeGeometry tiny;
    tiny.spacing = Vec3d(1e-6);
    try {
        makeTransform(tiny);
        FAIL() << "expected an error for 1e-6 voxels";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("too small for OpenVDB"), std::string::npos)
            << e.what();
    }
    for (double h : {2e-5, 1e6}) {
        auto grid = fixtures::gridFromFunction(
            [](int i, int j, int k) { return 2.0 * i - j + 0.5 * k; }, Coord(-20), Coord(20));
        VolumeGeometry geo;
        geo.spacing = Vec3d(h);
        grid->setTransform(makeTransform(geo));
        auto coeffs = buildCoefficients(*grid);
        Sampler s(*grid, coeffs.get(), Filter::BSplineInterp, Gradient::Analytic);
        const Sample r = s.sampleWorld(Vec3d(0.3, -1.2, 2.5) * h);
        // index gradient (2, -1, 0.5) divided by the voxel size
        EXPECT_NEAR(r.gradient[0] * h, 2.0, 1e-4);
        EXPECT_NEAR(r.gradient[1] * h, -1.0, 1e-4);
        EXPECT_NEAR(r.gradient[2] * h, 0.5, 1e-4);
        EXPECT_NEAR(r.value, 2.0 * 0.3 + 1.2 + 0.5 * 2.5, 1e-4);
    }
}

TEST(Extremes, SamplerNeverReturnsNaNFromFiniteCoefficients)
{
    // large finite coefficients of both signs: sums of up to 216 taps stay finite
    auto grid = fixtures::gridFromFunction(
        [](int i, int j, int k) { return ((i + j + k) % 2 ? -1e36 : 1e36); }, Coord(0), Coord(11));
    auto coeffs = buildCoefficients(*grid);
    const auto pts = fixtures::randomPoints(2000, Vec3d(-3), Vec3d(14), 21);
    for (Filter f : allFilters())
        for (Gradient g : allGradients()) {
            if (!isValidPair(f, g)) continue;
            Sampler s(*grid, coeffs.get(), f, g);
            for (const auto& p : pts) {
                const Sample r = s.sample(p);
                ASSERT_TRUE(std::isfinite(r.value))
                    << filterName(f) << " " << gradientName(g) << " " << p;
                ASSERT_TRUE(std::isfinite(r.gradient[0]) && std::isfinite(r.gradient[1])
                            && std::isfinite(r.gradient[2]));
            }
        }
}

TEST(Extremes, ConstantVolumesAndSingleVoxels)
{
    // a constant active block over a different background: the spline is the constant inside
    auto grid =
        fixtures::gridFromFunction([](int, int, int) { return 7.0; }, Coord(0), Coord(39), -1.0f);
    auto coeffs = buildCoefficients(*grid);
    Sampler s(*grid, coeffs.get(), Filter::BSplineInterp, Gradient::Analytic);
    const Sample r = s.sample(Vec3d(19.3, 20.7, 18.1));
    EXPECT_NEAR(r.value, 7.0f, 1e-5f);
    EXPECT_NEAR(r.gradient.length(), 0.0f, 1e-4f);
    // one active voxel: the interpolating spline returns it and the background around
    auto one = openvdb::FloatGrid::create(0.25f);
    one->tree().setValue(Coord(-3, 8, 100), 4.0f);
    auto c1 = buildCoefficients(*one);
    Sampler s1(*one, c1.get(), Filter::BSplineInterp, Gradient::Analytic);
    EXPECT_NEAR(s1.value(Vec3d(-3, 8, 100)), 4.0f, 1e-5f);
    EXPECT_NEAR(s1.value(Vec3d(-2, 8, 100)), 0.25f, 1e-5f);
    EXPECT_NEAR(s1.value(Vec3d(-3, 8, 130)), 0.25f, 1e-6f);
}
