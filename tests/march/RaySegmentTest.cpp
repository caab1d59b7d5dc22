// RayMarcher::trace(origin, dir, RaySegment): the parts of a ray owned by boxes that tile the
// lattice box composite into the whole ray's result (iso: nearest depth; MIP: max; DVR: 'over').
#include "TestSupport.h"

#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/march/RayMarcher.h>
#include <splinevdb/sample/Sampler.h>

#include <openvdb/tools/LevelSetSphere.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

using namespace splinevdb;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

openvdb::FloatGrid::Ptr sphere(float radius, float voxel)
{
    initialize();
    auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(radius, openvdb::Vec3f(0.0f),
                                                                      voxel, 3.0f);
    g->setName("sphere");
    return g;
}

/// A CT-like phantom: soft tissue (100) in an ellipsoid, a bone shell (1200) inside it and a
/// denser insert (600), on a background of 0; anisotropic voxels.
openvdb::FloatGrid::Ptr phantom()
{
    initialize();
    auto g = openvdb::FloatGrid::create(0.0f);
    g->setName("ct");
    auto xf = openvdb::math::Transform::createLinearTransform(1.0);
    xf->preScale(openvdb::Vec3d(0.8, 0.8, 1.25));
    g->setTransform(xf);
    auto acc = g->getAccessor();
    for (int i = -24; i <= 24; ++i)
        for (int j = -20; j <= 20; ++j)
            for (int k = -14; k <= 14; ++k) {
                const double r = std::sqrt(i * i / 576.0 + j * j / 400.0 + k * k / 196.0);
                if (r > 1.0) continue;
                float v = 100.0f;
                if (r > 0.6 && r < 0.75) v = 1200.0f;
                if ((i - 5) * (i - 5) + j * j + k * k < 16) v = 600.0f;
                acc.setValue(openvdb::Coord(i, j, k), v);
            }
    return g;
}

/// Boxes tiling all of index space by the planes @a cuts (sorted) across axis @a axis: the outer
/// faces at +-infinity, so the tiling covers the lattice box with room for rounding.
std::vector<RaySegment> slabs(int axis, const std::vector<double>& cuts)
{
    std::vector<RaySegment> out;
    for (std::size_t i = 0; i <= cuts.size(); ++i) {
        RaySegment s;
        s.ownedMin = openvdb::Vec3d(-kInf);
        s.ownedMax = openvdb::Vec3d(kInf);
        s.ownedMin[axis] = i == 0 ? -kInf : cuts[i - 1];
        s.ownedMax[axis] = i == cuts.size() ? kInf : cuts[i];
        out.push_back(s);
    }
    return out;
}

/// The 2 x 2 boxes of the planes x = cx and y = cy.
std::vector<RaySegment> quadrants(double cx, double cy)
{
    std::vector<RaySegment> out;
    for (int qx = 0; qx < 2; ++qx)
        for (int qy = 0; qy < 2; ++qy) {
            RaySegment s;
            s.ownedMin = openvdb::Vec3d(qx ? cx : -kInf, qy ? cy : -kInf, -kInf);
            s.ownedMax = openvdb::Vec3d(qx ? kInf : cx, qy ? kInf : cy, kInf);
            out.push_back(s);
        }
    return out;
}

struct Part {
    RayResult r;
    double order; // ray parameter of the part's first lattice point (+inf: none)
};

/// Composites the parts of one ray the way a sort-last compositor does.
RayResult composite(RenderMode mode, std::vector<Part> parts, float mipLo, float mipHi)
{
    RayResult out;
    if (mode == RenderMode::Iso) {
        for (const Part& p : parts)
            if (p.r.depth < out.depth) out = p.r;
        return out;
    }
    if (mode == RenderMode::Mip) {
        for (const Part& p : parts) out.value = std::max(out.value, p.r.value);
        const float m = std::max(out.value, mipLo);
        float g = (m - mipLo) / (mipHi - mipLo);
        g = std::isfinite(g) ? std::min(std::max(g, 0.0f), 1.0f) : 0.0f;
        out.rgba = openvdb::Vec4f(g, g, g, g);
        return out;
    }
    std::sort(parts.begin(), parts.end(),
              [](const Part& a, const Part& b) { return a.order < b.order; });
    for (const Part& p : parts) out.rgba += p.r.rgba * (1.0f - out.rgba[3]); // premultiplied 'over'
    return out;
}

/// Parameter of the first lattice point the part owns, from the part's own stats-free probe: the
/// part's DVR/MIP samples are in ray order, so the order of the boxes along the ray is the order
/// of their entry points; the entry into each box is enough for slabs and quadrants.
double entryOf(const RaySegment& s, const openvdb::Vec3d& oi, const openvdb::Vec3d& di)
{
    double t0 = 0.0, t1 = kInf;
    for (int a = 0; a < 3; ++a) {
        const double d = std::abs(di[a]) < 1e-15 ? (std::signbit(di[a]) ? -1e-15 : 1e-15) : di[a];
        double ta = (s.ownedMin[a] - oi[a]) / d, tb = (s.ownedMax[a] - oi[a]) / d;
        if (std::isnan(ta)) ta = -kInf;
        if (std::isnan(tb)) tb = kInf;
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
    }
    return t0 <= t1 ? t0 : kInf;
}

struct Field {
    std::string name;
    openvdb::FloatGrid::Ptr grid, coeff;
    float iso, mipLo, mipHi;
    TransferFunction tf;
    std::vector<std::vector<RaySegment>> tilings;
    double aim; // world radius the rays aim within
};

std::vector<Field> fields()
{
    std::vector<Field> out;
    {
        Field f;
        f.name = "sphere";
        f.grid = sphere(14.0f, 0.5f); // index radius 28
        f.coeff = buildCoefficients(*f.grid);
        f.iso = 0.0f;
        f.mipLo = -1.5f;
        f.mipHi = 2.0f; // above the background (1.5): no ray stops early
        f.tf = TransferFunction({{-0.5f, 0.9f, 0.5f, 0.2f, 0.0f},
                                 {0.0f, 0.9f, 0.5f, 0.2f, 0.6f},
                                 {0.5f, 0.9f, 0.5f, 0.2f, 0.0f}});
        // planes through the sphere and so through its surface, on lattice-free positions and on
        // voxel centres (x = 0, y = 0 are index planes an axis ray lies in)
        f.tilings = {slabs(0, {0.0}), slabs(1, {-10.0, 3.25}), slabs(2, {-20.0, -5.5, 11.0}),
                     quadrants(0.0, 0.0), slabs(0, {-28.0, 28.0})};
        f.aim = 15.0;
        out.push_back(f);
    }
    {
        Field f;
        f.name = "ct";
        f.grid = phantom();
        f.coeff = buildCoefficients(*f.grid);
        f.iso = 500.0f;
        f.mipLo = 0.0f;
        f.mipHi = 1500.0f;
        f.tf = TransferFunction({{50.0f, 0.8f, 0.6f, 0.5f, 0.0f},
                                 {100.0f, 0.8f, 0.6f, 0.5f, 0.05f},
                                 {700.0f, 1.0f, 1.0f, 0.9f, 0.2f},
                                 {1200.0f, 1.0f, 1.0f, 0.9f, 0.9f}});
        f.tilings = {slabs(0, {2.0}), slabs(2, {-6.0, 0.0, 7.5}), quadrants(-3.0, 4.0),
                     slabs(1, {-8.0, 0.0, 8.0})};
        f.aim = 18.0;
        out.push_back(f);
    }
    return out;
}

/// Rays aimed at the field from all around, plus axis rays that lie in the tilings' planes.
std::vector<std::pair<openvdb::Vec3d, openvdb::Vec3d>> rays(const Field& f, int n)
{
    std::vector<std::pair<openvdb::Vec3d, openvdb::Vec3d>> out;
    std::mt19937 rng(7);
    std::normal_distribution<double> nd;
    std::uniform_real_distribution<double> u(-f.aim, f.aim);
    for (int i = 0; i < n; ++i) {
        openvdb::Vec3d o(nd(rng), nd(rng), nd(rng));
        o *= 3.0 * f.aim / o.length();
        out.emplace_back(o, openvdb::Vec3d(u(rng), u(rng), u(rng)) - o);
    }
    const openvdb::math::Transform& xf = f.grid->transform();
    for (const auto& tiling : f.tilings)
        for (const RaySegment& s : tiling)
            for (int a = 0; a < 3; ++a) {
                if (!std::isfinite(s.ownedMin[a])) continue;
                // world rays along both other axes, in the plane index[a] = ownedMin[a]
                for (int b = 0; b < 3; ++b) {
                    if (b == a) continue;
                    for (double sign : {-1.0, 1.0})
                        for (double off : {0.0, 2.5, -7.0}) {
                            openvdb::Vec3d pi(0.0);
                            pi[a] = s.ownedMin[a];
                            pi[3 - a - b] = off;
                            openvdb::Vec3d o = xf.indexToWorld(pi), d(0.0);
                            o[b] = -sign * 3.0 * f.aim;
                            d[b] = sign;
                            out.emplace_back(o, d);
                        }
                }
            }
    return out;
}

void expectSame(const RayResult& a, const RayResult& b, RenderMode mode, float mipHi,
                const std::string& what)
{
    if (mode == RenderMode::Dvr) {
        for (int i = 0; i < 4; ++i)
            ASSERT_NEAR(a.rgba[i], b.rgba[i], 1e-5) << what << " channel " << i;
        return;
    }
    ASSERT_EQ(a.rgba, b.rgba) << what;
    if (mode == RenderMode::Iso) {
        ASSERT_EQ(a.depth, b.depth) << what;
        ASSERT_EQ(a.normal, b.normal) << what;
    } else {
        // the whole ray stops at the first value that saturates the window, so only the
        // window's view of the maximum is the same
        ASSERT_EQ(std::min(a.value, mipHi), std::min(b.value, mipHi)) << what;
    }
}

} // namespace

TEST(RaySegment, TiledPartsCompositeToTheWholeRay)
{
    for (const Field& f : fields()) {
        Sampler s(*f.grid, f.coeff.get(), Filter::BSplineInterp, Gradient::Analytic);
        const openvdb::math::Transform& xf = f.grid->transform();
        const auto rs = rays(f, 600);
        for (RenderMode mode : {RenderMode::Iso, RenderMode::Mip, RenderMode::Dvr})
            for (bool skip : {true, false}) {
                SCOPED_TRACE(f.name + " " + renderModeName(mode) + (skip ? " skip" : " no-skip"));
                MarchOptions mo;
                mo.mode = mode;
                mo.skip = skip;
                mo.iso = f.iso;
                mo.tf = f.tf;
                mo.mipLo = f.mipLo;
                mo.mipHi = f.mipHi;
                mo.earlyAlpha = 1.0;
                RayMarcher m(s, mo);
                std::size_t hits = 0, partsUsed = 0, checked = 0;
                for (std::size_t ti = 0; ti < f.tilings.size(); ++ti)
                    for (std::size_t ri = 0; ri < rs.size(); ++ri) {
                        const auto& [o, d] = rs[ri];
                        RayStats whole, sum;
                        const RayResult ref = m.trace(o, d, &whole);
                        std::vector<Part> parts;
                        const openvdb::Vec3d oi = xf.worldToIndex(o);
                        const openvdb::Vec3d di =
                            xf.baseMap()->applyInverseJacobian(d / d.length());
                        for (const RaySegment& seg : f.tilings[ti]) {
                            Part p{m.trace(o, d, seg, &sum), entryOf(seg, oi, di)};
                            partsUsed += p.r.rgba[3] > 0.0f || std::isfinite(p.r.value) ? 1 : 0;
                            parts.push_back(p);
                        }
                        const RayResult got = composite(mode, parts, f.mipLo, f.mipHi);
                        expectSame(got, ref, mode, f.mipHi,
                                   "tiling " + std::to_string(ti) + " ray " + std::to_string(ri));
                        hits += ref.rgba[3] > 0.0f ? 1 : 0;
                        // Without skipping every lattice point is evaluated by exactly one part
                        // (unless the whole ray stopped early: saturated MIP, opaque DVR).
                        const bool stopped =
                            mode == RenderMode::Mip ? ref.value >= f.mipHi : ref.rgba[3] >= 1.0f;
                        if (!skip && mode != RenderMode::Iso && !stopped) {
                            ASSERT_EQ(sum.samples, whole.samples)
                                << "tiling " << ti << " ray " << ri;
                        }
                        checked += !skip && mode != RenderMode::Iso && !stopped ? 1 : 0;
                    }
                EXPECT_GT(hits, rs.size() / 4) << "the rays see the field";
                EXPECT_GT(partsUsed, 0u);
                if (!skip && mode != RenderMode::Iso) {
                    EXPECT_GT(checked, rs.size() / 2);
                }
            }
    }
}

TEST(RaySegment, BoxBoundaryThroughTheIsosurfaceKeepsTheHit)
{
    // Rays along x through the sphere's surface point (28, 0, 0)-ish and a cut exactly between two
    // lattice points around it, and at the hit itself: the part before the cut owns the interval.
    auto g = sphere(14.0f, 0.5f);
    auto c = buildCoefficients(*g);
    Sampler s(*g, c.get(), Filter::BSplineInterp, Gradient::Analytic);
    MarchOptions mo;
    RayMarcher m(s, mo);
    const openvdb::Vec3d o(-40.0, 0.3, -0.2), d(1.0, 0.0, 0.0);
    const RayResult ref = m.trace(o, d);
    ASSERT_TRUE(std::isfinite(ref.depth));
    const double hitX = g->transform().worldToIndex(o + d * double(ref.depth))[0];
    for (double dx : {-0.6, -0.25, -0.1, 0.0, 0.1, 0.25, 0.6}) {
        SCOPED_TRACE(dx);
        std::vector<Part> parts;
        for (const RaySegment& seg : slabs(0, {hitX + dx}))
            parts.push_back({m.trace(o, d, seg), 0.0});
        const RayResult got = composite(RenderMode::Iso, parts, 0.0f, 1.0f);
        EXPECT_EQ(got.depth, ref.depth);
        EXPECT_EQ(got.rgba, ref.rgba);
        EXPECT_EQ(got.normal, ref.normal);
        // The interval of the hit (lattice spacing 0.5 index units) lies wholly before a cut 0.6
        // after it and wholly after a cut 0.6 before it: the part before the cut reports it or
        // nothing (the part after it sees the far side of the sphere too).
        if (dx > 0.5) {
            EXPECT_EQ(parts[0].r.depth, ref.depth);
        }
        if (dx < -0.5) {
            EXPECT_FALSE(std::isfinite(parts[0].r.depth));
        }
        EXPECT_TRUE(std::isfinite(parts[1].r.depth));
    }
}

TEST(RaySegment, LatticeBoxAnchorsTheLatticeAndEmptyPartsAreEmpty)
{
    auto g = phantom();
    auto c = buildCoefficients(*g);
    Sampler s(*g, c.get(), Filter::BSplineInterp, Gradient::Analytic);
    MarchOptions mo;
    mo.mode = RenderMode::Mip;
    mo.mipLo = 0.0f;
    mo.mipHi = 2000.0f;
    RayMarcher m(s, mo);
    const openvdb::Vec3d o(0.3, -60.0, 1.1), d(0.05, 1.0, -0.02);
    // The lattice box given explicitly as bounds() is the default lattice.
    RaySegment whole;
    whole.ownedMin = openvdb::Vec3d(-kInf);
    whole.ownedMax = openvdb::Vec3d(kInf);
    RaySegment explicitBox = whole;
    explicitBox.latticeBox = m.bounds();
    RayStats a, b;
    const RayResult ra = m.trace(o, d, whole, &a), rb = m.trace(o, d, explicitBox, &b),
                    ref = m.trace(o, d);
    EXPECT_EQ(ra.rgba, ref.rgba);
    EXPECT_EQ(ra.value, ref.value);
    EXPECT_EQ(rb.value, ref.value);
    EXPECT_EQ(a.samples, b.samples);
    EXPECT_GT(ref.value, 1000.0f) << "the ray crosses the bone shell";
    // A larger lattice box moves the lattice (other points) and still sees the shell.
    RaySegment shifted = whole;
    shifted.latticeBox = m.bounds();
    shifted.latticeBox.min().offset(-3);
    const RayResult rs = m.trace(o, d, shifted);
    EXPECT_GT(rs.value, 1000.0f);
    // A part whose box the ray misses returns the empty result.
    RaySegment missed = whole;
    missed.ownedMin = openvdb::Vec3d(100.0, -kInf, -kInf);
    RayStats st;
    const RayResult rm = m.trace(o, d, missed, &st);
    EXPECT_EQ(rm.rgba, openvdb::Vec4f(0.0f));
    EXPECT_EQ(rm.value, -std::numeric_limits<float>::infinity());
    EXPECT_FALSE(std::isfinite(rm.depth));
    EXPECT_EQ(st.samples, 0u);
    // An empty owned box (min = max) owns nothing either.
    RaySegment flat = whole;
    flat.ownedMin[1] = flat.ownedMax[1] = 0.0;
    EXPECT_EQ(m.trace(o, d, flat).value, -std::numeric_limits<float>::infinity());
}
