// `splinevdb-mpi render` under mpirun against `splinevdb render`: 1 to 4 ranks give the single
// process's image (iso and MIP equal in every 8-bit channel, DVR within 1e-4 in EXR with early ray
// termination off, and within 1 - earlyAlpha with it on), on a rotated anisotropic fog blob whose
// isosurface crosses the brick boundaries, a level set sphere, and a one-block grid (3 of 4 bricks
// empty).
#include "TestSupport.h"

#include <splinevdb/write/ImageWriter.h>

#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetSphere.h>

#include <cmath>
#include <fstream>

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }

std::string mpiTool() { return SPLINEVDB_MPI_TOOL; }

#define REQUIRE_MPI()                                                                              \
    if (mpiTool().empty() || std::string(SPLINEVDB_MPIEXEC).empty())                               \
    GTEST_SKIP() << "MPI was not found at configure time (apt-get install openmpi-bin "            \
                    "libopenmpi-dev): skipped"

void writeGrid(const openvdb::FloatGrid::Ptr& g, const std::string& path)
{
    openvdb::io::File f(path);
    f.write({g}); // with the file_bbox statistics the decomposition reads
    f.close();
}

/// A smooth blob (values 0..1) on a rotated transform with anisotropic voxels.
std::string writeBlob(const std::string& dir)
{
    openvdb::initialize();
    auto g = openvdb::FloatGrid::create(0.0f);
    g->setName("density");
    g->setGridClass(openvdb::GRID_FOG_VOLUME);
    auto acc = g->getAccessor();
    for (int i = 0; i < 44; ++i)
        for (int j = 0; j < 36; ++j)
            for (int k = 0; k < 30; ++k) {
                const double x = (i - 21.5) / 15.0, y = (j - 17.5) / 12.0, z = (k - 14.5) / 10.0;
                const double v = std::exp(-2.0 * (x * x + y * y + z * z))
                                 * (0.75 + 0.25 * std::sin(0.4 * i + 0.3 * j));
                if (v > 0.02) acc.setValue(openvdb::Coord(i, j, k), float(v));
            }
    openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
    m.preScale(openvdb::Vec3d(1.0, 1.5, 0.7));
    m.postRotate(openvdb::math::Z_AXIS, 0.5);
    m.postRotate(openvdb::math::X_AXIS, 0.3);
    m.postTranslate(openvdb::Vec3d(2.0, -1.0, 0.5));
    g->setTransform(openvdb::math::Transform::createLinearTransform(m));
    const std::string path = dir + "/blob.vdb";
    writeGrid(g, path);
    return path;
}

std::string writeSphere(const std::string& dir)
{
    openvdb::initialize();
    auto ls = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(
        20.0f, openvdb::Vec3f(3.0f, -2.0f, 1.0f), 1.0f, 3.0f);
    ls->setName("sphere");
    const std::string path = dir + "/sphere.vdb";
    writeGrid(ls, path);
    return path;
}

/// One 8^3 block of data: with 4 ranks, 3 bricks are empty.
std::string writeOneBlock(const std::string& dir)
{
    openvdb::initialize();
    auto g = openvdb::FloatGrid::create(0.0f);
    g->setName("density");
    auto acc = g->getAccessor();
    for (int i = 8; i < 16; ++i)
        for (int j = 0; j < 8; ++j)
            for (int k = 0; k < 8; ++k)
                acc.setValue(openvdb::Coord(i, j, k), float(1 + ((i + j + k) % 3)) / 3.0f);
    const std::string path = dir + "/block.vdb";
    writeGrid(g, path);
    return path;
}

/// Renders @a in to @a out with `splinevdb render` (ranks 0) or under mpirun with @a ranks.
void render(const std::string& in, const std::string& out, const std::string& flags, int ranks)
{
    const std::string cmd =
        ranks == 0
            ? q(testsupport::cliPath()) + " render " + q(in) + " " + q(out) + " " + flags + " -q"
            : q(SPLINEVDB_MPIEXEC) + " --oversubscribe --allow-run-as-root -np "
                  + std::to_string(ranks) + " " + q(mpiTool()) + " render " + q(in) + " " + q(out)
                  + " " + flags + " -q";
    const testsupport::RunResult r = testsupport::run(cmd);
    ASSERT_EQ(r.exitCode, 0) << cmd << "\n" << r.err;
}

/// Largest channel difference of two images (8-bit PNG as k/255, or EXR floats); also checks their
/// sizes.
double maxDifference(const std::string& a, const std::string& b)
{
    const splinevdb::RenderImage x = splinevdb::readImageRGBA(a), y = splinevdb::readImageRGBA(b);
    EXPECT_EQ(x.width, y.width);
    EXPECT_EQ(x.height, y.height);
    if (x.rgba.size() != y.rgba.size()) return 1e30;
    double m = 0.0;
    for (std::size_t i = 0; i < x.rgba.size(); ++i)
        m = std::max(m, double(std::abs(x.rgba[i] - y.rgba[i])));
    return m;
}

/// Fraction of pixels with some alpha (so that an equality is not one of two empty images).
double coverage(const std::string& path)
{
    const splinevdb::RenderImage x = splinevdb::readImageRGBA(path);
    std::size_t n = 0;
    for (std::size_t i = 3; i < x.rgba.size(); i += 4) n += x.rgba[i] > 0.0f;
    return double(n) / double(std::max<std::size_t>(1, x.rgba.size() / 4));
}

void compareRanks(const std::string& in, const std::string& flags, const std::string& ext,
                  double tolerance, const std::string& dir, double minCoverage = 0.05)
{
    const std::string single = dir + "/single." + ext;
    render(in, single, flags, 0);
    EXPECT_GT(coverage(single), minCoverage) << flags;
    for (int n = 1; n <= 4; ++n) {
        const std::string out = dir + "/mpi" + std::to_string(n) + "." + ext;
        render(in, out, flags, n);
        const double d = maxDifference(single, out);
        EXPECT_LE(d, tolerance) << n << " ranks, " << flags;
    }
}

} // namespace

TEST(MpiRender, IsoEqualOnRotatedAnisotropicBlob)
{
    REQUIRE_MPI();
    const std::string dir = testsupport::tempDir("mpi_iso_blob");
    compareRanks(writeBlob(dir), "--mode iso --iso 0.4 --res 64x56", "png", 0.0, dir);
}

TEST(MpiRender, IsoEqualOnLevelSetSphere)
{
    REQUIRE_MPI();
    const std::string dir = testsupport::tempDir("mpi_iso_sphere");
    compareRanks(writeSphere(dir), "--res 64x64 --light 1,2,3", "png", 0.0, dir);
}

TEST(MpiRender, MipEqualOnRotatedAnisotropicBlob)
{
    REQUIRE_MPI();
    const std::string dir = testsupport::tempDir("mpi_mip_blob");
    compareRanks(writeBlob(dir), "--mode mip --res 64x56", "png", 0.0, dir);
}

TEST(MpiRender, DvrWithin1e4WithoutEarlyTermination)
{
    REQUIRE_MPI();
    const std::string dir = testsupport::tempDir("mpi_dvr_blob");
    // Early ray termination off (--early-alpha above 1): every brick accumulates all its samples,
    // so the composite is the single process's sum up to float rounding.
    compareRanks(writeBlob(dir), "--mode dvr --tf grey --res 64x56 --early-alpha 2", "exr", 1e-4,
                 dir);
}

TEST(MpiRender, DvrWithEarlyTerminationWithinItsBound)
{
    REQUIRE_MPI();
    const std::string dir = testsupport::tempDir("mpi_dvr_early");
    // With early termination a brick behind does not know the opacity in front of it: it adds what
    // the single process left out after its opacity reached earlyAlpha, at most the transmittance
    // left then, 1 - earlyAlpha (colours are at most 1). An opaque transfer function makes rays
    // terminate.
    const std::string tf = dir + "/opaque.csv";
    {
        std::ofstream f(tf);
        f << "0,1,1,1,0\n0.1,1,0.8,0.6,0.9\n1,1,1,1,1\n";
    }
    compareRanks(writeBlob(dir), "--mode dvr --tf " + q(tf) + " --res 64x56 --early-alpha 0.9",
                 "exr", 0.1 + 1e-4, dir);
}

TEST(MpiRender, EmptyBricksTakePart)
{
    REQUIRE_MPI();
    const std::string dir = testsupport::tempDir("mpi_empty_bricks");
    const std::string in = writeOneBlock(dir);
    compareRanks(in, "--mode iso --iso 0.5 --res 32x32 --eye 12,4,60 --lookat 12,4,4", "png", 0.0,
                 dir, 0.01);
    compareRanks(in, "--mode dvr --tf grey --res 32x32 --early-alpha 2", "exr", 1e-4, dir, 0.01);
}

TEST(MpiRender, BadInputFailsOnEveryRankWithoutOutput)
{
    REQUIRE_MPI();
    const std::string dir = testsupport::tempDir("mpi_bad");
    const std::string out = dir + "/out.png";
    const std::string cmd = q(SPLINEVDB_MPIEXEC) + " --oversubscribe --allow-run-as-root -np 2 "
                            + q(mpiTool()) + " render " + q(dir + "/missing.vdb") + " " + q(out)
                            + " -q";
    const testsupport::RunResult r = testsupport::run(cmd);
    EXPECT_NE(r.exitCode, 0);
    EXPECT_TRUE(testsupport::contains(r.err, "missing.vdb")) << r.err;
    EXPECT_FALSE(testsupport::exists(out));
}
