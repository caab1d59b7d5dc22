// Rendering: skip = no-skip on several scenes, skipping pays, no NaN, the coefficient region,
// step sizes and image shapes, grid selection.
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

TEST(Render, SkipMatchesNoSkipOnSeveralScenes)
{
    std::vector<Scene> scenes;
    {
        Scene s{"sphere iso persp", sphere(20.0f), small()};
        scenes.push_back(s);
        s.name = "sphere iso ortho along -x (axis-aligned rays)";
        s.opt.camera.projection = Projection::Orthographic;
        s.opt.camera.eye = openvdb::Vec3d(60, 0, 0);
        s.opt.camera.lookat = openvdb::Vec3d(0, 0, 0);
        s.opt.camera.up = openvdb::Vec3d(0, 0, 1);
        scenes.push_back(s);
        s.name = "sphere iso camera inside";
        s.opt = small();
        s.opt.camera.eye = openvdb::Vec3d(2, 1, 3);
        s.opt.camera.lookat = openvdb::Vec3d(0, 0, -10);
        s.opt.camera.fovY = 90;
        scenes.push_back(s);
        s.name = "sphere iso catmull-rom";
        s.opt = small();
        s.opt.filter = Filter::CatmullRom;
        scenes.push_back(s);
        s.name = "sphere iso nearest";
        s.opt.filter = Filter::Nearest;
        s.opt.gradient = Gradient::Central;
        scenes.push_back(s);
        s.name = "sphere iso mitchell, iso 1.5";
        s.opt.filter = Filter::Mitchell;
        s.opt.gradient = Gradient::Analytic;
        s.opt.iso = 1.5f;
        scenes.push_back(s);
    }
    {
        Scene s{"fog dvr", fogBlob(true), small()};
        s.opt.camera.lookat = openvdb::Vec3d(0, 0, 0);
        s.opt.camera.eye = openvdb::Vec3d(10, 20, 90);
        scenes.push_back(s);
        s.name = "fog dvr mitchell";
        s.opt.filter = Filter::Mitchell;
        scenes.push_back(s);
        s.name = "fog dvr bspline-approx improved-central";
        s.opt.filter = Filter::BSplineApprox;
        s.opt.gradient = Gradient::ImprovedCentral;
        scenes.push_back(s);
        s.name = "fog iso 0.5 two-sided";
        s.opt = small();
        s.opt.mode = RenderMode::Iso;
        s.opt.iso = 0.5f;
        scenes.push_back(s);
        s.name = "fog mip";
        s.opt.mode = RenderMode::Mip;
        scenes.push_back(s);
        s.name = "fog dvr ct-bone, axis-aligned ortho along +y";
        s.opt = small();
        s.opt.tf = "ct-bone";
        s.opt.camera.projection = Projection::Orthographic;
        s.opt.camera.eye = openvdb::Vec3d(0, -80, 0);
        s.opt.camera.lookat = openvdb::Vec3d(0, 0, 0);
        s.opt.camera.up = openvdb::Vec3d(0, 0, 1);
        scenes.push_back(s);
    }
    for (const Scene& s : scenes) expectSkipMatchesNoSkip(s);
}

TEST(Render, SkipSpeedsUpASparseScene)
{
    // A small sphere in a big empty box (a second sphere far away makes the bounds large).
    auto g = sphere(10.0f);
    auto far = sphere(4.0f, 1.0f, 3.0f, openvdb::Vec3f(150, 150, 150));
    g->tree().merge(far->tree());
    RenderOptions o = small(96);
    o.camera.eye = openvdb::Vec3d(-150, -150, -150);
    o.camera.lookat = openvdb::Vec3d(150, 150, 150);
    RenderStats sa, sb;
    const RenderImage a = render(*g, nullptr, o, &sa);
    o.skip = false;
    const RenderImage b = render(*g, nullptr, o, &sb);
    EXPECT_LE(maxDiff(a, b), 1e-6);
    EXPECT_LT(5 * sa.rays.samples, sb.rays.samples) << "at least 5x fewer samples with skipping";
    EXPECT_GT(1.0 - sa.rays.lengthMarched / sa.rays.lengthInBounds, 0.8);
}

TEST(Render, NoNaNWithZeroGradientsAndGrazingRays)
{
    // A constant block (zero gradient inside) rendered as dvr and as iso at exactly its value's
    // edge.
    initialize();
    auto g = openvdb::FloatGrid::create(0.0f);
    g->setName("block");
    g->tree().fill(openvdb::CoordBBox(openvdb::Coord(-10), openvdb::Coord(9)), 1.0f, true);
    RenderOptions o = small(40);
    o.aovNormal = o.aovDepth = true;
    o.tf = "grey";
    for (RenderMode mode : {RenderMode::Dvr, RenderMode::Iso, RenderMode::Mip}) {
        o.mode = mode;
        o.iso = 0.5f;
        RenderStats st;
        RenderImage img = render(*g, nullptr, o, &st);
        EXPECT_TRUE(allFinite(img)) << renderModeName(mode);
        EXPECT_EQ(st.nonFinitePixels, 0u);
        EXPECT_GT(coverage(img), 0.01);
        // Grazing: orthographic rays exactly along the block's faces.
        RenderOptions og = o;
        og.camera.projection = Projection::Orthographic;
        og.camera.eye = openvdb::Vec3d(-9.5, -9.5, 100);
        og.camera.lookat = openvdb::Vec3d(-9.5, -9.5, 0);
        og.camera.frameWidth = 4.0;
        img = render(*g, nullptr, og, &st);
        EXPECT_TRUE(allFinite(img));
        EXPECT_EQ(st.nonFinitePixels, 0u);
    }
}

TEST(Render, CoefficientRegionGivesTheFullBuildsImage)
{
    // Modelling only what the mode can see must not change the picture: coefficients built for the
    // region of interest render like coefficients built everywhere.
    std::vector<Scene> scenes;
    scenes.push_back({"sphere iso", sphere(20.0f), small(48)});
    {
        Scene s{"fog dvr", fogBlob(true), small(48)};
        s.opt.camera.lookat = openvdb::Vec3d(0, 0, 0);
        s.opt.camera.eye = openvdb::Vec3d(10, 20, 90);
        scenes.push_back(s);
        s.name = "fog dvr ct-bone";
        s.opt.tf = "ct-bone";
        scenes.push_back(s);
        s.name = "fog iso 0.5";
        s.opt = small(48);
        s.opt.mode = RenderMode::Iso;
        s.opt.iso = 0.5f;
        scenes.push_back(s);
        s.name = "fog iso 0.05 (near the background)";
        s.opt.iso = 0.05f;
        scenes.push_back(s);
    }
    for (Scene& s : scenes) {
        SCOPED_TRACE(s.name);
        // One camera for both (default framing follows the skip mask, which the builds may differ
        // in).
        if (!s.opt.camera.eye) {
            s.opt.camera.eye = openvdb::Vec3d(30, 40, 80);
            s.opt.camera.lookat = openvdb::Vec3d(0, 0, 0);
        }
        RenderOptions a = s.opt, b = s.opt;
        a.coefficientRegion = true;
        b.coefficientRegion = false;
        RenderStats sa, sb;
        const RenderImage ia = render(*s.grid, nullptr, a, &sa);
        const RenderImage ib = render(*s.grid, nullptr, b, &sb);
        // Identical on the fog scenes; on the sphere one pixel of 2304 differs by 1.3e-6 in colour
        // with the same hit depth (measured; the cause is not traced), far below 8-bit
        // quantisation.
        EXPECT_LE(maxDiff(ia, ib), 1e-5);
        EXPECT_GT(coverage(ia), 0.001);
        EXPECT_TRUE(sa.coefficientRegion);
        EXPECT_LE(sa.coefficientLeaves, sb.coefficientLeaves);
    }
}

TEST(Render, StepSizesImageShapesAndEyesOnNodeBoundaries)
{
    // Ray extremes: steps from 0.01 to 4 voxels, 1x1 and 4096x1 images, eyes on leaf and
    // internal-node corners and inside a leaf. Every image is finite, skip equals no-skip, and the
    // sphere covers the same pixels at every step (it is solid: the sign change is never stepped
    // over).
    auto g = sphere(20.0f);
    RenderOptions base = small(24);
    RenderStats st;
    const double cover = coverage(render(*g, nullptr, base, &st));
    ASSERT_GT(cover, 0.1);
    for (double step : {0.01, 0.1, 1.0, 2.0, 4.0}) {
        Scene sc{"step " + std::to_string(step), g, base};
        sc.opt.step = step;
        expectSkipMatchesNoSkip(sc);
        EXPECT_NEAR(coverage(render(*g, nullptr, sc.opt, &st)), cover, 0.02) << "step " << step;
    }
    RenderOptions one = base;
    one.camera.width = one.camera.height = 1;
    RenderImage px = render(*g, nullptr, one, &st);
    ASSERT_EQ(px.rgba.size(), 4u);
    EXPECT_EQ(px.rgba[3], 1.0f) << "the centre ray hits the sphere";
    // A 4096x1 strip: orthographic 60 units wide (perspective would spread a vertical --fov over
    // an 89.99-degree horizontal half-angle); the 40-unit sphere covers 2/3 of it.
    RenderOptions wide = base;
    wide.camera.width = 4096;
    wide.camera.height = 1;
    wide.camera.projection = Projection::Orthographic;
    wide.camera.frameWidth = 60.0;
    px = render(*g, nullptr, wide, &st);
    EXPECT_TRUE(allFinite(px));
    EXPECT_NEAR(coverage(px), 40.0 / 60.0, 0.01);
    wide.skip = false;
    EXPECT_LE(maxDiff(px, render(*g, nullptr, wide, &st)), 1e-6);
    // Eyes (index = world here) on a leaf corner, an internal-node corner (inside the sphere: the
    // ray sees its inside) and inside a leaf, looking along axes and diagonals.
    for (const openvdb::Vec3d eye :
         {openvdb::Vec3d(8, 0, -16), openvdb::Vec3d(0, 0, 0), openvdb::Vec3d(3.3, -2.1, 1.7),
          openvdb::Vec3d(128, 0, 0), openvdb::Vec3d(0, -128, 0)}) {
        Scene sc{"eye", g, base};
        sc.opt.camera.eye = eye;
        sc.opt.camera.lookat =
            eye.length() > 50 ? openvdb::Vec3d(0.0) : eye + openvdb::Vec3d(1, 1, 1);
        sc.opt.camera.fovY = 90;
        expectSkipMatchesNoSkip(sc, false);
    }
}

TEST(Render, GridSelectionSkipsCoefficientGridsAndReusesThem)
{
    auto g = sphere(8.0f);
    auto c = buildCoefficients(*g);
    openvdb::GridPtrVec grids{c, g};
    RenderOptions o = small(24);
    RenderStats st;
    const RenderImage img = renderGrids(grids, o, "mem.vdb", &st);
    EXPECT_EQ(st.gridName, "sphere");
    EXPECT_TRUE(st.coefficientsFromFile);
    EXPECT_FALSE(st.coefficientsBuilt);
    EXPECT_NE(st.summary().find("rays/s"), std::string::npos);
    o.gridName = "nope";
    EXPECT_THROW(renderGrids(grids, o, "mem.vdb"), Error);
}
