// The bench's measurements: accuracy, speed, memory, precision, convergence, tolerance, Fig. 5.
#include <splinevdb/bench/Bench.h>

#include <splinevdb/coeff/Prefilter.h>
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/grid/GridFromDense.h>
#include <splinevdb/march/Render.h>
#include <splinevdb/read/VolumeReader.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/write/ImageWriter.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

namespace splinevdb {
namespace bench {

using openvdb::Vec3d;
using Clock = std::chrono::steady_clock;

namespace {

constexpr double kRadToDeg = 57.29577951308232;

double secondsSince(Clock::time_point t0)
{
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// Reports @a percent of the current phase; throws when the user interrupted.
void tick(openvdb::util::NullInterrupter* p, int percent)
{
    if (p && p->wasInterrupted(percent)) throw Error("bench interrupted");
}

/// Uniform random world points of the field's box that lie in its value region.
std::vector<Vec3d> valuePoints(const TestField& f, std::size_t n, unsigned seed)
{
    std::mt19937_64 rng(seed);
    std::vector<Vec3d> pts;
    pts.reserve(n);
    while (pts.size() < n) {
        Vec3d p;
        for (int a = 0; a < 3; ++a)
            p[a] = std::uniform_real_distribution<double>(f.lo[a], f.hi[a])(rng);
        if (!f.valueRegion || f.valueRegion(p)) pts.push_back(p);
    }
    return pts;
}

/// Uniform random index points of an index box.
std::vector<Vec3d> randomIndexPoints(const openvdb::CoordBBox& box, std::size_t n, unsigned seed)
{
    std::mt19937_64 rng(seed);
    std::vector<Vec3d> pts(n);
    for (auto& p : pts)
        for (int a = 0; a < 3; ++a)
            p[a] = std::uniform_real_distribution<double>(box.min()[a], box.max()[a])(rng);
    return pts;
}

/// Index points along parallel rays through @a box with 0.5-voxel steps, in ray order
/// (ray-coherent).
std::vector<Vec3d> rayIndexPoints(const openvdb::CoordBBox& box, std::size_t n, unsigned seed)
{
    std::mt19937_64 rng(seed);
    Vec3d d(1.0, 0.7, 0.45);
    d.normalize();
    const Vec3d lo = box.min().asVec3d(), hi = box.max().asVec3d();
    std::vector<Vec3d> pts;
    pts.reserve(n);
    while (pts.size() < n) {
        // Start on the three faces the rays enter through, chosen uniformly at random.
        Vec3d p;
        for (int a = 0; a < 3; ++a)
            p[a] = std::uniform_real_distribution<double>(lo[a], hi[a])(rng);
        const int face = int(rng() % 3);
        p[face] = lo[face];
        for (; pts.size() < n; p += d * 0.5) {
            if (p[0] > hi[0] || p[1] > hi[1] || p[2] > hi[2]) break;
            pts.push_back(p);
        }
    }
    return pts;
}

/// ns per call of @a fn over @a pts: the fastest of three passes over thirds of the points (robust
/// to a busy machine).
template <typename Fn> double nsPerCall(const std::vector<Vec3d>& pts, Fn&& fn)
{
    double best = 1e300, sink = 0;
    const std::size_t chunk = std::max<std::size_t>(1, pts.size() / 3);
    for (std::size_t b = 0; b + chunk <= pts.size(); b += chunk) {
        const auto t0 = Clock::now();
        for (std::size_t i = b; i < b + chunk; ++i) sink += fn(pts[i]);
        best = std::min(best, 1e9 * secondsSince(t0) / double(chunk));
    }
    volatile double keep = sink;
    (void)keep;
    return best;
}

double percentile(std::vector<double> v, double q)
{
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[std::size_t(std::floor(q * double(v.size() - 1)))];
}

} // namespace

std::vector<AccuracyRow> measureAccuracy(const TestField& field, const std::vector<Method>& methods,
                                         std::size_t nValue, std::size_t nIso,
                                         openvdb::util::NullInterrupter* progress)
{
    auto grid = sampleField(field);
    openvdb::FloatGrid::Ptr coeffs = buildCoefficients(*grid);
    const auto vpts = valuePoints(field, nValue, 7);
    const auto ipts = field.isoPoints(nIso, 11);
    std::vector<double> vExact(vpts.size());
    for (std::size_t i = 0; i < vpts.size(); ++i) vExact[i] = field.value(vpts[i]);
    std::vector<Vec3d> gExact(ipts.size());
    for (std::size_t i = 0; i < ipts.size(); ++i) gExact[i] = field.gradient(ipts[i]);

    std::vector<AccuracyRow> rows;
    for (std::size_t m = 0; m < methods.size(); ++m) {
        tick(progress, int(100 * m / methods.size()));
        Sampler s(*grid, coeffs.get(), methods[m].filter, methods[m].gradient, Precision::Float);
        AccuracyRow r;
        r.field = field.name;
        r.method = methods[m];
        double sum2 = 0;
        for (std::size_t i = 0; i < vpts.size(); ++i) {
            const double e = std::abs(double(s.sampleWorld(vpts[i]).value) - vExact[i]);
            sum2 += e * e;
            r.valueMax = std::max(r.valueMax, e);
        }
        r.valueRms = std::sqrt(sum2 / double(vpts.size()));
        std::vector<double> ang(ipts.size());
        double g2 = 0;
        for (std::size_t i = 0; i < ipts.size(); ++i) {
            const Vec3d g(s.sampleWorld(ipts[i]).gradient);
            ang[i] = angleBetween(g, gExact[i]) * kRadToDeg;
            g2 += (g - gExact[i]).lengthSqr() / std::max(1e-300, gExact[i].lengthSqr());
        }
        r.gradientRms = std::sqrt(g2 / double(ipts.size()));
        double sum = 0;
        for (double a : ang) {
            sum += a;
            r.angleMax = std::max(r.angleMax, a);
        }
        r.angleMean = sum / double(ang.size());
        r.angleP95 = percentile(ang, 0.95);
        rows.push_back(r);
    }
    return rows;
}

std::vector<SpeedRow> measureSpeed(const std::string& name, const openvdb::FloatGrid& grid,
                                   const openvdb::FloatGrid* coefficients,
                                   const std::vector<Method>& methods, std::size_t points,
                                   openvdb::util::NullInterrupter* progress)
{
    openvdb::FloatGrid::Ptr own;
    if (!coefficients) {
        own = buildCoefficients(grid);
        coefficients = own.get();
    }
    openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox();
    const auto rnd = randomIndexPoints(box, points, 3);
    const auto ray = rayIndexPoints(box, points, 5);
    std::vector<SpeedRow> rows;
    for (std::size_t m = 0; m < methods.size(); ++m) {
        tick(progress, int(100 * m / methods.size()));
        Sampler s(grid, coefficients, methods[m].filter, methods[m].gradient, Precision::Float);
        // Value-only cost is the filter's with no gradient estimator (a wider gradient stencil is
        // not gathered).
        Sampler sv(grid, coefficients, methods[m].filter, Gradient::None, Precision::Float);
        SpeedRow r;
        r.grid = name;
        r.method = methods[m];
        auto value = [&](const Vec3d& p) { return double(sv.value(p)); };
        auto sample = [&](const Vec3d& p) {
            const Sample q = s.sample(p);
            return double(q.value + q.gradient[0]);
        };
        // warm-up
        nsPerCall(
            std::vector<Vec3d>(rnd.begin(), rnd.begin() + std::min<std::size_t>(rnd.size(), 2000)),
            value);
        r.nsValueRandom = nsPerCall(rnd, value);
        r.nsSampleRandom = nsPerCall(rnd, sample);
        r.nsValueRay = nsPerCall(ray, value);
        r.nsSampleRay = nsPerCall(ray, sample);
        rows.push_back(r);
    }
    return rows;
}

GridRow measureGrid(const std::string& name, const openvdb::FloatGrid& grid,
                    openvdb::FloatGrid::Ptr* coefficients)
{
    GridRow r;
    r.name = name;
    r.dims = grid.evalActiveVoxelDim();
    r.dataVoxels = grid.activeVoxelCount();
    r.dataBytes = grid.memUsage();
    const auto t0 = Clock::now();
    openvdb::FloatGrid::Ptr c = buildCoefficients(grid);
    r.coeffSeconds = secondsSince(t0);
    r.coeffVoxels = c->activeVoxelCount();
    r.coeffBytes = c->memUsage();
    if (coefficients) *coefficients = c;
    return r;
}

std::vector<PrecisionRow> measurePrecision(const openvdb::FloatGrid& grid,
                                           const openvdb::FloatGrid& coefficients,
                                           const std::vector<Method>& methods, std::size_t points)
{
    const double range = std::max(1e-30, dataRange(grid));
    openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox();
    const auto pts = randomIndexPoints(box, points, 9);
    std::vector<PrecisionRow> rows;
    for (const Method& m : methods) {
        Sampler sf(grid, &coefficients, m.filter, m.gradient, Precision::Float);
        Sampler sd(grid, &coefficients, m.filter, m.gradient, Precision::Double);
        PrecisionRow r;
        r.method = m;
        double gScale = 0, gMax = 0;
        for (const Vec3d& p : pts) {
            const Sample a = sf.sample(p), b = sd.sample(p);
            r.valueMax = std::max(r.valueMax, std::abs(double(a.value) - double(b.value)) / range);
            gMax = std::max(gMax, (Vec3d(a.gradient) - Vec3d(b.gradient)).length());
            gScale = std::max(gScale, Vec3d(b.gradient).length());
        }
        r.gradientMax = gMax / std::max(1e-30, gScale);
        rows.push_back(r);
    }
    return rows;
}

namespace {

// The convergence field of tests/sample/test_convergence.cpp: a sine product (or along x only).
constexpr double kTwoPi = 6.283185307179586;
const Vec3d kPhase(0.3, 0.7, 1.1);

double sineField(const Vec3d& w, bool oneD)
{
    if (oneD) return std::sin(kTwoPi * w[0] + kPhase[0]);
    return std::sin(kTwoPi * w[0] + kPhase[0]) * std::sin(kTwoPi * w[1] + kPhase[1])
           * std::sin(kTwoPi * w[2] + kPhase[2]);
}

Vec3d sineGradient(const Vec3d& w, bool oneD)
{
    if (oneD) return Vec3d(kTwoPi * std::cos(kTwoPi * w[0] + kPhase[0]), 0, 0);
    const double sx = std::sin(kTwoPi * w[0] + kPhase[0]), sy = std::sin(kTwoPi * w[1] + kPhase[1]),
                 sz = std::sin(kTwoPi * w[2] + kPhase[2]);
    const double cx = std::cos(kTwoPi * w[0] + kPhase[0]), cy = std::cos(kTwoPi * w[1] + kPhase[1]),
                 cz = std::cos(kTwoPi * w[2] + kPhase[2]);
    return Vec3d(kTwoPi * cx * sy * sz, kTwoPi * sx * cy * sz, kTwoPi * sx * sy * cz);
}

/// Order stated by docs/bspline.md §6 for the pair (0 when it states none).
double theoryOrder(const Method& m, bool ofValue)
{
    if (ofValue) {
        switch (m.filter) {
        case Filter::BSplineInterp:
            return 4.0;
        case Filter::BSplineApprox:
            return 2.0;
        case Filter::CatmullRom:
            return 3.0;
        default:
            return 0.0;
        }
    }
    if (m.filter == Filter::BSplineInterp && m.gradient == Gradient::Analytic) return 3.0;
    if (m.filter == Filter::BSplineApprox && m.gradient == Gradient::Analytic) return 2.0;
    if (m.gradient == Gradient::Central && m.filter != Filter::Nearest) return 2.0;
    return 0.0;
}

/// The rows measureConvergence fills: the cases of docs/bspline.md §6, with @a all one value row
/// per filter and one gradient row per method besides.
std::vector<ConvergenceRow> convergenceCases(bool all)
{
    // The cases of docs/bspline.md §6; Catmull-Rom's h^4 term is still 5% of its h^3 term at 96
    // samples per wavelength, so its value order is measured on a field varying along x only.
    std::vector<ConvergenceRow> rows;
    auto add = [&](Filter f, Gradient g, bool ofValue, bool oneD) {
        for (const auto& r : rows)
            if (r.method.filter == f && r.method.gradient == g && r.ofValue == ofValue
                && r.oneD == oneD)
                return;
        ConvergenceRow r;
        r.method = {f, g};
        r.ofValue = ofValue;
        r.oneD = oneD;
        r.samplesPerWavelength =
            oneD ? std::vector<int>{48, 96, 192} : std::vector<int>{12, 24, 48};
        r.theory = theoryOrder(r.method, ofValue);
        rows.push_back(r);
    };
    add(Filter::BSplineInterp, Gradient::Analytic, true, false);
    add(Filter::BSplineInterp, Gradient::Analytic, false, false);
    add(Filter::BSplineApprox, Gradient::Analytic, true, false);
    add(Filter::BSplineApprox, Gradient::Analytic, false, false);
    add(Filter::BSplineInterp, Gradient::Central, false, false);
    add(Filter::Trilinear, Gradient::Central, false, false);
    add(Filter::CatmullRom, Gradient::Analytic, true, true);
    if (all) {
        for (const Method& m : allMethods()) {
            add(m.filter, m.gradient, false, false);
            bool first = true; // one value row per filter
            for (const auto& r : rows)
                if (r.method.filter == m.filter && r.ofValue && !r.oneD) first = false;
            if (first) add(m.filter, m.gradient, true, false);
        }
    }
    return rows;
}

/// sineField sampled at n samples per wavelength (spacing h = 1/n) on [0,1]^3 (on [0,1] x {0} x {0}
/// when @a oneD) and 24 voxels beyond, so the grid edge does not pollute the error (docs/bspline.md
/// §5).
openvdb::FloatGrid::Ptr sampledSine(int n, bool oneD)
{
    const double h = 1.0 / n;
    const int margin = 24, ny = oneD ? 0 : n;
    auto grid = openvdb::FloatGrid::create(0.0f);
    {
        auto acc = grid->getAccessor();
        for (int i = -margin; i <= n + margin; ++i)
            for (int j = -margin; j <= ny + margin; ++j)
                for (int k = -margin; k <= ny + margin; ++k)
                    acc.setValue(openvdb::Coord(i, j, k),
                                 float(sineField(Vec3d(i, j, k) * h, oneD)));
    }
    grid->setTransform(openvdb::math::Transform::createLinearTransform(h));
    return grid;
}

} // namespace

std::vector<ConvergenceRow> measureConvergence(bool all, openvdb::util::NullInterrupter* progress)
{
    std::vector<ConvergenceRow> rows = convergenceCases(all);
    int done = 0;
    for (bool oneD : {false, true}) {
        const std::vector<int> ns =
            oneD ? std::vector<int>{48, 96, 192} : std::vector<int>{12, 24, 48};
        for (int n : ns) {
            tick(progress, 100 * done++ / 6);
            const openvdb::FloatGrid::Ptr grid = sampledSine(n, oneD);
            openvdb::FloatGrid::Ptr coeffs = buildCoefficients(*grid);
            std::mt19937_64 rng(77);
            std::uniform_real_distribution<double> u(0.0, 1.0);
            std::vector<Vec3d> pts(3000);
            for (auto& p : pts) p = oneD ? Vec3d(u(rng), 0.0, 0.0) : Vec3d(u(rng), u(rng), u(rng));
            for (auto& r : rows) {
                if (r.oneD != oneD) continue;
                Sampler s(*grid, coeffs.get(), r.method.filter, r.method.gradient,
                          Precision::Double);
                double e2 = 0;
                for (const Vec3d& w : pts) {
                    const Sample q = s.sampleWorld(w);
                    e2 += r.ofValue ? std::pow(double(q.value) - sineField(w, oneD), 2)
                                    : (Vec3d(q.gradient) - sineGradient(w, oneD)).lengthSqr();
                }
                r.errors.push_back(std::sqrt(e2 / double(pts.size())));
            }
        }
    }
    for (auto& r : rows) {
        std::vector<double> hs;
        for (int n : r.samplesPerWavelength) hs.push_back(1.0 / n);
        r.order = fittedOrder(hs, r.errors);
    }
    return rows;
}

std::vector<ToleranceRow> measureTolerance(const openvdb::FloatGrid& grid,
                                           const std::vector<double>& tolerances,
                                           std::size_t points)
{
    CoefficientOptions refOpt;
    refOpt.relTolerance = 1e-9;
    openvdb::FloatGrid::Ptr ref = buildCoefficients(grid, refOpt);
    const double range = std::max(1e-30, dataRange(grid));
    openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox();
    box.expand(3); // into the halo, where truncation shows first
    const auto pts = randomIndexPoints(box, points, 13);
    Sampler sRef(grid, ref.get(), Filter::BSplineInterp, Gradient::None, Precision::Double);
    std::vector<double> vRef(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) vRef[i] = sRef.value(pts[i]);
    std::vector<ToleranceRow> rows;
    for (double tol : tolerances) {
        CoefficientOptions o;
        o.relTolerance = tol;
        ToleranceRow r;
        r.tolerance = tol;
        r.halo = coefficientHalo(tol);
        const auto t0 = Clock::now();
        openvdb::FloatGrid::Ptr c = buildCoefficients(grid, o);
        r.buildSeconds = secondsSince(t0);
        r.activeVoxels = c->activeVoxelCount();
        r.bytes = c->memUsage();
        Sampler s(grid, c.get(), Filter::BSplineInterp, Gradient::None, Precision::Double);
        for (std::size_t i = 0; i < pts.size(); ++i)
            r.maxError = std::max(r.maxError, std::abs(double(s.value(pts[i])) - vRef[i]) / range);
        rows.push_back(r);
    }
    return rows;
}

GradientComparison compareGradients(const openvdb::FloatGrid& grid,
                                    const openvdb::FloatGrid* coefficients, float iso, int size,
                                    const std::string& png)
{
    GradientComparison out;
    out.gradients = {"central", "improved-central", "analytic"};
    // Frame the part of the volume above the iso value (its bounding sphere), seen from the side
    // (+x, z up).
    openvdb::CoordBBox isoBox;
    for (auto it = grid.cbeginValueOn(); it; ++it)
        if (*it >= iso) isoBox.expand(it.getBoundingBox());
    if (isoBox.empty()) isoBox = grid.evalActiveVoxelBoundingBox();
    const Vec3d c = grid.transform().indexToWorld(isoBox.getCenter());
    const double radius = 0.5
                          * (grid.transform().indexToWorld(isoBox.max().asVec3d())
                             - grid.transform().indexToWorld(isoBox.min().asVec3d()))
                                .length();
    std::vector<RenderImage> imgs;
    for (const std::string& g : out.gradients) {
        RenderOptions opt;
        opt.mode = RenderMode::Iso;
        opt.iso = iso;
        opt.filter = Filter::BSplineInterp;
        opt.gradient = parseGradient(g);
        opt.camera.width = opt.camera.height = size;
        opt.camera.lookat = c;
        opt.camera.eye = c + Vec3d(1.0, 0.0, 0.0) * (0.65 * radius / std::sin(20.0 / kRadToDeg));
        opt.camera.up = Vec3d(0.0, 0.0, 1.0);
        RenderStats st;
        imgs.push_back(render(grid, coefficients, opt, &st));
        out.renderMs.push_back(1e3 * st.totalSeconds);
    }
    // Panels: central | improved-central | analytic | 4 |central - analytic| | 4 |improved -
    // analytic|.
    RenderImage all;
    const int panels = 5;
    all.resize(panels * size, size, false, false);
    double dc = 0, di = 0;
    std::size_t hits = 0;
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            const std::size_t p = imgs[0].pixel(x, y);
            const bool hit = imgs[2].rgba[4 * p + 3] > 0 || imgs[0].rgba[4 * p + 3] > 0;
            double ec = 0, ei = 0;
            for (int c = 0; c < 3; ++c) {
                const float a = imgs[2].rgba[4 * p + c];
                const float d1 = std::abs(imgs[0].rgba[4 * p + c] - a),
                            d2 = std::abs(imgs[1].rgba[4 * p + c] - a);
                ec += d1 / 3.0;
                ei += d2 / 3.0;
                for (int k = 0; k < 3; ++k)
                    all.rgba[4 * all.pixel(k * size + x, y) + c] = imgs[k].rgba[4 * p + c];
                all.rgba[4 * all.pixel(3 * size + x, y) + c] = std::min(1.0f, 4.0f * d1);
                all.rgba[4 * all.pixel(4 * size + x, y) + c] = std::min(1.0f, 4.0f * d2);
            }
            for (int k = 0; k < panels; ++k) all.rgba[4 * all.pixel(k * size + x, y) + 3] = 1.0f;
            if (hit) {
                dc += ec;
                di += ei;
                ++hits;
            }
        }
    out.meanDiffCentral = hits ? dc / double(hits) : 0.0;
    out.meanDiffImproved = hits ? di / double(hits) : 0.0;
    writeImage(png, all);
    out.image = png;
    return out;
}

openvdb::FloatGrid::Ptr loadVolume(const std::string& path)
{
    DenseVolume vol = readVolume(path, ReadOptions{});
    GridOptions go;
    go.tolerance = 1e-3f;
    return gridFromDense(vol, go);
}

} // namespace bench
} // namespace splinevdb
