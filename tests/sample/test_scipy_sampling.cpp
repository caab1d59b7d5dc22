// Values and gradients of the interpolating cubic B-spline against scipy.ndimage
// from the vectors of tests/data/scipy/ (tools/make_scipy_reference.py,
// Debian's scipy 1.10.1; each file's header documents its layout and provenance).
//
// Mirror mode (scipy 'mirror'): a VDB grid has constant-background semantics, so
// the mirror spline cannot come from buildCoefficients(). Instead prefilterVolume()
// (Boundary::Mirror) gives the coefficients, which are (a) evaluated here in double
// with the library's kernel weights (splinevdb::kernels) on whole-sample mirrored
// indices and (b) written, mirrored two voxels past each face, into a coefficient
// FloatGrid that the Sampler (BSplineInterp, Analytic) reads. Trilinear (scipy
// order=1) is checked through the Sampler on the data grid at the same points (all
// inside [0,n-1]^3, where trilinear reads no voxel outside the box with a non-zero weight).
//
// Constant background (scipy 'grid-constant', cval = b): the FloatGrid holds the
// data with background b, so its field is b outside the data, exactly scipy's
// extension. Coefficients from buildCoefficients(relTolerance 1e-7) (voxels set with
// an accessor, and through gridFromDense()), and from prefilterVolume(Boundary::Constant)
// on a dense box padded with b. Points reach 3 voxels outside the data box.
//
// Tolerances (a priori, from float storage; R = max|f - b| of the data):
// - values 1e-6 R: coefficients stored in float carry ~2^-24 |c| each (|c| up to ~8 R
//   here), the value is a convex combination of 64 of them, plus float accumulation;
// - index-space gradients 4e-6 R: the derivative weights have l1 norm <= 1 per axis
//   but three axes are differentiated independently and combined with float sums;
// - the scipy side: double evaluation; finite-difference gradients exact for the
//   piecewise cubic up to rounding (~1e-11, measured by the script: see the headers);
//   grid-constant values within 1e-14 of the exact infinite extension.
#include "TestSupport.h"

#include <splinevdb/coeff/Prefilter.h>
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/grid/GridFromDense.h>
#include <splinevdb/sample/Kernels.h>
#include <splinevdb/sample/Sampler.h>

#include <openvdb/openvdb.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

using namespace splinevdb;

namespace {

constexpr double kValueTol = 1e-6;    // relative to R
constexpr double kGradientTol = 4e-6; // relative to R

std::string scipyDir() { return testsupport::testDataDir() + "/scipy"; }
using testsupport::dataLines;

struct RefPoint {
    openvdb::Vec3d p;
    double value3 = 0.0;     // order 3, prefilter=True
    openvdb::Vec3d gradient; // index space, FD of value3
    double value1 = 0.0;     // order 1
};

std::vector<RefPoint> readPoints(const std::string& name)
{
    std::vector<RefPoint> pts;
    for (const std::string& l : dataLines(scipyDir() + "/" + name)) {
        std::istringstream s(l);
        RefPoint r;
        s >> r.p[0] >> r.p[1] >> r.p[2] >> r.value3 >> r.gradient[0] >> r.gradient[1]
            >> r.gradient[2] >> r.value1;
        EXPECT_FALSE(s.fail()) << name << ": bad line " << l.substr(0, 60);
        pts.push_back(r);
    }
    EXPECT_EQ(pts.size(), 200u) << name;
    return pts;
}

/// A dense x-fastest volume with an index offset: element (i,j,k) of the box starting at o.
struct Dense {
    int o[3] = {0, 0, 0};
    int n[3] = {0, 0, 0};
    std::vector<double> v;
    double at(int i, int j, int k) const
    {
        i -= o[0];
        j -= o[1];
        k -= o[2];
        EXPECT_TRUE(i >= 0 && j >= 0 && k >= 0 && i < n[0] && j < n[1] && k < n[2])
            << "tap outside the box";
        if (!(i >= 0 && j >= 0 && k >= 0 && i < n[0] && j < n[1] && k < n[2])) return 0.0;
        return v[std::size_t(i)
                 + std::size_t(n[0]) * (std::size_t(j) + std::size_t(n[1]) * std::size_t(k))];
    }
};

Dense readRandomVolume()
{
    Dense d;
    const auto lines = dataLines(scipyDir() + "/volume_random.txt");
    if (lines.empty()) return d;
    std::istringstream s(lines[0]);
    std::string tag;
    s >> tag >> d.n[0] >> d.n[1] >> d.n[2];
    for (std::size_t l = 1; l < lines.size(); ++l) {
        std::istringstream ls(lines[l]);
        int i, j, k;
        double f;
        ls >> i >> j >> k >> f;
        d.v.push_back(f);
    }
    EXPECT_EQ(d.v.size(), std::size_t(d.n[0] * d.n[1] * d.n[2]));
    return d;
}

/// scipy's mirror coefficients of volume_random.txt (column cm).
Dense readRandomMirrorCoefficients()
{
    Dense d = readRandomVolume();
    const auto lines = dataLines(scipyDir() + "/volume_random.txt");
    for (std::size_t l = 1; l < lines.size(); ++l) {
        std::istringstream ls(lines[l]);
        int i, j, k;
        double f, cm;
        ls >> i >> j >> k >> f >> cm;
        d.v[l - 1] = cm;
    }
    return d;
}

struct ConstantRef {
    Dense data;   // the data box, origin 0
    Dense coeffs; // the reference coefficients over the cbox
    double background = 0.0;
};

ConstantRef readConstantVolume()
{
    ConstantRef r;
    const auto lines = dataLines(scipyDir() + "/volume_constant.txt");
    if (lines.size() < 3) return r;
    std::string tag;
    std::istringstream d(lines[0]);
    d >> tag >> r.data.n[0] >> r.data.n[1] >> r.data.n[2];
    std::istringstream b(lines[1]);
    b >> tag >> r.background;
    std::size_t l = 2;
    const std::size_t count = std::size_t(r.data.n[0] * r.data.n[1] * r.data.n[2]);
    for (; l < 2 + count; ++l) r.data.v.push_back(std::strtod(lines[l].c_str(), nullptr));
    std::istringstream cb(lines[l++]);
    cb >> tag >> r.coeffs.o[0] >> r.coeffs.o[1] >> r.coeffs.o[2] >> r.coeffs.n[0] >> r.coeffs.n[1]
        >> r.coeffs.n[2];
    EXPECT_EQ(tag, "cbox");
    for (; l < lines.size(); ++l) r.coeffs.v.push_back(std::strtod(lines[l].c_str(), nullptr));
    EXPECT_EQ(r.coeffs.v.size(), std::size_t(r.coeffs.n[0] * r.coeffs.n[1] * r.coeffs.n[2]));
    return r;
}

double rangeOf(const Dense& d, double b)
{
    double r = 0.0;
    for (double v : d.v) r = std::max(r, std::abs(v - b));
    return r;
}

/// Whole-sample mirror of index i into [0, n-1] (scipy 'mirror').
int mirrorIndex(int i, int n)
{
    if (n == 1) return 0;
    const int period = 2 * n - 2;
    i = std::abs(i) % period;
    return i < n ? i : period - i;
}

/// Tensor-product cubic B-spline value and index-space gradient in double, with the
/// library's weights (docs/bspline.md §1), from coefficients c(i,j,k).
void evalSpline(const std::function<double(int, int, int)>& c, const openvdb::Vec3d& p,
                double& value, openvdb::Vec3d& gradient)
{
    int base[3];
    double w[3][4], d[3][4];
    for (int a = 0; a < 3; ++a) {
        const double fl = std::floor(p[a]);
        base[a] = int(fl) - 1;
        kernels::bsplineWeights(p[a] - fl, w[a]);
        kernels::bsplineDerivWeights(p[a] - fl, d[a]);
    }
    value = 0.0;
    gradient = openvdb::Vec3d(0.0);
    for (int k = 0; k < 4; ++k)
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 4; ++i) {
                const double cv = c(base[0] + i, base[1] + j, base[2] + k);
                value += w[0][i] * w[1][j] * w[2][k] * cv;
                gradient[0] += d[0][i] * w[1][j] * w[2][k] * cv;
                gradient[1] += w[0][i] * d[1][j] * w[2][k] * cv;
                gradient[2] += w[0][i] * w[1][j] * d[2][k] * cv;
            }
}

/// Worst errors of one reconstruction against the reference points.
struct Errors {
    double value = 0.0, gradient = 0.0;
    std::size_t valueAt = 0, gradientAt = 0;
    void add(std::size_t n, double ev, double eg)
    {
        if (ev > value) {
            value = ev;
            valueAt = n;
        }
        if (eg > gradient) {
            gradient = eg;
            gradientAt = n;
        }
    }
};

/// Compares value and gradient from @a eval with value3 / gradient of every point.
/// One failure per quantity, naming the worst point and how many points fail.
Errors
compareSpline(const std::vector<RefPoint>& pts, double R, const char* label,
              const std::function<void(const openvdb::Vec3d&, double&, openvdb::Vec3d&)>& eval)
{
    Errors e;
    std::size_t badValues = 0, badGradients = 0;
    std::vector<double> values(pts.size());
    std::vector<openvdb::Vec3d> gradients(pts.size());
    for (std::size_t n = 0; n < pts.size(); ++n) {
        const RefPoint& r = pts[n];
        eval(r.p, values[n], gradients[n]);
        const openvdb::Vec3d& g = gradients[n];
        const double ev = std::abs(values[n] - r.value3);
        const double eg = std::max({std::abs(g[0] - r.gradient[0]), std::abs(g[1] - r.gradient[1]),
                                    std::abs(g[2] - r.gradient[2])});
        e.add(n, ev, eg);
        badValues += ev > kValueTol * R;
        badGradients += eg > kGradientTol * R;
    }
    const RefPoint& rv = pts[e.valueAt];
    EXPECT_LE(e.value, kValueTol * R)
        << label << ": " << badValues << " of " << pts.size() << " values off; worst at " << rv.p
        << ": " << values[e.valueAt] << " vs scipy " << rv.value3;
    const RefPoint& rg = pts[e.gradientAt];
    EXPECT_LE(e.gradient, kGradientTol * R)
        << label << ": " << badGradients << " of " << pts.size() << " gradients off; worst at "
        << rg.p << ": " << gradients[e.gradientAt] << " vs scipy " << rg.gradient;
    std::printf("[scipy] %-58s max |value err| = %.3g R (bound %.0e), max |gradient err| = %.3g R "
                "(bound %.0e)\n",
                label, e.value / R, kValueTol, e.gradient / R, kGradientTol);
    return e;
}

/// Compares Sampler values (no gradient) with value1 (scipy order=1).
void compareTrilinear(const std::vector<RefPoint>& pts, double R, const char* label, Sampler& s)
{
    double worst = 0.0, worstValue = 0.0;
    std::size_t at = 0, bad = 0;
    for (std::size_t n = 0; n < pts.size(); ++n) {
        const double v = s.value(pts[n].p);
        const double e = std::abs(v - pts[n].value1);
        bad += e > kValueTol * R;
        if (e > worst) {
            worst = e;
            at = n;
            worstValue = v;
        }
    }
    EXPECT_LE(worst, kValueTol * R)
        << label << ": " << bad << " of " << pts.size() << " values off; worst at " << pts[at].p
        << ": " << worstValue << " vs scipy " << pts[at].value1;
    std::printf("[scipy] %-58s max |value err| = %.3g R (bound %.0e)\n", label, worst / R,
                kValueTol);
}

openvdb::FloatGrid::Ptr gridFromBox(const Dense& d, double background, bool skipBackgroundVoxels)
{
    auto grid = openvdb::FloatGrid::create(float(background));
    grid->setName("density");
    auto acc = grid->getAccessor();
    for (int k = 0; k < d.n[2]; ++k)
        for (int j = 0; j < d.n[1]; ++j)
            for (int i = 0; i < d.n[0]; ++i) {
                const float v = float(d.at(i + d.o[0], j + d.o[1], k + d.o[2]));
                if (skipBackgroundVoxels && v == float(background)) continue;
                acc.setValue(openvdb::Coord(i + d.o[0], j + d.o[1], k + d.o[2]), v);
            }
    return grid;
}

void sampleThroughSampler(Sampler& s, const openvdb::Vec3d& p, double& v, openvdb::Vec3d& g)
{
    const Sample smp = s.sample(p);
    v = smp.value;
    g = openvdb::Vec3d(smp.gradient[0], smp.gradient[1], smp.gradient[2]);
}

class ScipySampling : public ::testing::Test
{
protected:
    static void SetUpTestSuite() { openvdb::initialize(); }
};

} // namespace

// ------------------------------------------------------------------------ mirror

TEST_F(ScipySampling, MirrorPrefilterVolumeEvaluatedWithLibraryKernels)
{
    const Dense f = readRandomVolume();
    const auto pts = readPoints("points_mirror.txt");
    ASSERT_EQ(f.v.size(), 210u);
    const double R = rangeOf(f, 0.0);
    std::vector<float> c(f.v.begin(), f.v.end());
    prefilterVolume(c.data(), std::size_t(f.n[0]), std::size_t(f.n[1]), std::size_t(f.n[2]));
    const auto coeff = [&](int i, int j, int k) {
        i = mirrorIndex(i, f.n[0]);
        j = mirrorIndex(j, f.n[1]);
        k = mirrorIndex(k, f.n[2]);
        return double(
            c[std::size_t(i)
              + std::size_t(f.n[0]) * (std::size_t(j) + std::size_t(f.n[1]) * std::size_t(k))]);
    };
    compareSpline(
        pts, R, "mirror: prefilterVolume(float) + kernels (double)",
        [&](const openvdb::Vec3d& p, double& v, openvdb::Vec3d& g) { evalSpline(coeff, p, v, g); });
}

namespace {

/// A coefficient grid holding @a c (x-fastest over the box of @a f) mirrored 2 voxels past each
/// face, so every tap of a point in [0, n-1]^3 reads the whole-sample mirror extension.
openvdb::FloatGrid::Ptr mirroredCoefficientGrid(const Dense& f,
                                                const std::function<double(int, int, int)>& c)
{
    auto grid = openvdb::FloatGrid::create(0.0f);
    grid->setName(coefficientGridName("density"));
    grid->insertMeta(coeffmeta::kSource, openvdb::StringMetadata("density"));
    grid->insertMeta(coeffmeta::kKind, openvdb::StringMetadata("bspline-interp"));
    auto acc = grid->getAccessor();
    for (int k = -2; k < f.n[2] + 2; ++k)
        for (int j = -2; j < f.n[1] + 2; ++j)
            for (int i = -2; i < f.n[0] + 2; ++i)
                acc.setValue(openvdb::Coord(i, j, k),
                             float(c(mirrorIndex(i, f.n[0]), mirrorIndex(j, f.n[1]),
                                     mirrorIndex(k, f.n[2]))));
    return grid;
}

} // namespace

TEST_F(ScipySampling, MirrorSamplerOnMirroredPrefilterVolumeCoefficients)
{
    const Dense f = readRandomVolume();
    const auto pts = readPoints("points_mirror.txt");
    ASSERT_EQ(f.v.size(), 210u);
    const double R = rangeOf(f, 0.0);
    std::vector<float> c(f.v.begin(), f.v.end());
    prefilterVolume(c.data(), std::size_t(f.n[0]), std::size_t(f.n[1]), std::size_t(f.n[2]));
    const auto data = gridFromBox(f, 0.0, false);
    const auto coeffs = mirroredCoefficientGrid(f, [&](int i, int j, int k) {
        return double(
            c[std::size_t(i)
              + std::size_t(f.n[0]) * (std::size_t(j) + std::size_t(f.n[1]) * std::size_t(k))]);
    });
    for (Precision prec : {Precision::Float, Precision::Double}) {
        Sampler s(*data, coeffs.get(), Filter::BSplineInterp, Gradient::Analytic, prec);
        compareSpline(pts, R,
                      prec == Precision::Float ? "mirror: Sampler bspline-interp/analytic, float"
                                               : "mirror: Sampler bspline-interp/analytic, double",
                      [&](const openvdb::Vec3d& p, double& v, openvdb::Vec3d& g) {
                          sampleThroughSampler(s, p, v, g);
                      });
    }
}

TEST_F(ScipySampling, MirrorSamplerOnScipyCoefficients)
{
    // Isolates the Sampler from the prefilter: scipy's own coefficients, rounded to float.
    const Dense f = readRandomVolume();
    const Dense cm = readRandomMirrorCoefficients();
    const auto pts = readPoints("points_mirror.txt");
    ASSERT_EQ(cm.v.size(), 210u);
    const double R = rangeOf(f, 0.0);
    const auto data = gridFromBox(f, 0.0, false);
    const auto coeffs =
        mirroredCoefficientGrid(f, [&](int i, int j, int k) { return cm.at(i, j, k); });
    Sampler s(*data, coeffs.get(), Filter::BSplineInterp, Gradient::Analytic);
    compareSpline(pts, R, "mirror: Sampler on scipy's coefficients (float grid)",
                  [&](const openvdb::Vec3d& p, double& v, openvdb::Vec3d& g) {
                      sampleThroughSampler(s, p, v, g);
                  });
}

TEST_F(ScipySampling, MirrorTrilinearInsideTheBox)
{
    const Dense f = readRandomVolume();
    const auto pts = readPoints("points_mirror.txt");
    const auto data = gridFromBox(f, 0.0, false);
    Sampler s(*data, nullptr, Filter::Trilinear, Gradient::None);
    compareTrilinear(pts, rangeOf(f, 0.0), "mirror: Sampler trilinear (order=1)", s);
}

// ------------------------------------------------------------------------ constant background

namespace {

/// buildCoefficients() of @a data compared with the reference coefficients, then the
/// Sampler (both precisions) with the reference values and gradients, and trilinear.
void checkConstantGrid(const openvdb::FloatGrid& data, const ConstantRef& ref,
                       const std::vector<RefPoint>& pts, const std::string& label)
{
    const double R = rangeOf(ref.data, ref.background);
    CoefficientOptions opt;
    opt.relTolerance = 1e-7;
    const openvdb::FloatGrid::Ptr coeffs = buildCoefficients(data, opt);
    ASSERT_TRUE(coeffs);
    EXPECT_EQ(coeffs->background(), float(ref.background));

    // the stored coefficients at every tap of every reference point
    double cmax = 0.0, cerr = 0.0;
    openvdb::Coord worst;
    auto acc = coeffs->getConstAccessor();
    for (int k = 0; k < ref.coeffs.n[2]; ++k)
        for (int j = 0; j < ref.coeffs.n[1]; ++j)
            for (int i = 0; i < ref.coeffs.n[0]; ++i) {
                const openvdb::Coord ijk(i + ref.coeffs.o[0], j + ref.coeffs.o[1],
                                         k + ref.coeffs.o[2]);
                const double c = ref.coeffs.at(ijk[0], ijk[1], ijk[2]);
                const double e = std::abs(double(acc.getValue(ijk)) - c);
                cmax = std::max(cmax, std::abs(c));
                if (e > cerr) {
                    cerr = e;
                    worst = ijk;
                }
            }
    EXPECT_LE(cerr, 1e-6 * cmax) << label << ": coefficient at " << worst << ": "
                                 << acc.getValue(worst) << " vs scipy "
                                 << ref.coeffs.at(worst[0], worst[1], worst[2]);
    std::printf("[scipy] %-58s max |coefficient err| = %.3g R (bound 1e-6 max|c| = %.3g R)\n",
                (label + ": buildCoefficients").c_str(), cerr / R, 1e-6 * cmax / R);

    for (Precision prec : {Precision::Float, Precision::Double}) {
        Sampler s(data, coeffs.get(), Filter::BSplineInterp, Gradient::Analytic, prec);
        const std::string l =
            label + (prec == Precision::Float ? ": Sampler float" : ": Sampler double");
        compareSpline(pts, R, l.c_str(),
                      [&](const openvdb::Vec3d& p, double& v, openvdb::Vec3d& g) {
                          sampleThroughSampler(s, p, v, g);
                      });
    }
    Sampler tri(data, nullptr, Filter::Trilinear, Gradient::None);
    compareTrilinear(pts, R, (label + ": Sampler trilinear").c_str(), tri);
}

} // namespace

TEST_F(ScipySampling, ConstantSamplerOnScipyCoefficients)
{
    // Isolates the Sampler from buildCoefficients(): scipy's coefficients of the field
    // (rounded to float) over the box holding every tap, in a grid with background b.
    const ConstantRef ref = readConstantVolume();
    const auto pts = readPoints("points_constant.txt");
    ASSERT_EQ(ref.data.v.size(), 9u * 8u * 7u);
    const auto data = gridFromBox(ref.data, ref.background, false);
    const auto coeffs = gridFromBox(ref.coeffs, ref.background, false);
    coeffs->setName(coefficientGridName("density"));
    coeffs->insertMeta(coeffmeta::kSource, openvdb::StringMetadata("density"));
    coeffs->insertMeta(coeffmeta::kKind, openvdb::StringMetadata("bspline-interp"));
    for (Precision prec : {Precision::Float, Precision::Double}) {
        Sampler s(*data, coeffs.get(), Filter::BSplineInterp, Gradient::Analytic, prec);
        compareSpline(pts, rangeOf(ref.data, ref.background),
                      prec == Precision::Float
                          ? "grid-constant: Sampler on scipy's coefficients, float"
                          : "grid-constant: Sampler on scipy's coefficients, double",
                      [&](const openvdb::Vec3d& p, double& v, openvdb::Vec3d& g) {
                          sampleThroughSampler(s, p, v, g);
                      });
    }
}

TEST_F(ScipySampling, ConstantBackgroundAllBoxVoxelsActive)
{
    const ConstantRef ref = readConstantVolume();
    const auto pts = readPoints("points_constant.txt");
    ASSERT_EQ(ref.data.v.size(), 9u * 8u * 7u);
    const auto grid = gridFromBox(ref.data, ref.background, false);
    checkConstantGrid(*grid, ref, pts, "grid-constant, accessor, whole box");
}

TEST_F(ScipySampling, ConstantBackgroundOnlyDataVoxelsActive)
{
    // The same field: voxels equal to the background left unset (inactive background).
    const ConstantRef ref = readConstantVolume();
    const auto pts = readPoints("points_constant.txt");
    ASSERT_EQ(ref.data.v.size(), 9u * 8u * 7u);
    const auto grid = gridFromBox(ref.data, ref.background, true);
    EXPECT_EQ(grid->activeVoxelCount(), openvdb::Index64(5 * 4 * 3));
    checkConstantGrid(*grid, ref, pts, "grid-constant, accessor, data voxels only");
}

TEST_F(ScipySampling, ConstantBackgroundGridFromDense)
{
    const ConstantRef ref = readConstantVolume();
    const auto pts = readPoints("points_constant.txt");
    ASSERT_EQ(ref.data.v.size(), 9u * 8u * 7u);
    DenseVolume vol;
    vol.dims = {
        {std::size_t(ref.data.n[0]), std::size_t(ref.data.n[1]), std::size_t(ref.data.n[2])}};
    vol.values.assign(ref.data.v.begin(), ref.data.v.end());
    GridOptions go;
    go.background = float(ref.background);
    const auto grid = gridFromDense(vol, go);
    ASSERT_TRUE(grid);
    EXPECT_EQ(grid->background(), float(ref.background));
    checkConstantGrid(*grid, ref, pts, "grid-constant, gridFromDense");
}

TEST_F(ScipySampling, ConstantBackgroundDensePrefilterPadded)
{
    // prefilterVolume(Boundary::Constant) on the data box padded with 8 voxels of b
    // (more than the 4 the taps need), evaluated in double with the library's kernels.
    const ConstantRef ref = readConstantVolume();
    const auto pts = readPoints("points_constant.txt");
    ASSERT_EQ(ref.data.v.size(), 9u * 8u * 7u);
    const int pad = 8;
    Dense c;
    for (int a = 0; a < 3; ++a) {
        c.o[a] = -pad;
        c.n[a] = ref.data.n[a] + 2 * pad;
    }
    std::vector<float> buf(std::size_t(c.n[0] * c.n[1] * c.n[2]), float(ref.background));
    for (int k = 0; k < ref.data.n[2]; ++k)
        for (int j = 0; j < ref.data.n[1]; ++j)
            for (int i = 0; i < ref.data.n[0]; ++i)
                buf[std::size_t(i + pad)
                    + std::size_t(c.n[0])
                          * (std::size_t(j + pad) + std::size_t(c.n[1]) * std::size_t(k + pad))] =
                    float(ref.data.at(i, j, k));
    PrefilterOptions opt;
    opt.boundary = Boundary::Constant;
    opt.background = ref.background;
    prefilterVolume(buf.data(), std::size_t(c.n[0]), std::size_t(c.n[1]), std::size_t(c.n[2]), opt);
    c.v.assign(buf.begin(), buf.end());
    compareSpline(pts, rangeOf(ref.data, ref.background),
                  "grid-constant: prefilterVolume(float, Constant) + kernels",
                  [&](const openvdb::Vec3d& p, double& v, openvdb::Vec3d& g) {
                      evalSpline([&](int i, int j, int k) { return c.at(i, j, k); }, p, v, g);
                  });
}
