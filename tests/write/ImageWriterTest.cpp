// Image output through OpenImageIO: formats, AOV channels, atomic replacement.
#include "TestSupport.h"

#include <splinevdb/util/Error.h>
#include <splinevdb/write/ImageWriter.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>

using namespace splinevdb;

namespace {
RenderImage gradientImage(bool aovs)
{
    RenderImage img;
    img.resize(8, 4, aovs, aovs);
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 8; ++x) {
            const std::size_t i = img.pixel(x, y);
            img.rgba[4 * i + 0] = x / 7.0f;
            img.rgba[4 * i + 1] = y / 3.0f;
            img.rgba[4 * i + 2] = 0.5f;
            img.rgba[4 * i + 3] = 1.0f;
            if (aovs) {
                img.normal[3 * i + 2] = 1.0f;
                img.depth[i] = x == 0 ? std::numeric_limits<float>::infinity() : float(x);
            }
        }
    return img;
}
} // namespace

TEST(ImageWriter, PngRoundTrip)
{
    const std::string dir = testsupport::tempDir("imgpng");
    writeImage(dir + "/a.png", gradientImage(false));
    const RenderImage back = readImageRGBA(dir + "/a.png");
    ASSERT_EQ(back.width, 8);
    ASSERT_EQ(back.height, 4);
    EXPECT_NEAR(back.rgba[4 * back.pixel(7, 0)], 1.0f, 1.0f / 255);
    EXPECT_NEAR(back.rgba[4 * back.pixel(3, 2) + 1], 2.0f / 3.0f, 1.0f / 255);
}

TEST(ImageWriter, ExrHasAovChannels)
{
    const std::string dir = testsupport::tempDir("imgexr");
    const std::string path = dir + "/a.exr";
    ImageWriteOptions wo;
    wo.alpha = wo.normal = wo.depth = true;
    writeImage(path, gradientImage(true), wo);
    const ImageChannels ch = readImageChannels(path);
    const auto& names = ch.names;
    for (const char* c : {"R", "G", "B", "A", "N.X", "N.Y", "N.Z", "Z"})
        EXPECT_NE(std::find(names.begin(), names.end(), c), names.end()) << c;
    const std::vector<float>& buf = ch.data;
    const int z = int(std::find(names.begin(), names.end(), "Z") - names.begin());
    EXPECT_TRUE(std::isinf(buf[z]));                  // pixel (0,0): no hit
    EXPECT_FLOAT_EQ(buf[names.size() * 3 + z], 3.0f); // pixel (3,0)
}

TEST(ImageWriter, ErrorsNameTheFileAndKeepTheOldOne)
{
    const std::string dir = testsupport::tempDir("imgerr");
    ImageWriteOptions wo;
    wo.normal = true;
    try {
        writeImage(dir + "/a.png", gradientImage(true), wo);
        FAIL() << "AOVs on png must be refused";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("a.png"), std::string::npos);
        EXPECT_NE(std::string(e.what()).find("EXR"), std::string::npos);
    }
    EXPECT_THROW(writeImage(dir + "/a.nosuchformat", gradientImage(false)), Error);
    {
        std::ofstream f(dir + "/keep.png");
        f << "old";
    }
    RenderImage bad;
    EXPECT_THROW(writeImage(dir + "/keep.png", bad), Error);
    EXPECT_EQ(testsupport::readFile(dir + "/keep.png"), "old");
    EXPECT_THROW(writeImage(dir + "/no/such/dir/a.png", gradientImage(false)), Error);
}
