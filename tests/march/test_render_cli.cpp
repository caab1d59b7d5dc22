// `splinevdb render` from the command line: outputs, AOV channels, failures, and the real files of
// ../shared/data.
#include "TestSupport.h"

#include <splinevdb/write/ImageWriter.h>

#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetSphere.h>

#include <algorithm>
#include <cstdio>
#include <fstream>

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }
std::string cli() { return q(testsupport::cliPath()); }

/// A small level set sphere and a fog ball in one file.
std::string writeScene(const std::string& dir)
{
    openvdb::initialize();
    auto ls = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(1.0f, openvdb::Vec3f(0.0f),
                                                                       0.1f, 3.0f);
    ls->setName("sphere");
    const std::string path = dir + "/scene.vdb";
    openvdb::io::File f(path);
    f.write({ls});
    f.close();
    return path;
}

/// Number of lines of @a s (a trailing newline ends the last line).
int lines(const std::string& s)
{
    if (s.empty()) return 0;
    return int(std::count(s.begin(), s.end(), '\n')) + (s.back() == '\n' ? 0 : 1);
}

/// Fraction of pixels with alpha above 0.5.
double coverage(const std::string& png)
{
    const splinevdb::RenderImage img = splinevdb::readImageRGBA(png);
    std::size_t n = 0;
    for (std::size_t i = 3; i < img.rgba.size(); i += 4) n += img.rgba[i] > 0.5f;
    return double(n) / double(std::max<std::size_t>(1, img.rgba.size() / 4));
}

/// Mean of R, G, B over all pixels.
double brightness(const std::string& png)
{
    const splinevdb::RenderImage img = splinevdb::readImageRGBA(png);
    double s = 0.0;
    for (std::size_t i = 0; i < img.rgba.size(); ++i)
        if (i % 4 != 3) s += img.rgba[i];
    return s / double(std::max<std::size_t>(1, img.rgba.size() / 4 * 3));
}

} // namespace

TEST(RenderCli, PngAndExrWithAovs)
{
    const std::string dir = testsupport::tempDir("render_cli_out");
    const std::string vdb = writeScene(dir);
    auto r =
        testsupport::run(cli() + " render " + q(vdb) + " " + q(dir + "/a.png") + " --res 48x40 -q");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    ASSERT_TRUE(testsupport::exists(dir + "/a.png"));
    EXPECT_GT(coverage(dir + "/a.png"), 0.1);

    r = testsupport::run(cli() + " render " + q(vdb) + " " + q(dir + "/a.exr")
                         + " --res 48x40 --camera ortho --aov normal,depth,alpha --stats -q");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_NE(r.err.find("rays/s"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("leaves computed"), std::string::npos) << r.err;
    const splinevdb::ImageChannels ch = splinevdb::readImageChannels(dir + "/a.exr");
    EXPECT_EQ(ch.width, 48);
    EXPECT_EQ(ch.height, 40);
    for (const char* name : {"R", "G", "B", "A", "N.X", "N.Y", "N.Z", "Z"})
        EXPECT_NE(std::find(ch.names.begin(), ch.names.end(), name), ch.names.end()) << name;
    // The centre pixel hits the sphere facing the camera (+Z), at a finite depth.
    const std::size_t nc = ch.names.size();
    const std::size_t centre = (std::size_t(20) * 48 + 24) * nc;
    const auto at = [&](const char* name) {
        return ch.data[centre
                       + std::size_t(std::find(ch.names.begin(), ch.names.end(), name)
                                     - ch.names.begin())];
    };
    EXPECT_GT(at("N.Z"), 0.9f);
    EXPECT_TRUE(std::isfinite(at("Z")));
    EXPECT_GT(at("A"), 0.5f);

    r = testsupport::run(cli() + " render " + q(vdb) + " " + q(dir + "/b.tif")
                         + " --res 16x16 --mode dvr --tf grey -q");
    EXPECT_EQ(r.exitCode, 0) << r.err;
    EXPECT_TRUE(testsupport::exists(dir + "/b.tif"));
}

TEST(RenderCli, BadInputsFailWithOneLineAndNoOutput)
{
    const std::string dir = testsupport::tempDir("render_cli_bad");
    const std::string vdb = writeScene(dir);
    {
        std::ofstream junk(dir + "/junk.vdb");
        junk << "not a vdb file\n";
    }
    const std::string out = dir + "/out.png";
    const std::vector<std::string> cases = {
        q(dir + "/missing.vdb") + " " + q(out),
        q(dir + "/junk.vdb") + " " + q(out),
        q(vdb) + " " + q(dir + "/out.jpg"),
        q(vdb) + " " + q(out) + " --aov normal",
        q(vdb) + " " + q(out) + " --aov colour",
        q(vdb) + " " + q(out) + " --res 0x16",
        q(vdb) + " " + q(out) + " --res 16",
        q(vdb) + " " + q(out) + " --mode surface",
        q(vdb) + " " + q(out) + " --step -1",
        q(vdb) + " " + q(out) + " --camera fisheye",
        q(vdb) + " " + q(out) + " --grid nosuchgrid",
        q(vdb) + " " + q(out) + " --filter sinc",
        q(vdb) + " " + q(out) + " --filter nearest --gradient analytic",
        q(vdb) + " " + q(out) + " --mode dvr --tf " + q(dir + "/missing.csv"),
        q(vdb) + " " + q(out) + " --eye 1,2",
        q(vdb) + " " + q(out) + " --light 0,0,0",
        q(vdb) + " " + q(out) + " --band -1",
    };
    for (const std::string& args : cases) {
        const auto r = testsupport::run(cli() + " render " + args + " -q");
        EXPECT_NE(r.exitCode, 0) << args;
        EXPECT_EQ(lines(r.err), 1) << args << "\n" << r.err;
        EXPECT_FALSE(testsupport::exists(out)) << args;
        EXPECT_FALSE(testsupport::exists(dir + "/out.jpg")) << args;
        std::remove(out.c_str());
    }
}

TEST(RenderCli, OrbitAndCameraPathWriteEveryFrameAsSingleRendersWould)
{
    const std::string dir = testsupport::tempDir("render_cli_frames");
    const std::string vdb = writeScene(dir);
    const std::string common = " --res 40x32 --up 0,0,1 -q";
    // An orbit of 4 frames from an eye off the axis: frame k is the single render from the eye
    // turned by k/4 of a turn.
    auto r = testsupport::run(cli() + " render " + q(vdb) + " " + q(dir + "/turn.png")
                              + " --eye 3,0,0.5 --lookat 0,0,0 --orbit 4" + common);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const char* eyes[] = {"3,0,0.5", "0,3,0.5", "-3,0,0.5", "0,-3,0.5"};
    for (int k = 0; k < 4; ++k) {
        const std::string frame = dir + "/turn_000" + std::to_string(k) + ".png",
                          single = dir + "/single.png";
        ASSERT_TRUE(testsupport::exists(frame)) << frame;
        r = testsupport::run(cli() + " render " + q(vdb) + " " + q(single) + " --eye " + eyes[k]
                             + " --lookat 0,0,0" + common);
        ASSERT_EQ(r.exitCode, 0) << r.err;
        const splinevdb::RenderImage a = splinevdb::readImageRGBA(frame),
                                     b = splinevdb::readImageRGBA(single);
        EXPECT_TRUE(a.rgba == b.rgba) << "frame " << k;
        EXPECT_GT(coverage(frame), 0.05) << "the sphere is in view";
    }
    EXPECT_FALSE(testsupport::exists(dir + "/turn_0004.png"));
    EXPECT_FALSE(testsupport::exists(dir + "/turn.png"));
    // A camera path: one frame per view line, comments and blank lines skipped, commas or spaces.
    {
        std::ofstream f(dir + "/path.txt");
        f << "# eye  lookat  up  fov\n\n3,0,0.5  0,0,0  0,0,1  40\n0 3 0.5 0 0 0 0 0 1 25\n";
    }
    r = testsupport::run(cli() + " render " + q(vdb) + " " + q(dir + "/path.png")
                         + " --camera-path " + q(dir + "/path.txt") + common);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    r = testsupport::run(cli() + " render " + q(vdb) + " " + q(dir + "/single.png")
                         + " --eye 0,3,0.5 --lookat 0,0,0 --fov 25" + common);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_TRUE(splinevdb::readImageRGBA(dir + "/path_0001.png").rgba
                == splinevdb::readImageRGBA(dir + "/single.png").rgba);
    EXPECT_TRUE(splinevdb::readImageRGBA(dir + "/path_0000.png").rgba
                == splinevdb::readImageRGBA(dir + "/turn_0000.png").rgba);
    EXPECT_FALSE(testsupport::exists(dir + "/path_0002.png"));
    // Bad paths and orbits: one line naming the problem, no frame written.
    {
        std::ofstream(dir + "/nine.txt") << "3 0 0.5 0 0 0 0 0 1\n";
        std::ofstream(dir + "/same.txt") << "1 1 1 1 1 1 0 0 1 40\n";
        std::ofstream(dir + "/empty.txt") << "# nothing\n";
    }
    const std::vector<std::pair<std::string, std::string>> bad = {
        {" --camera-path " + q(dir + "/nine.txt"), "line 1: expected 10 numbers"},
        {" --camera-path " + q(dir + "/same.txt"), "coincide"},
        {" --camera-path " + q(dir + "/empty.txt"), "holds no view"},
        {" --camera-path " + q(dir + "/missing.txt"), "cannot open"},
        {" --orbit 3 --camera-path " + q(dir + "/path.txt"), "exclude each other"},
        {" --orbit -2", "--orbit must be"},
        {" --orbit 3 --eye 0,0,4 --lookat 0,0,0", "axis"},
    };
    for (const auto& [args, why] : bad) {
        r = testsupport::run(cli() + " render " + q(vdb) + " " + q(dir + "/bad.png") + args
                             + common);
        EXPECT_NE(r.exitCode, 0) << args;
        EXPECT_EQ(lines(r.err), 1) << args << "\n" << r.err;
        EXPECT_NE(r.err.find(why), std::string::npos) << args << "\n" << r.err;
        EXPECT_FALSE(testsupport::exists(dir + "/bad_0000.png")) << args;
    }
}

TEST(RenderCli, SharedDataRendersWithDefaults)
{
    SPLINEVDB_REQUIRE_SHARED_DATA(data);
    const std::string dir = testsupport::tempDir("render_cli_shared");
    // The CT head: gzip raw int16 64x64x93, spacing 3.2,3.2,1.5, converted first.
    auto r = testsupport::run("gunzip -c " + q(data + "/headsq_int16.raw.gz") + " > "
                              + q(dir + "/head.raw"));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    r = testsupport::run(cli() + " convert " + q(dir + "/head.raw") + " " + q(dir + "/head.vdb")
                         + " --dims 64,64,93 --type i16 --spacing 3.2,3.2,1.5 -q");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    struct Case {
        std::string in, extra;
    };
    const std::vector<Case> cases = {
        {data + "/smoke_houdini_half.vdb", ""},
        {data + "/sphere_levelset.vdb", ""},
        {data + "/sphere_levelset.vdb", " --band 6 --camera ortho"},
        {dir + "/head.vdb", ""},
        {dir + "/head.vdb", " --mode iso --iso 1000"},
    };
    int k = 0;
    for (const Case& c : cases) {
        const std::string out = dir + "/r" + std::to_string(k++) + ".png";
        r = testsupport::run(cli() + " render " + q(c.in) + " " + q(out) + " --res 96x96 --stats -q"
                             + c.extra);
        ASSERT_EQ(r.exitCode, 0) << c.in << c.extra << "\n" << r.err;
        ASSERT_TRUE(testsupport::exists(out)) << c.in;
        EXPECT_EQ(r.err.find("non-finite"), std::string::npos) << r.err;
        // Something visible, not a blank frame.
        EXPECT_GT(brightness(out), 0.005) << c.in << c.extra;
    }
}
