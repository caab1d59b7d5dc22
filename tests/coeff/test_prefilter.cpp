// Direct B-spline transform: the exactness identities of docs/bspline.md §6 and
// the numerical facts of §3 and §5.
#include <splinevdb/coeff/Prefilter.h>
#include <splinevdb/sample/Kernels.h>
#include <splinevdb/util/Error.h>

#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

using namespace splinevdb;

namespace {

PrefilterOptions mirror(double tol = DBL_EPSILON)
{
    PrefilterOptions o;
    o.boundary = Boundary::Mirror;
    o.tolerance = tol;
    return o;
}

/// Evaluates the mirror-extended 1D spline of coefficients c at node n.
double splineAtNode(const std::vector<double>& c, long n)
{
    const long N = long(c.size());
    auto m = [&](long k) {
        if (N == 1) return c[0];
        const long p = 2 * (N - 1);
        k = ((k % p) + p) % p;
        return c[std::size_t(k < N ? k : p - k)];
    };
    return (m(n - 1) + 4.0 * m(n) + m(n + 1)) / 6.0;
}

} // namespace

TEST(Prefilter, HorizonTable)
{
    // docs/bspline.md §2: H = ceil(ln tol / ln |z|)
    EXPECT_EQ(causalHorizon(1e-3), 6);
    EXPECT_EQ(causalHorizon(1e-4), 7);
    EXPECT_EQ(causalHorizon(1e-6), 11);
    EXPECT_EQ(causalHorizon(FLT_EPSILON), 13);
    EXPECT_EQ(causalHorizon(1e-8), 14);
    EXPECT_EQ(causalHorizon(DBL_EPSILON), 28);
    // docs/bspline.md §3: halo 8 voxels for 1e-3 relative, 13 for 1e-6
    EXPECT_EQ(coefficientHalo(1e-3), 8);
    EXPECT_EQ(coefficientHalo(1e-6), 13);
}

TEST(Prefilter, ConstantIsInvariantForEveryLength)
{
    for (Boundary b : {Boundary::Mirror, Boundary::Periodic, Boundary::Constant}) {
        for (std::size_t n = 1; n <= 40; ++n) {
            std::vector<double> v(n, 2.5);
            PrefilterOptions o = mirror();
            o.boundary = b;
            o.background = 2.5;
            prefilterLine(v.data(), n, 1, o);
            for (double c : v) EXPECT_NEAR(c, 2.5, 1e-13) << "n=" << n << " boundary " << int(b);
        }
    }
}

TEST(Prefilter, AlternatingSignGainsThree)
{
    for (std::size_t n = 2; n <= 33; ++n) {
        std::vector<double> v(n);
        for (std::size_t k = 0; k < n; ++k) v[k] = (k % 2) ? -1.0 : 1.0;
        prefilterLine(v.data(), n, 1, mirror());
        for (std::size_t k = 0; k < n; ++k)
            EXPECT_NEAR(v[k], 3.0 * ((k % 2) ? -1.0 : 1.0), 1e-12) << n;
    }
    // 3D: 27 (-1)^(i+j+k)
    const std::size_t nx = 5, ny = 4, nz = 3;
    std::vector<double> vol(nx * ny * nz);
    for (std::size_t k = 0; k < nz; ++k)
        for (std::size_t j = 0; j < ny; ++j)
            for (std::size_t i = 0; i < nx; ++i)
                vol[i + nx * (j + ny * k)] = ((i + j + k) % 2) ? -1.0 : 1.0;
    prefilterVolume(vol.data(), nx, ny, nz, mirror());
    for (std::size_t k = 0; k < nz; ++k)
        for (std::size_t j = 0; j < ny; ++j)
            for (std::size_t i = 0; i < nx; ++i)
                EXPECT_NEAR(vol[i + nx * (j + ny * k)], 27.0 * (((i + j + k) % 2) ? -1.0 : 1.0),
                            1e-11);
}

TEST(Prefilter, ImpulseResponse)
{
    const std::size_t n = 201, n0 = 100;
    std::vector<double> v(n, 0.0);
    v[n0] = 1.0;
    prefilterLine(v.data(), n, 1, mirror());
    double sumAbs = 0;
    for (std::size_t k = 0; k < n; ++k) sumAbs += std::abs(v[k]);
    EXPECT_NEAR(sumAbs, 3.0, 1e-12);
    for (int k = 0; k <= 20; ++k) {
        const double expect = std::sqrt(3.0) * std::pow(kBSplinePole, k);
        EXPECT_NEAR(v[n0 + k], expect, 1e-14);
        EXPECT_NEAR(v[n0 - k], expect, 1e-14);
    }
}

TEST(Prefilter, InteriorPolynomials)
{
    // prefilter(k^2) = k^2 - 1/3 and prefilter(k^3) = k^3 - k away from the boundary
    const std::size_t n = 120;
    std::vector<double> sq(n), cu(n);
    for (std::size_t k = 0; k < n; ++k) {
        const double x = double(k) - 60.0;
        sq[k] = x * x;
        cu[k] = x * x * x;
    }
    prefilterLine(sq.data(), n, 1, mirror());
    prefilterLine(cu.data(), n, 1, mirror());
    for (std::size_t k = 40; k < 80; ++k) {
        const double x = double(k) - 60.0;
        EXPECT_NEAR(sq[k], x * x - 1.0 / 3.0, 1e-9 * 3600);
        EXPECT_NEAR(cu[k], x * x * x - x, 1e-9 * 216000);
    }
}

TEST(Prefilter, InterpolationConditionAllLengthsAndBoundaries)
{
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> U(-1, 1);
    for (std::size_t n : {1, 2, 3, 4, 5, 7, 12, 13, 14, 29, 64}) {
        std::vector<double> f(n);
        for (auto& x : f) x = U(rng);
        std::vector<double> c = f;
        prefilterLine(c.data(), n, 1, mirror());
        for (std::size_t k = 0; k < n; ++k)
            EXPECT_NEAR(splineAtNode(c, long(k)), f[k], 1e-12) << "n=" << n;

        // periodic: (c[k-1] + 4c[k] + c[k+1]) / 6 = f[k] with wrap-around
        if (n >= 2) {
            std::vector<double> p = f;
            PrefilterOptions o = mirror();
            o.boundary = Boundary::Periodic;
            prefilterLine(p.data(), n, 1, o);
            for (std::size_t k = 0; k < n; ++k) {
                const double s = (p[(k + n - 1) % n] + 4 * p[k] + p[(k + 1) % n]) / 6;
                EXPECT_NEAR(s, f[k], 1e-12) << "periodic n=" << n;
            }
        }
        // constant background: the spline of the coefficients of the line embedded in b
        // (zero-extended f - b) interpolates; outside, coefficients decay as z^d.
        {
            const double b = 0.75;
            const std::size_t pad = 40;
            std::vector<double> big(n + 2 * pad, b);
            for (std::size_t k = 0; k < n; ++k) big[pad + k] = f[k];
            PrefilterOptions o = mirror();
            o.boundary = Boundary::Constant;
            o.background = b;
            std::vector<double> ref = big; // padded line, exact constant-extension init
            prefilterLine(ref.data(), ref.size(), 1, o);
            std::vector<double> c2 = f; // the data alone
            prefilterLine(c2.data(), n, 1, o);
            // same coefficients on the data whether or not the background padding is explicit
            for (std::size_t k = 0; k < n; ++k)
                EXPECT_NEAR(c2[k], ref[pad + k], 1e-12) << "constant n=" << n;
            for (std::size_t k = 1; k + 1 < ref.size(); ++k) {
                const double s = (ref[k - 1] + 4 * ref[k] + ref[k + 1]) / 6;
                EXPECT_NEAR(s, big[k], 1e-12);
            }
        }
    }
}

TEST(Prefilter, StridedLineEqualsContiguous)
{
    std::vector<float> a(50), b(150, -7.0f);
    for (std::size_t k = 0; k < 50; ++k) a[k] = b[3 * k] = float(std::sin(0.3 * double(k)));
    prefilterLine(a.data(), 50, 1, mirror());
    prefilterLine(b.data(), 50, 3, mirror());
    for (std::size_t k = 0; k < 50; ++k) {
        EXPECT_FLOAT_EQ(a[k], b[3 * k]);
        if (k + 1 < 50) {
            EXPECT_EQ(b[3 * k + 1], -7.0f); // untouched
        }
    }
}

TEST(Prefilter, VolumeIsSeparableLinePasses)
{
    const std::size_t nx = 9, ny = 7, nz = 6;
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> U(-1, 1);
    std::vector<double> vol(nx * ny * nz);
    for (auto& v : vol) v = U(rng);
    std::vector<double> ref = vol;
    for (std::size_t k = 0; k < nz; ++k)
        for (std::size_t j = 0; j < ny; ++j)
            prefilterLine(&ref[nx * (j + ny * k)], nx, 1, mirror());
    for (std::size_t k = 0; k < nz; ++k)
        for (std::size_t i = 0; i < nx; ++i)
            prefilterLine(&ref[i + nx * ny * k], ny, std::ptrdiff_t(nx), mirror());
    for (std::size_t j = 0; j < ny; ++j)
        for (std::size_t i = 0; i < nx; ++i)
            prefilterLine(&ref[i + nx * j], nz, std::ptrdiff_t(nx * ny), mirror());
    prefilterVolume(vol.data(), nx, ny, nz, mirror());
    for (std::size_t n = 0; n < vol.size(); ++n) EXPECT_NEAR(vol[n], ref[n], 1e-13);
}

TEST(Prefilter, FloatMatchesDoubleAndDoesNotGrowWithLength)
{
    // docs/bspline.md §4: float storage stays within ~3e-7 of double relative to the data range.
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> U(0, 1);
    double worstShort = 0, worstLong = 0;
    for (std::size_t n : {64u, 4096u, 1000000u}) {
        std::vector<double> d(n);
        for (auto& x : d) x = U(rng);
        std::vector<float> f(d.begin(), d.end());
        std::vector<double> dd(f.begin(), f.end()); // same rounded input
        prefilterLine(dd.data(), n, 1, mirror());
        prefilterLine(f.data(), n, 1, mirror(1e-7));
        double err = 0;
        for (std::size_t k = 0; k < n; ++k) err = std::max(err, std::abs(double(f[k]) - dd[k]));
        EXPECT_LE(err, 1e-6) << n; // data range is 1
        (n == 64 ? worstShort : worstLong) = err;
    }
    EXPECT_LE(worstLong, 4 * worstShort + 2e-7); // no growth with length
    // 3D, 32^3 random volume
    const std::size_t N = 32;
    std::vector<double> d(N * N * N);
    for (auto& x : d) x = U(rng);
    std::vector<float> f(d.begin(), d.end());
    std::vector<double> dd(f.begin(), f.end());
    prefilterVolume(dd.data(), N, N, N, mirror());
    prefilterVolume(f.data(), N, N, N, mirror(1e-7));
    double err = 0;
    for (std::size_t k = 0; k < d.size(); ++k) err = std::max(err, std::abs(double(f[k]) - dd[k]));
    EXPECT_LE(err, 1e-6);
}

TEST(Prefilter, NonFiniteInputIsAnError)
{
    std::vector<float> v(30, 1.0f);
    v[12] = std::numeric_limits<float>::quiet_NaN();
    EXPECT_THROW(prefilterLine(v.data(), v.size(), 1, mirror()), Error);
    std::vector<float> vol(4 * 4 * 4, 0.0f);
    vol[5] = std::numeric_limits<float>::infinity();
    EXPECT_THROW(prefilterVolume(vol.data(), 4, 4, 4, mirror()), Error);
}

TEST(Prefilter, HugeValuesDoNotOverflowOnTheWay)
{
    // The gain is applied last, so 1e37 (6 * 1e37 would be finite anyway, but
    // 6^3 * 1e37 would not) survives a 3D pass of a smooth volume.
    const std::size_t N = 8;
    std::vector<float> vol(N * N * N, 1e37f);
    prefilterVolume(vol.data(), N, N, N, mirror());
    for (float v : vol) EXPECT_NEAR(v / 1e37f, 1.0f, 1e-5f);
}
