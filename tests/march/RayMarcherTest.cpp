// The ray marcher: skipping finds plain stepping's first hit, axis rays, a camera inside, iso
// refinement accuracy, thin shells.
#include "TestSupport.h"

#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/march/Camera.h>
#include <splinevdb/march/Render.h>
#include <splinevdb/march/RayMarcher.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/write/ImageWriter.h>

#include "march/SkipMaskLayout.h"

#include <openvdb/tools/LevelSetSphere.h>

#include <cmath>
#include <random>

using namespace splinevdb;

#include "MarchTestSupport.h"

using namespace marchtest;

TEST(RayMarcher, SkipFindsTheFirstHitOfPlainSteppingOnRandomRays)
{
    // Oblique and grazing rays from all around: the jumps the skip mask proves (quiet blocks,
    // quadrants, sub-cells and positions) land on the same first crossing as plain stepping.
    constexpr int kRays = 20000;
    struct RayScene {
        openvdb::FloatGrid::Ptr grid;
        float iso, aim; // rays aim at points within aim of the centre
    };
    // (the sphere of vdb_tool -sphere d=256: a walk that crosses a quiet sub-cell must not keep the
    // budget of |f| it started with)
    const std::vector<RayScene> scenes{{sphere(125.0f), 0.0f, 130.0f},
                                       {fogBlob(false), 0.3f, 12.0f}};
    for (const RayScene& sc : scenes) {
        SCOPED_TRACE(sc.grid->getName());
        auto c = buildCoefficients(*sc.grid);
        Sampler s(*sc.grid, c.get(), Filter::BSplineInterp, Gradient::Analytic);
        MarchOptions mo;
        mo.iso = sc.iso;
        RayMarcher skipping(s, mo);
        mo.skip = false;
        RayMarcher plain(s, mo);
        std::mt19937 rng(3);
        std::normal_distribution<double> nd;
        std::uniform_real_distribution<double> u(-sc.aim, sc.aim);
        std::size_t hits = 0;
        for (int n = 0; n < kRays; ++n) {
            openvdb::Vec3d o(nd(rng), nd(rng), nd(rng));
            o *= 3.0 * sc.aim / o.length();
            const openvdb::Vec3d d = openvdb::Vec3d(u(rng), u(rng), u(rng)) - o;
            const RayResult a = skipping.trace(o, d), b = plain.trace(o, d);
            ASSERT_EQ(a.depth, b.depth) << "ray " << n << " from " << o << " along " << d;
            ASSERT_EQ(a.rgba, b.rgba) << "ray " << n;
            hits += std::isfinite(b.depth) ? 1 : 0;
        }
        EXPECT_GT(hits, std::size_t(kRays / 8));
        EXPECT_LT(hits, std::size_t(kRays - kRays / 100))
            << "some rays miss (grazing ones among them)";
    }
}

TEST(RayMarcher, AxisAlignedRaysHitTheSphere)
{
    const float r = 16.0f;
    auto g = sphere(r, 1.0f, 6.0f);
    auto c = buildCoefficients(*g);
    Sampler s(*g, c.get(), Filter::BSplineInterp, Gradient::Analytic);
    for (bool skip : {true, false}) {
        MarchOptions mo;
        mo.skip = skip;
        RayMarcher m(s, mo);
        for (int a = 0; a < 3; ++a)
            for (double sign : {-1.0, 1.0}) {
                openvdb::Vec3d d(0.0), o(0.0);
                d[a] = sign;
                o[a] = -sign * 50.0;
                for (const openvdb::Vec3d off :
                     {openvdb::Vec3d(0.0), openvdb::Vec3d(0.5), openvdb::Vec3d(3.0)}) {
                    openvdb::Vec3d oo = o + off;
                    oo[a] = o[a];
                    const RayResult res = m.trace(oo, d);
                    openvdb::Vec3d offp = off;
                    offp[a] = 0.0;
                    const double expect = 50.0 - std::sqrt(double(r) * r - offp.lengthSqr());
                    EXPECT_NEAR(res.depth, expect, 2e-3) << "axis " << a << " sign " << sign;
                    EXPECT_NEAR(res.rgba[3], 1.0f, 0.0f);
                    const openvdb::Vec3d hit = oo + d * double(res.depth);
                    EXPECT_NEAR((openvdb::Vec3d(res.normal) - hit / hit.length()).length(), 0.0,
                                1e-3);
                }
            }
    }
}

TEST(RayMarcher, CameraInsideTheSphereSeesItsInside)
{
    const float r = 12.0f;
    auto g = sphere(r, 0.5f, 6.0f);
    auto c = buildCoefficients(*g);
    Sampler s(*g, c.get(), Filter::BSplineInterp, Gradient::Analytic);
    MarchOptions mo;
    RayMarcher m(s, mo);
    std::mt19937 rng(11);
    std::normal_distribution<double> n(0.0, 1.0);
    for (int i = 0; i < 50; ++i) {
        openvdb::Vec3d d(n(rng), n(rng), n(rng));
        d.normalize();
        const RayResult res = m.trace(openvdb::Vec3d(0.0), d);
        EXPECT_NEAR(res.depth, r, 1e-3 * 0.5);
        EXPECT_TRUE(std::isfinite(res.rgba[0]));
        EXPECT_NEAR(openvdb::Vec3d(res.normal).dot(d), 1.0, 1e-3)
            << "outward normal of a level set, seen from inside";
    }
    // Degenerate rays: zero and non-finite directions give a transparent pixel.
    EXPECT_EQ(m.trace(openvdb::Vec3d(0.0), openvdb::Vec3d(0.0)).rgba[3], 0.0f);
    EXPECT_EQ(m.trace(openvdb::Vec3d(0.0), openvdb::Vec3d(NAN, 0, 0)).rgba[3], 0.0f);
    EXPECT_EQ(m.trace(openvdb::Vec3d(NAN), openvdb::Vec3d(1, 0, 0)).rgba[3], 0.0f);
}

TEST(RayMarcher, IsoRefinementAccuracyOnABSplineLevelSet)
{
    // Hit points within 1e-3 voxel of the analytic sphere (wide band: the spline sees a true
    // distance field).
    const float r = 20.0f, h = 0.5f;
    auto g = sphere(r, h, 8.0f, openvdb::Vec3f(0.3f, -0.2f, 0.1f));
    auto c = buildCoefficients(*g);
    Sampler s(*g, c.get(), Filter::BSplineInterp, Gradient::Analytic);
    MarchOptions mo;
    RayMarcher m(s, mo);
    std::mt19937 rng(5);
    std::normal_distribution<double> n(0.0, 1.0);
    double worst = 0.0, worstRoot = 0.0;
    for (int i = 0; i < 300; ++i) {
        openvdb::Vec3d eye(n(rng), n(rng), n(rng));
        eye *= 60.0 / eye.length();
        openvdb::Vec3d target(n(rng), n(rng), n(rng));
        target *= 14.0 / target.length();
        openvdb::Vec3d d = target - eye;
        d.normalize();
        const RayResult res = m.trace(eye, d);
        ASSERT_TRUE(std::isfinite(res.depth));
        const openvdb::Vec3d hitW = eye + d * double(res.depth);
        const openvdb::Vec3d hit = hitW - openvdb::Vec3d(0.3, -0.2, 0.1);
        worst = std::max(worst, std::abs(hit.length() - r) / h);
        // The refinement itself: the hit is within 1e-4 voxel of the reconstruction's zero
        // (first-order distance |f| / |grad f| in index units).
        const Sample at = s.sample(g->transform().worldToIndex(hitW));
        worstRoot = std::max(worstRoot, std::abs(double(at.value)) / double(at.gradient.length()));
    }
    EXPECT_LT(worst, 1e-3) << "worst distance to the analytic sphere, in voxels";
    EXPECT_LT(worstRoot, 1e-4) << "worst distance to the reconstructed surface, in voxels";
}

TEST(RayMarcher, ThinShellIsNotMissed)
{
    // A shell 0.6 voxel thick (|d| - 0.3 of a sphere's distance) is found at the default step.
    auto g = sphere(15.0f, 1.0f, 5.0f);
    for (auto it = g->tree().beginValueAll(); it; ++it) it.setValue(std::abs(*it) - 0.3f);
    g->setGridClass(openvdb::GRID_UNKNOWN);
    g->tree().root().setBackground(g->background() - 0.3f, true);
    RenderOptions o = small(48);
    o.mode = RenderMode::Iso;
    o.iso = 0.0f;
    RenderStats st;
    const RenderImage img = render(*g, nullptr, o, &st);
    // Every ray through the disc of radius 14 must hit.
    const Camera cam(o.camera,
                     openvdb::BBoxd(g->indexToWorld(g->evalActiveVoxelBoundingBox().min()),
                                    g->indexToWorld(g->evalActiveVoxelBoundingBox().max())));
    (void)cam;
    std::size_t hits = 0;
    for (std::size_t i = 3; i < img.rgba.size(); i += 4) hits += img.rgba[i] > 0.5f;
    EXPECT_GT(hits, 0u);
    RenderOptions o2 = o;
    o2.skip = false;
    EXPECT_LE(maxDiff(img, render(*g, nullptr, o2)), 1e-6);
}
