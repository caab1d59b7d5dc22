// Test fields with closed-form value, gradient and isosurface points (docs/bspline.md §5), and
// small helpers.
#include <splinevdb/bench/Bench.h>

#include <cmath>
#include <memory>
#include <random>

namespace splinevdb {
namespace bench {

using openvdb::Vec3d;

namespace {
constexpr double kPi = 3.14159265358979323846;
} // namespace

std::vector<Method> allMethods()
{
    std::vector<Method> m;
    for (Filter f : allFilters())
        for (Gradient g : allGradients())
            if (isValidPair(f, g)) m.push_back({f, g});
    return m;
}

std::string methodName(const Method& m)
{
    return std::string(filterName(m.filter)) + "/" + gradientName(m.gradient);
}

double angleBetween(const Vec3d& a, const Vec3d& b)
{
    return std::atan2(a.cross(b).length(), a.dot(b));
}

double fittedOrder(const std::vector<double>& h, const std::vector<double>& errors)
{
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const double m = double(h.size());
    for (std::size_t i = 0; i < h.size(); ++i) {
        const double x = std::log(h[i]), y = std::log(errors[i]);
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
    }
    return (m * sxy - sx * sy) / (m * sxx - sx * sx);
}

TestField marschnerLobb(int nodes)
{
    // docs/bspline.md §5: fM = 6, a = 0.25 on [-1,1]^3; nodes at -1 + h i, h = 2/(nodes-1).
    constexpr double a = 0.25, fM = 6.0, k = a / (2.0 * (1.0 + a));
    TestField f;
    f.name = "marschner-lobb-" + std::to_string(nodes);
    f.spacing = 2.0 / (nodes - 1);
    f.iso = 0.5;
    f.value = [](const Vec3d& p) {
        const double r = std::sqrt(p[0] * p[0] + p[1] * p[1]);
        return (1.0 - std::sin(kPi * p[2] / 2.0)
                + a * (1.0 + std::cos(2.0 * kPi * fM * std::cos(kPi * r / 2.0))))
               / (2.0 * (1.0 + a));
    };
    f.gradient = [](const Vec3d& p) {
        const double r = std::sqrt(p[0] * p[0] + p[1] * p[1]);
        // sin(pi r/2)/r = (pi/2) sinc(r/2), finite at r = 0.
        const double u = kPi * r / 2.0;
        const double sincTerm = r < 1e-12 ? kPi / 2.0 : std::sin(u) / r;
        const double s = k * kPi * kPi * fM * std::sin(2.0 * kPi * fM * std::cos(u)) * sincTerm;
        return Vec3d(s * p[0], s * p[1],
                     -(kPi / 2.0) * std::cos(kPi * p[2] / 2.0) / (2.0 * (1.0 + a)));
    };
    f.isoPoints = [](std::size_t n, unsigned seed) {
        // Closed form of the 0.5 surface: z = (2/pi) asin(a cos(2 pi fM cos(pi r/2))), r < 1.
        std::mt19937_64 rng(seed);
        std::uniform_real_distribution<double> u(-1.0, 1.0);
        std::vector<Vec3d> pts;
        while (pts.size() < n) {
            const double x = u(rng), y = u(rng), r = std::sqrt(x * x + y * y);
            if (r >= 1.0) continue;
            pts.emplace_back(
                x, y,
                (2.0 / kPi) * std::asin(a * std::cos(2.0 * kPi * fM * std::cos(kPi * r / 2.0))));
        }
        return pts;
    };
    return f;
}

TestField sphereDistance()
{
    constexpr double R = 0.6;
    TestField f;
    f.name = "sphere-sdf-h0.1";
    f.spacing = 0.1; // radius 6 voxels
    f.iso = 0.0;
    f.value = [](const Vec3d& p) { return p.length() - R; };
    f.gradient = [](const Vec3d& p) {
        const double l = p.length();
        return l > 0 ? p / l : Vec3d(0.0);
    };
    // The distance has a kink at the centre: measure values in the shell within 2 voxels of the
    // surface.
    f.valueRegion = [](const Vec3d& p) { return std::abs(p.length() - R) < 0.2; };
    f.isoPoints = [](std::size_t n, unsigned seed) {
        std::mt19937_64 rng(seed);
        std::normal_distribution<double> g(0.0, 1.0);
        std::vector<Vec3d> pts;
        while (pts.size() < n) {
            Vec3d d(g(rng), g(rng), g(rng));
            if (d.length() < 1e-6) continue;
            pts.push_back(d * (R / d.length()));
        }
        return pts;
    };
    return f;
}

TestField bandLimited()
{
    struct Wave {
        Vec3d nu;
        double amp, phase;
    };
    auto waves = std::make_shared<std::vector<Wave>>();
    const double h = 0.05, nuMax = 1.0 / (6.0 * h); // at least 6 samples per wavelength
    std::mt19937_64 rng(12345);
    std::normal_distribution<double> g(0.0, 1.0);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < 8; ++i) {
        Vec3d d(g(rng), g(rng), g(rng));
        d.normalize();
        waves->push_back({d * (0.5 + (nuMax - 0.5) * u(rng)), 0.25, 2.0 * kPi * u(rng)});
    }
    TestField f;
    f.name = "band-limited";
    f.spacing = h;
    f.iso = 0.0;
    f.value = [waves](const Vec3d& p) {
        double s = 0;
        for (const Wave& w : *waves) s += w.amp * std::cos(2.0 * kPi * w.nu.dot(p) + w.phase);
        return s;
    };
    f.gradient = [waves](const Vec3d& p) {
        Vec3d s(0.0);
        for (const Wave& w : *waves)
            s -= w.nu * (w.amp * 2.0 * kPi * std::sin(2.0 * kPi * w.nu.dot(p) + w.phase));
        return s;
    };
    const auto value = f.value;
    const auto gradient = f.gradient;
    f.isoPoints = [value, gradient](std::size_t n, unsigned seed) {
        // Newton projection onto f = 0 from random starts; keep converged points away from critical
        // points.
        std::mt19937_64 r(seed);
        std::uniform_real_distribution<double> c(-0.9, 0.9);
        std::vector<Vec3d> pts;
        while (pts.size() < n) {
            Vec3d p(c(r), c(r), c(r));
            bool ok = false;
            for (int it = 0; it < 40; ++it) {
                const Vec3d gr = gradient(p);
                const double fv = value(p), g2 = gr.lengthSqr();
                if (g2 < 1e-2) break;
                p -= gr * (fv / g2);
                if (std::abs(value(p)) < 1e-13) {
                    ok = gradient(p).length() > 0.3;
                    break;
                }
            }
            if (ok && std::abs(p[0]) <= 1 && std::abs(p[1]) <= 1 && std::abs(p[2]) <= 1)
                pts.push_back(p);
        }
        return pts;
    };
    return f;
}

openvdb::FloatGrid::Ptr sampleField(const TestField& f)
{
    openvdb::initialize();
    auto grid = openvdb::FloatGrid::create(f.background);
    auto xf = openvdb::math::Transform::createLinearTransform(f.spacing);
    xf->postTranslate(f.lo);
    grid->setTransform(xf);
    grid->setName(f.name);
    openvdb::Coord n;
    for (int a = 0; a < 3; ++a) n[a] = int(std::lround((f.hi[a] - f.lo[a]) / f.spacing));
    auto acc = grid->getAccessor();
    for (int i = -f.margin; i <= n[0] + f.margin; ++i)
        for (int j = -f.margin; j <= n[1] + f.margin; ++j)
            for (int k = -f.margin; k <= n[2] + f.margin; ++k)
                acc.setValue(openvdb::Coord(i, j, k),
                             float(f.value(f.lo + Vec3d(i, j, k) * f.spacing)));
    return grid;
}

} // namespace bench
} // namespace splinevdb
