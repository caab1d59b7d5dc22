// RenderScene: frames of a prepared scene equal whole renders; the orbit and frame-name helpers.
#include <splinevdb/march/Render.h>
#include <splinevdb/util/Error.h>

#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/LevelSetUtil.h>

#include <gtest/gtest.h>

#include <cmath>

using namespace splinevdb;

namespace {

openvdb::FloatGrid::Ptr sphere()
{
    openvdb::initialize();
    auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(
        1.0f, openvdb::Vec3f(0.1f, -0.2f, 0.05f), 0.1f, 3.0f);
    g->setName("sphere");
    return g;
}

CameraOptions view(const openvdb::Vec3d& eye)
{
    CameraOptions c;
    c.eye = eye;
    c.lookat = openvdb::Vec3d(0.0);
    c.up = openvdb::Vec3d(0, 0, 1);
    c.width = 48;
    c.height = 40;
    return c;
}

} // namespace

TEST(RenderScene, FramesEqualWholeRendersOfTheSameCamera)
{
    const auto ls = sphere();
    auto fog = ls->deepCopy();
    openvdb::tools::sdfToFogVolume(*fog);
    struct Case {
        const openvdb::FloatGrid* grid;
        RenderMode mode;
    };
    for (const Case& c : {Case{ls.get(), RenderMode::Iso}, Case{fog.get(), RenderMode::Dvr},
                          Case{fog.get(), RenderMode::Mip}}) {
        RenderOptions opt;
        opt.mode = c.mode;
        opt.camera = view(openvdb::Vec3d(3.0, -4.0, 1.0));
        RenderStats sceneStats;
        const RenderScene scene(*c.grid, nullptr, opt, &sceneStats);
        EXPECT_TRUE(sceneStats.coefficientsBuilt);
        EXPECT_EQ(sceneStats.rays.rays, 0u) << "the scene traces no ray";
        std::vector<float> previous;
        for (const openvdb::Vec3d& eye :
             {openvdb::Vec3d(3.0, -4.0, 1.0), openvdb::Vec3d(-2.0, 3.5, -2.0),
              openvdb::Vec3d(3.0, -4.0, 1.0)}) {
            RenderOptions whole = opt;
            whole.camera = view(eye);
            RenderStats a, b;
            const RenderImage expected = render(*c.grid, nullptr, whole, &a);
            const RenderImage frame = scene.render(view(eye), &b);
            ASSERT_EQ(frame.rgba.size(), expected.rgba.size());
            EXPECT_TRUE(frame.rgba == expected.rgba) << renderModeName(c.mode) << " from " << eye;
            EXPECT_EQ(b.rays.rays, a.rays.rays);
            EXPECT_EQ(b.coefficientLeaves, a.coefficientLeaves);
            EXPECT_EQ(b.maskLeaves, a.maskLeaves);
            if (!previous.empty())
                EXPECT_FALSE(previous == frame.rgba) << "consecutive views differ";
            previous = frame.rgba;
            double alpha = 0.0;
            for (std::size_t i = 3; i < frame.rgba.size(); i += 4) alpha += frame.rgba[i];
            EXPECT_GT(alpha, 10.0) << "the object is in view";
        }
    }
}

TEST(RenderScene, DefaultCameraFramesTheSceneAsRenderDoes)
{
    const auto ls = sphere();
    RenderOptions opt;
    opt.camera.width = opt.camera.height = 32;
    const RenderScene scene(*ls, nullptr, opt);
    const Camera cam = scene.camera(opt.camera);
    EXPECT_TRUE(scene.frameBox().isInside(openvdb::Vec3d(0.1, -0.2, 0.05)));
    EXPECT_NEAR((cam.lookat() - scene.frameBox().getCenter()).length(), 0.0, 1e-9);
    EXPECT_TRUE(scene.render(opt.camera).rgba == render(*ls, nullptr, opt).rgba);
}

TEST(RenderScene, OrbitEyeTurnsAboutTheUpAxisThroughTheLookAt)
{
    CameraOptions c;
    c.eye = openvdb::Vec3d(3.0, 1.0, 2.0);
    c.lookat = openvdb::Vec3d(1.0, 1.0, 0.5);
    c.up = openvdb::Vec3d(0, 0, 2); // not unit: only its direction counts
    const Camera cam(c, openvdb::BBoxd(openvdb::Vec3d(-1), openvdb::Vec3d(1)));
    const openvdb::Vec3d quarter = orbitEye(cam, c.up, M_PI / 2);
    EXPECT_NEAR((quarter - openvdb::Vec3d(1.0, 3.0, 2.0)).length(), 0.0, 1e-12) << quarter;
    EXPECT_NEAR((orbitEye(cam, c.up, 2 * M_PI) - *c.eye).length(), 0.0, 1e-12);
    EXPECT_NEAR((orbitEye(cam, c.up, 1.234) - *c.lookat).length(), (*c.eye - *c.lookat).length(),
                1e-12);
    EXPECT_NEAR(orbitEye(cam, c.up, 1.234).z(), c.eye->z(), 1e-12)
        << "the height along the axis is kept";
    EXPECT_THROW(orbitEye(cam, openvdb::Vec3d(0.0), 1.0), Error);
}

TEST(RenderScene, FrameNamesNumberBeforeTheExtension)
{
    EXPECT_EQ(frameName("turn.png", 7, 36), "turn_0007.png");
    EXPECT_EQ(frameName("out/a.b/turn.exr", 0, 1), "out/a.b/turn_0000.exr");
    EXPECT_EQ(frameName("out/a.b/turn", 12, 36), "out/a.b/turn_0012");
    EXPECT_EQ(frameName("f.png", 19999, 20000), "f_19999.png");
    EXPECT_EQ(frameName("f.png", 3, 20000), "f_00003.png");
    EXPECT_EQ(frameName(".hidden", 3, 10), ".hidden_0003");
}
