// Cameras: default framing, rays and bad parameters.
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

TEST(Camera, DefaultFramingContainsTheBox)
{
    for (const openvdb::BBoxd box :
         {openvdb::BBoxd(openvdb::Vec3d(-10, 0, 5), openvdb::Vec3d(30, 8, 9)),
          openvdb::BBoxd(openvdb::Vec3d(-3, 2, 1), openvdb::Vec3d(5, 10, 9))})
        for (Projection p : {Projection::Perspective, Projection::Orthographic})
            for (auto res : {std::pair<int, int>(100, 100), std::pair<int, int>(200, 50),
                             std::pair<int, int>(40, 160)}) {
                CameraOptions o;
                o.projection = p;
                o.width = res.first;
                o.height = res.second;
                const Camera cam(o, box);
                EXPECT_NEAR((cam.lookat() - box.getCenter()).length(), 0.0, 1e-9);
                EXPECT_NEAR(cam.forward().length(), 1.0, 1e-12);
                EXPECT_NEAR(cam.forward().dot(cam.up()), 0.0, 1e-12);
                EXPECT_NEAR(cam.forward().dot(cam.right()), 0.0, 1e-12);
                // Every corner projects inside the image, and the box is not tiny.
                double maxX = 0.0, maxY = 0.0;
                for (int c = 0; c < 8; ++c) {
                    const openvdb::Vec3d q((c & 1) ? box.max()[0] : box.min()[0],
                                           (c & 2) ? box.max()[1] : box.min()[1],
                                           (c & 4) ? box.max()[2] : box.min()[2]);
                    const openvdb::Vec3d v = q - cam.eye();
                    const double z = v.dot(cam.forward());
                    ASSERT_GT(z, 0.0);
                    double x, y;
                    if (p == Projection::Perspective) {
                        const double th = std::tan(cam.fovY() * M_PI / 360.0);
                        x = v.dot(cam.right()) / (z * th * double(o.width) / o.height);
                        y = v.dot(cam.up()) / (z * th);
                    } else {
                        x = v.dot(cam.right()) / (0.5 * cam.frameWidth());
                        y = v.dot(cam.up()) / (0.5 * cam.frameWidth() * o.height / o.width);
                    }
                    EXPECT_LE(std::abs(x), 1.0);
                    EXPECT_LE(std::abs(y), 1.0);
                    maxX = std::max(maxX, std::abs(x));
                    maxY = std::max(maxY, std::abs(y));
                }
                // A cube's bounding sphere fills the view: its corners reach past half of the
                // frame.
                if (box.extents()[0] == box.extents()[2]) {
                    EXPECT_GT(std::max(maxX, maxY), 0.5);
                }
            }
}

TEST(Camera, RaysAndErrors)
{
    const openvdb::BBoxd box(openvdb::Vec3d(-1), openvdb::Vec3d(1));
    CameraOptions o;
    o.width = 11;
    o.height = 11;
    o.eye = openvdb::Vec3d(0, 0, 10);
    const Camera cam(o, box);
    openvdb::Vec3d org, dir;
    cam.pixelRay(5, 5, org, dir); // the centre pixel looks at the lookat
    EXPECT_NEAR((dir - openvdb::Vec3d(0, 0, -1)).length(), 0.0, 1e-12);
    cam.pixelRay(0, 5, org, dir); // left column looks to -x
    EXPECT_LT(dir[0], 0.0);
    cam.pixelRay(5, 0, org, dir); // top row looks up
    EXPECT_GT(dir[1], 0.0);
    o.up = openvdb::Vec3d(0, 0, 1); // parallel to the view: replaced
    const Camera c2(o, box);
    EXPECT_NEAR(c2.up().dot(c2.forward()), 0.0, 1e-12);
    o.lookat = o.eye;
    EXPECT_THROW(Camera(o, box), Error);
    o.lookat.reset();
    o.fovY = 180;
    EXPECT_THROW(Camera(o, box), Error);
    o.fovY = 40;
    o.width = 0;
    EXPECT_THROW(Camera(o, box), Error);
}
