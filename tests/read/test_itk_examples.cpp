// ITK's example images (Debian insighttoolkit5-examples): MetaImage and NRRD with detached data.
#include <splinevdb/read/VolumeReader.h>
#include <splinevdb/pipeline/Convert.h>
#include <splinevdb/io/VdbFile.h>

#include "TestSupport.h"

#include <cmath>
#include <string>

using namespace splinevdb;

namespace {

const std::string kItkData = "/usr/share/doc/insighttoolkit5-examples/examples/Data/";

#define REQUIRE_ITK_DATA()                                                                         \
    if (!testsupport::exists(kItkData + "BrainProtonDensity3Slices.mha"))                          \
    GTEST_SKIP() << kItkData << " is absent (apt package insighttoolkit5-examples): skipped"

} // namespace

TEST(ItkExamples, MetaImageWithDetachedRaw)
{
    REQUIRE_ITK_DATA();
    const DenseVolume v = readVolume(kItkData + "BrainProtonDensity3Slices.mha", ReadOptions());
    EXPECT_EQ(v.sourceFormat, "metaimage");
    EXPECT_EQ(v.sourceType, "u8");
    EXPECT_EQ(v.dims, (std::array<std::size_t, 3>{{181, 217, 3}}));
    for (int a = 0; a < 3; ++a) EXPECT_DOUBLE_EQ(v.geometry.spacing[a], 1.0);
    const std::string dir = testsupport::tempDir("itk_examples");
    const ConvertResult r =
        convertToVdb(kItkData + "BrainProtonDensity3Slices.mha", dir + "/b.vdb", ConvertOptions());
    EXPECT_EQ(r.dims, v.dims);
    EXPECT_GT(r.activeVoxels, 10000u);
}

TEST(ItkExamples, NrrdAndMetaImageOfTheSameSliceAgree)
{
    REQUIRE_ITK_DATA();
    // The same 221 x 257 u8 slice: NRRD with a detached .raw, MetaImage with a detached .raw.
    const DenseVolume n =
        readVolume(kItkData + "BrainProtonDensitySliceBorder20.nhdr", ReadOptions());
    const DenseVolume m =
        readVolume(kItkData + "BrainProtonDensitySliceBorder20.mhd", ReadOptions());
    EXPECT_EQ(n.dims, (std::array<std::size_t, 3>{{221, 257, 1}}));
    EXPECT_EQ(m.dims, n.dims);
    EXPECT_EQ(n.values, m.values);
    for (int a = 0; a < 3; ++a) EXPECT_DOUBLE_EQ(n.geometry.spacing[a], 1.0);
    const std::string dir = testsupport::tempDir("itk_examples_nrrd");
    const ConvertResult c = convertToVdb(kItkData + "BrainProtonDensitySliceBorder20.nhdr",
                                         dir + "/n.vdb", ConvertOptions());
    EXPECT_EQ(c.dims, n.dims);
    EXPECT_EQ(c.sourceFormat, "nrrd");
    // Rotated by +30 degrees: NRRD space directions (0.866025,0.5) (-0.5,0.866025).
    const DenseVolume r = readVolume(
        kItkData + "BrainProtonDensitySliceShifted13x17yDirectionPlus30.nhdr", ReadOptions());
    EXPECT_NEAR(r.geometry.direction(0, 0), std::cos(M_PI / 6), 1e-6);
    EXPECT_NEAR(r.geometry.direction(1, 0), 0.5, 1e-6);
    EXPECT_NEAR(r.geometry.direction(0, 1), -0.5, 1e-6);
    EXPECT_NEAR(r.geometry.spacing[0], 1.0, 1e-6);
    // The compressed MetaImage (.zraw) of the rotated slice: the same directions in the file's
    // (LPS) space, x and y negated in the default RAS world.
    ReadOptions file;
    file.world = WorldConvention::File;
    const DenseVolume z =
        readVolume(kItkData + "BrainProtonDensitySliceBorder20DirectionPlus30.mhd", file);
    EXPECT_EQ(z.dims, n.dims);
    EXPECT_NEAR(z.geometry.direction(0, 0), std::cos(M_PI / 6), 1e-6);
    EXPECT_NEAR(z.geometry.direction(1, 0), 0.5, 1e-6);
    EXPECT_NEAR(z.geometry.direction(0, 1), -0.5, 1e-6);
    const DenseVolume ras =
        readVolume(kItkData + "BrainProtonDensitySliceBorder20DirectionPlus30.mhd", ReadOptions());
    EXPECT_NEAR(ras.geometry.direction(1, 0), -0.5, 1e-6);
    EXPECT_EQ(ras.space, "RAS");
}
