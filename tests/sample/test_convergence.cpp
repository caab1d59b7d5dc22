// Convergence orders (docs/bspline.md §6): halving the voxel size on a smooth field,
// the fitted order of the RMS error is 4 for the interpolating B-spline's value,
// 3 for its gradient, 2 for the approximating B-spline (value and gradient) and
// for central differences, 3 for Catmull-Rom values.
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/sample/Sampler.h>

#include "GridFixtures.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

using namespace splinevdb;
using openvdb::Vec3d;

namespace {

constexpr double kTwoPi = 6.283185307179586;
const Vec3d kPhase(0.3, 0.7, 1.1);

bool gOneD = false; // the field varies along x only (cheap fine grids)

double field(const Vec3d& w)
{
    if (gOneD) return std::sin(kTwoPi * w[0] + kPhase[0]);
    return std::sin(kTwoPi * w[0] + kPhase[0]) * std::sin(kTwoPi * w[1] + kPhase[1])
           * std::sin(kTwoPi * w[2] + kPhase[2]);
}

Vec3d fieldGradient(const Vec3d& w)
{
    if (gOneD) return Vec3d(kTwoPi * std::cos(kTwoPi * w[0] + kPhase[0]), 0, 0);
    const double sx = std::sin(kTwoPi * w[0] + kPhase[0]), sy = std::sin(kTwoPi * w[1] + kPhase[1]),
                 sz = std::sin(kTwoPi * w[2] + kPhase[2]);
    const double cx = std::cos(kTwoPi * w[0] + kPhase[0]), cy = std::cos(kTwoPi * w[1] + kPhase[1]),
                 cz = std::cos(kTwoPi * w[2] + kPhase[2]);
    return Vec3d(kTwoPi * cx * sy * sz, kTwoPi * sx * cy * sz, kTwoPi * sx * sy * cz);
}

struct Errors {
    double value, gradient;
};

/// RMS value and gradient errors with @a n samples per unit wavelength, on the
/// world box [0,1]^3; the data reaches 24 voxels beyond it so that the grid's
/// edge does not pollute the measurement (docs/bspline.md §5).
Errors measure(int n, Filter f, Gradient g)
{
    const double h = 1.0 / n;
    const int margin = 24;
    const int ny = gOneD ? 0 : n; // a 1D field needs only the margin across
    auto grid = fixtures::gridFromFunction(
        [&](int i, int j, int k) { return field(Vec3d(i, j, k) * h); }, openvdb::Coord(-margin),
        openvdb::Coord(n + margin, ny + margin, ny + margin));
    grid->setTransform(openvdb::math::Transform::createLinearTransform(h));
    openvdb::FloatGrid::Ptr coeffs;
    if (needsCoefficients(f)) coeffs = buildCoefficients(*grid);
    Sampler s(*grid, coeffs.get(), f, g, Precision::Double);
    const auto pts =
        fixtures::randomPoints(3000, Vec3d(0.0), gOneD ? Vec3d(1.0, 0.0, 0.0) : Vec3d(1.0), 77);
    double ev = 0, eg = 0;
    for (const auto& w : pts) {
        const Sample r = s.sampleWorld(w);
        ev += std::pow(r.value - field(w), 2);
        eg += (Vec3d(r.gradient) - fieldGradient(w)).lengthSqr();
    }
    return {std::sqrt(ev / pts.size()), std::sqrt(eg / pts.size())};
}

/// Least-squares slope of log(error) against log(h).
double fittedOrder(const std::vector<int>& ns, const std::vector<double>& errs)
{
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const double m = double(ns.size());
    for (std::size_t i = 0; i < ns.size(); ++i) {
        const double x = std::log(1.0 / ns[i]), y = std::log(errs[i]);
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
    }
    return (m * sxy - sx * sy) / (m * sxx - sx * sx);
}

/// Resolutions are chosen in the asymptotic regime and above the float-storage
/// floor (~1e-7). Catmull-Rom's h^4 term is still 5% of its h^3 term at 96
/// samples per wavelength, so it is measured on a field varying along x only,
/// which makes 48..192 samples per wavelength cheap.
struct Case {
    Filter filter;
    Gradient gradient;
    bool ofValue;
    double order;
    std::vector<int> ns;
    bool oneD = false;
};

} // namespace

TEST(Convergence, FittedOrdersMatchTheory)
{
    const std::vector<int> base = {12, 24, 48};
    const Case cases[] = {
        {Filter::BSplineInterp, Gradient::Analytic, true, 4.0, base},
        {Filter::BSplineInterp, Gradient::Analytic, false, 3.0, base},
        {Filter::BSplineApprox, Gradient::Analytic, true, 2.0, base},
        {Filter::BSplineApprox, Gradient::Analytic, false, 2.0, base},
        {Filter::BSplineInterp, Gradient::Central, false, 2.0, base},
        {Filter::Trilinear, Gradient::Central, false, 2.0, base},
        {Filter::CatmullRom, Gradient::None, true, 3.0, {48, 96, 192}, true},
    };
    for (const Case& c : cases) {
        const std::vector<int>& ns = c.ns;
        gOneD = c.oneD;
        std::vector<double> errs;
        for (int n : ns) {
            const Errors e = measure(n, c.filter, c.gradient);
            errs.push_back(c.ofValue ? e.value : e.gradient);
        }
        const double order = fittedOrder(ns, errs);
        std::printf("%-15s %-17s %-8s errors %.3e %.3e %.3e  order %.3f (theory %.0f)\n",
                    filterName(c.filter), gradientName(c.gradient),
                    c.ofValue ? "value" : "gradient", errs[0], errs[1], errs[2], order, c.order);
        EXPECT_NEAR(order, c.order, 0.1) << filterName(c.filter) << " " << gradientName(c.gradient)
                                         << (c.ofValue ? " value" : " gradient");
    }
}
