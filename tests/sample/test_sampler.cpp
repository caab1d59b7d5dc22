// Sampler: reconstruction identities, gradient estimators, Hessian, world space,
// stencil gathering across leaves and tiles, threads.
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/sample/Kernels.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/util/Error.h>

#include "GridFixtures.h"

#include <gtest/gtest.h>
#include <openvdb/math/Maps.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <limits>

using namespace splinevdb;
using openvdb::Coord;
using openvdb::Vec3d;

namespace {

double smooth(int i, int j, int k)
{
    return std::sin(0.3 * i) * std::cos(0.2 * j) + 0.05 * k * k - 0.1 * i * k;
}
double noise(int i, int j, int k)
{
    unsigned h = (unsigned(i) * 73856093u) ^ (unsigned(j) * 19349663u) ^ (unsigned(k) * 83492791u);
    h = (h ^ (h >> 13)) * 1274126177u;
    return double(h & 0xffff) / 65535.0 - 0.5;
}

/// Reference value from the kernel function itself, tap by tap via getValue.
double kernelValue(const openvdb::FloatGrid& g, Filter f, const Vec3d& p)
{
    auto acc = g.getConstAccessor();
    if (f == Filter::Nearest)
        return acc.getValue(Coord(int(std::floor(p[0] + 0.5)), int(std::floor(p[1] + 0.5)),
                                  int(std::floor(p[2] + 0.5))));
    auto K = [f](double x) {
        switch (f) {
        case Filter::Trilinear:
            return std::max(0.0, 1.0 - std::abs(x));
        case Filter::CatmullRom:
            return kernels::mitchellNetravali(x, 0.0, 0.5);
        case Filter::Mitchell:
            return kernels::mitchellNetravali(x, 1.0 / 3, 1.0 / 3);
        default:
            return kernels::bspline3(x);
        }
    };
    double s = 0;
    const Coord b(int(std::floor(p[0])), int(std::floor(p[1])), int(std::floor(p[2])));
    for (int i = -2; i <= 3; ++i)
        for (int j = -2; j <= 3; ++j)
            for (int k = -2; k <= 3; ++k) {
                const Coord c = b.offsetBy(i, j, k);
                s += acc.getValue(c) * K(p[0] - c.x()) * K(p[1] - c.y()) * K(p[2] - c.z());
            }
    return s;
}

struct Fixture {
    openvdb::FloatGrid::Ptr data, coeffs;
    Fixture(const std::function<double(int, int, int)>& f, Coord lo, Coord hi, float bg = 0.0f)
    {
        data = fixtures::gridFromFunction(f, lo, hi, bg);
        CoefficientOptions o;
        o.relTolerance = 1e-7;
        coeffs = buildCoefficients(*data, o);
    }
    Sampler sampler(Filter f, Gradient g, Precision p = Precision::Float) const
    {
        return Sampler(*data, coeffs.get(), f, g, p);
    }
};

} // namespace

TEST(Sampler, MatchesKernelSumsAcrossLeavesAndTiles)
{
    // data across several leaves, plus an active constant tile next to them
    auto grid = fixtures::gridFromFunction(noise, Coord(-5, -3, -9), Coord(13, 12, 6), 0.25f);
    grid->tree().addTile(1, Coord(16, 0, 0), 0.75f, true); // an 8^3 tile at x in [16,24)
    CoefficientOptions o;
    o.relTolerance = 1e-7;
    auto coeffs = buildCoefficients(*grid, o);
    const auto pts = fixtures::randomPoints(400, Vec3d(-7, -5, -11), Vec3d(25, 14, 8), 5);
    for (Filter f : allFilters()) {
        Sampler s(*grid, coeffs.get(), f, Gradient::None);
        const openvdb::FloatGrid& src = needsCoefficients(f) ? *coeffs : *grid;
        for (const auto& p : pts)
            ASSERT_NEAR(s.value(p), kernelValue(src, f, p), 2e-6) << filterName(f) << " " << p;
    }
}

TEST(Sampler, InterpolatingFiltersReturnTheDataAtNodes)
{
    Fixture fx(noise, Coord(0, 0, 0), Coord(11, 9, 10), 0.1f);
    auto acc = fx.data->getConstAccessor();
    for (Filter f :
         {Filter::Nearest, Filter::Trilinear, Filter::CatmullRom, Filter::BSplineInterp}) {
        Sampler s = fx.sampler(f, Gradient::None);
        for (int i = -2; i <= 13; i += 1)
            for (int j = -1; j <= 10; j += 3)
                for (int k = -1; k <= 11; k += 2)
                    ASSERT_NEAR(s.value(Vec3d(i, j, k)), acc.getValue(Coord(i, j, k)), 2e-6)
                        << filterName(f) << " at " << Coord(i, j, k);
    }
    // the approximating filters smooth: at a noisy node they differ from the data
    Sampler a = fx.sampler(Filter::BSplineApprox, Gradient::None);
    double maxDiff = 0;
    for (int i = 1; i < 10; ++i)
        maxDiff = std::max(
            maxDiff, double(std::abs(a.value(Vec3d(i, 4, 5)) - acc.getValue(Coord(i, 4, 5)))));
    EXPECT_GT(maxDiff, 1e-2);
}

TEST(Sampler, ConstantAndLinearReproduction)
{
    const double gx = 0.3, gy = -1.25, gz = 2.0;
    Fixture lin([&](int i, int j, int k) { return 1.0 + gx * i + gy * j + gz * k; },
                Coord(-20, -20, -20), Coord(20, 20, 20));
    // 17 voxels from the data's edge, where the jump to the background has decayed
    // below 1e-7 (docs/bspline.md §4); float storage, relative to |f| <= 72
    const auto pts = fixtures::randomPoints(100, Vec3d(-3, -3, -3), Vec3d(3, 3, 3), 2);
    const double tol = 1e-6 * 72.0;
    for (Filter f : allFilters()) {
        for (Gradient g : allGradients()) {
            if (!isValidPair(f, g)) continue;
            Sampler s = lin.sampler(f, g, Precision::Double);
            for (const auto& p : pts) {
                const Sample r = s.sample(p);
                if (f != Filter::Nearest) {
                    ASSERT_NEAR(r.value, 1.0 + gx * p[0] + gy * p[1] + gz * p[2], tol)
                        << filterName(f);
                }
                ASSERT_NEAR(r.gradient[0], gx, tol) << filterName(f) << " " << gradientName(g);
                ASSERT_NEAR(r.gradient[1], gy, tol) << filterName(f) << " " << gradientName(g);
                ASSERT_NEAR(r.gradient[2], gz, tol) << filterName(f) << " " << gradientName(g);
            }
        }
    }
}

TEST(Sampler, SampleValueIsValueWhereItSaysSo)
{
    // The renderer takes a DVR sample's value from sample() when sampleValueIsValue(): it must
    // then be value() bit for bit (skip and --no-skip images are compared for identity).
    Fixture fx(noise, Coord(0, 0, 0), Coord(15, 15, 15));
    const auto pts = fixtures::randomPoints(300, Vec3d(-2, -2, -2), Vec3d(17, 17, 17), 5);
    for (Precision prec : {Precision::Float, Precision::Double})
        for (Filter f : allFilters())
            for (Gradient g : allGradients()) {
                if (!isValidPair(f, g)) continue;
                Sampler s = fx.sampler(f, g, prec);
                // the gradient's frame is wider than the value's for central differences, and for
                // improved-central (four taps) on the two-tap filters
                const bool twoTaps = f == Filter::Nearest || f == Filter::Trilinear;
                const bool same =
                    g != Gradient::Central && !(g == Gradient::ImprovedCentral && twoTaps);
                EXPECT_EQ(s.sampleValueIsValue(), same) << filterName(f) << " " << gradientName(g);
                if (!s.sampleValueIsValue()) continue;
                for (const auto& p : pts) {
                    const float v = s.value(p);
                    ASSERT_EQ(s.sample(p).value, v) << filterName(f) << " " << gradientName(g);
                }
            }
}

TEST(Sampler, CentralIsTheCentralDifferenceOfTheReconstruction)
{
    Fixture fx(noise, Coord(0, 0, 0), Coord(15, 15, 15));
    const auto pts = fixtures::randomPoints(200, Vec3d(2, 2, 2), Vec3d(13, 13, 13), 3);
    for (Filter f : allFilters()) {
        Sampler c = fx.sampler(f, Gradient::Central, Precision::Double);
        Sampler v = fx.sampler(f, Gradient::None, Precision::Double);
        for (const auto& p : pts) {
            const Sample r = c.sample(p);
            for (int a = 0; a < 3; ++a) {
                Vec3d e(0.0);
                e[a] = 1.0;
                const double cd = (v.value(p + e) - v.value(p - e)) / 2.0;
                ASSERT_NEAR(r.gradient[a], cd, 1e-6)
                    << filterName(f) << " axis " << a << " at " << p;
            }
        }
    }
}

TEST(Sampler, NodeDerivativesAreCentralDifferences)
{
    // docs/bspline.md §7: approximating spline derivative at node k = (f[k+1]-f[k-1])/2;
    // interpolating: (c[k+1]-c[k-1])/2.
    Fixture fx(noise, Coord(0, 0, 0), Coord(9, 9, 9));
    auto fa = fx.data->getConstAccessor();
    auto ca = fx.coeffs->getConstAccessor();
    Sampler approx = fx.sampler(Filter::BSplineApprox, Gradient::Analytic, Precision::Double);
    Sampler interp = fx.sampler(Filter::BSplineInterp, Gradient::Analytic, Precision::Double);
    for (int i = 1; i < 9; ++i)
        for (int j = 1; j < 9; j += 2)
            for (int k = 1; k < 9; k += 3) {
                const Coord c(i, j, k);
                const Sample a = approx.sample(Vec3d(i, j, k));
                const Sample b = interp.sample(Vec3d(i, j, k));
                // the other two axes are smoothed by the node weights 1/6, 4/6, 1/6
                auto smoothCD = [&](auto& acc, int axis) {
                    double s = 0;
                    const double w[3] = {1.0 / 6, 4.0 / 6, 1.0 / 6};
                    for (int u = -1; u <= 1; ++u)
                        for (int v = -1; v <= 1; ++v) {
                            Coord d(0, 0, 0), e(0, 0, 0);
                            d[(axis + 1) % 3] = u;
                            d[(axis + 2) % 3] = v;
                            e[axis] = 1;
                            const Coord q = c + d;
                            s += w[u + 1] * w[v + 1] * (acc.getValue(q + e) - acc.getValue(q - e))
                                 / 2;
                        }
                    return s;
                };
                for (int axis = 0; axis < 3; ++axis) {
                    ASSERT_NEAR(a.gradient[axis], smoothCD(fa, axis), 1e-6);
                    ASSERT_NEAR(b.gradient[axis], smoothCD(ca, axis), 2e-6);
                }
            }
}

TEST(Sampler, ImprovedCentralHandComputed)
{
    // Component a: 1D cubic B-spline derivative along the grid lines parallel to a
    // through the four cell corners in the other two axes, blended bilinearly.
    Fixture fx(noise, Coord(-3, -3, -3), Coord(8, 8, 8));
    auto acc = fx.data->getConstAccessor();
    const Vec3d p(1.3, 2.6, 0.2);
    Sampler s = fx.sampler(Filter::BSplineApprox, Gradient::ImprovedCentral, Precision::Double);
    const Sample r = s.sample(p);
    for (int a = 0; a < 3; ++a) {
        const int b = (a + 1) % 3, c = (a + 2) % 3;
        const int b0 = int(std::floor(p[b])), c0 = int(std::floor(p[c]));
        const double tb = p[b] - b0, tc = p[c] - c0;
        double g = 0;
        for (int db = 0; db <= 1; ++db)
            for (int dc = 0; dc <= 1; ++dc) {
                const double wb = db ? tb : 1 - tb, wc = dc ? tc : 1 - tc;
                double d1 = 0; // 1D derivative on the line
                for (int n = int(std::floor(p[a])) - 1; n <= int(std::floor(p[a])) + 2; ++n) {
                    Coord q;
                    q[a] = n;
                    q[b] = b0 + db;
                    q[c] = c0 + dc;
                    d1 += acc.getValue(q) * kernels::bspline3Derivative(p[a] - n);
                }
                g += wb * wc * d1;
            }
        EXPECT_NEAR(r.gradient[a], g, 1e-6) << "axis " << a;
    }
    // and it is not the tensor-product derivative
    Sampler an = fx.sampler(Filter::BSplineApprox, Gradient::Analytic, Precision::Double);
    EXPECT_GT((an.sample(p).gradient - r.gradient).length(), 1e-3);
    // the value is the filter's, whatever the gradient
    EXPECT_NEAR(an.sample(p).value, r.value, 1e-7);
}

TEST(Sampler, AnalyticGradientAndHessianMatchFiniteDifferences)
{
    // Values and gradients come out as float, so the steps are chosen for float
    // rounding (~6e-8 relative); points within a step of a cell face are left out
    // where a derivative jumps there (trilinear; second derivatives of the C1 cubics).
    Fixture fx(smooth, Coord(-4, -4, -4), Coord(20, 20, 20));
    const auto pts = fixtures::randomPoints(150, Vec3d(2, 2, 2), Vec3d(14, 14, 14), 9);
    auto nearFace = [](const Vec3d& p, double d) {
        for (int a = 0; a < 3; ++a) {
            const double t = p[a] - std::floor(p[a]);
            if (t < d || t > 1 - d) return true;
        }
        return false;
    };
    const double h = 1e-2, e = 2e-3;
    int checked = 0;
    for (Filter f : {Filter::Trilinear, Filter::CatmullRom, Filter::Mitchell, Filter::BSplineApprox,
                     Filter::BSplineInterp}) {
        Sampler s = fx.sampler(f, Gradient::Analytic, Precision::Double);
        Sampler v = fx.sampler(f, Gradient::None, Precision::Double);
        for (const auto& p : pts) {
            if (nearFace(p, h)) continue;
            ++checked;
            const Sample r = s.sample(p);
            for (int a = 0; a < 3; ++a) {
                Vec3d d(0.0);
                d[a] = h;
                ASSERT_NEAR(r.gradient[a], (double(v.value(p + d)) - v.value(p - d)) / (2 * h),
                            1e-4)
                    << filterName(f);
            }
            if (!hasHessian(f)) continue;
            const SampleHessian H = s.sampleHessian(p);
            EXPECT_NEAR(H.value, r.value, 1e-6);
            EXPECT_NEAR((H.gradient - r.gradient).length(), 0.0, 1e-6);
            for (int a = 0; a < 3; ++a) {
                Vec3d d(0.0);
                d[a] = e;
                const Sample gp = s.sample(p + d), gm = s.sample(p - d);
                for (int b = 0; b < 3; ++b)
                    ASSERT_NEAR(H.hessian(a, b),
                                (double(gp.gradient[b]) - gm.gradient[b]) / (2 * e), 2e-4)
                        << filterName(f) << a << b;
            }
        }
    }
    EXPECT_GT(checked, 200);
}

TEST(Sampler, WorldSpaceGradientForAnisotropicRotatedVoxels)
{
    Fixture fx(smooth, Coord(-4, -4, -4), Coord(20, 20, 20));
    // anisotropic voxels 0.3 x 0.7 x 5, rotated, translated: world = M index + t
    openvdb::Mat4d m = openvdb::Mat4d::identity();
    m.preScale(Vec3d(0.3, 0.7, 5.0));
    m.postRotate(openvdb::math::Z_AXIS, 0.5);
    m.postRotate(openvdb::math::X_AXIS, -0.3);
    m.postTranslate(Vec3d(10, -3, 2));
    fx.data->setTransform(openvdb::math::Transform::createLinearTransform(m));
    Sampler s = fx.sampler(Filter::BSplineInterp, Gradient::Analytic, Precision::Double);
    Sampler v = fx.sampler(Filter::BSplineInterp, Gradient::None, Precision::Double);
    const auto pts = fixtures::randomPoints(50, Vec3d(3, 3, 3), Vec3d(14, 14, 14), 4);
    for (const auto& ip : pts) {
        const Vec3d w = fx.data->transform().indexToWorld(ip);
        const Sample r = s.sampleWorld(w);
        const double h = 1e-2;
        auto valueAtWorld = [&](const Vec3d& q) {
            return double(v.value(fx.data->transform().worldToIndex(q)));
        };
        for (int a = 0; a < 3; ++a) {
            Vec3d e(0.0);
            e[a] = h;
            ASSERT_NEAR(r.gradient[a], (valueAtWorld(w + e) - valueAtWorld(w - e)) / (2 * h),
                        2e-3 * (1 + std::abs(r.gradient[a])));
        }
        // world Hessian: derivative of the world gradient
        const SampleHessian H = s.sampleHessianWorld(w);
        for (int a = 0; a < 3; ++a) {
            Vec3d e(0.0);
            e[a] = 2e-3;
            const Sample gp = s.sampleWorld(w + e), gm = s.sampleWorld(w - e);
            for (int b = 0; b < 3; ++b)
                ASSERT_NEAR(H.hessian(a, b), (double(gp.gradient[b]) - gm.gradient[b]) / 4e-3,
                            5e-3 * (1 + std::abs(H.hessian(a, b))));
        }
    }
}

TEST(Sampler, FloatEvaluationWithinOneMicroOfDouble)
{
    Fixture fx(noise, Coord(0, 0, 0), Coord(23, 23, 23));
    const auto pts = fixtures::randomPoints(2000, Vec3d(-1, -1, -1), Vec3d(24, 24, 24), 8);
    for (Filter f : allFilters())
        for (Gradient g : allGradients()) {
            if (!isValidPair(f, g)) continue;
            Sampler sf = fx.sampler(f, g, Precision::Float),
                    sd = fx.sampler(f, g, Precision::Double);
            double ev = 0, eg = 0;
            for (const auto& p : pts) {
                const Sample a = sf.sample(p), b = sd.sample(p);
                ev = std::max(ev, double(std::abs(a.value - b.value)));
                eg = std::max(eg, double((a.gradient - b.gradient).length()));
            }
            EXPECT_LE(ev, 1e-6) << filterName(f) << " " << gradientName(g); // data range is 1
            EXPECT_LE(eg, 2e-6) << filterName(f) << " " << gradientName(g);
        }
}

TEST(Sampler, CopiesAreIndependentAcrossThreads)
{
    Fixture fx(noise, Coord(0, 0, 0), Coord(31, 31, 31));
    const auto pts = fixtures::randomPoints(20000, Vec3d(0, 0, 0), Vec3d(31, 31, 31), 12);
    Sampler proto = fx.sampler(Filter::BSplineInterp, Gradient::Analytic);
    std::vector<Sample> serial(pts.size()), parallel(pts.size());
    {
        Sampler s(proto);
        for (std::size_t i = 0; i < pts.size(); ++i) serial[i] = s.sample(pts[i]);
    }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, pts.size(), 256), [&](const auto& r) {
        Sampler s(proto);
        for (std::size_t i = r.begin(); i != r.end(); ++i) parallel[i] = s.sample(pts[i]);
    });
    for (std::size_t i = 0; i < pts.size(); ++i) {
        ASSERT_EQ(serial[i].value, parallel[i].value);
        ASSERT_EQ(serial[i].gradient, parallel[i].gradient);
    }
}

TEST(Sampler, SupportAndErrors)
{
    EXPECT_EQ(stencilSupport(Filter::BSplineInterp, Gradient::Analytic), std::make_pair(-1, 2));
    EXPECT_EQ(stencilSupport(Filter::BSplineInterp, Gradient::Central), std::make_pair(-2, 3));
    EXPECT_EQ(stencilSupport(Filter::Trilinear, Gradient::None), std::make_pair(0, 1));
    EXPECT_EQ(stencilSupport(Filter::Trilinear, Gradient::ImprovedCentral), std::make_pair(-1, 2));
    auto grid = openvdb::FloatGrid::create(0.0f);
    EXPECT_THROW(Sampler(*grid, nullptr, Filter::Nearest, Gradient::Analytic), Error);
    EXPECT_THROW(Sampler(*grid, nullptr, Filter::BSplineInterp, Gradient::None), Error);
    Sampler s(*grid, nullptr, Filter::Trilinear, Gradient::Analytic);
    EXPECT_THROW(s.sample(Vec3d(std::numeric_limits<double>::quiet_NaN(), 0, 0)), Error);
    EXPECT_THROW(s.sample(Vec3d(1e12, 0, 0)), Error);
    EXPECT_THROW(s.sampleHessian(Vec3d(0, 0, 0)), Error); // trilinear has no Hessian
    EXPECT_EQ(s.sample(Vec3d(3.5, -2, 7)).value, 0.0f);   // empty grid: background
    EXPECT_THROW(parseFilter("cubic"), Error);
    EXPECT_EQ(parseFilter("bspline-interp"), Filter::BSplineInterp);
    EXPECT_EQ(parseGradient("improved-central"), Gradient::ImprovedCentral);
}
