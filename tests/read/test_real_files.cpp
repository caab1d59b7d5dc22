// Real files of several formats: the same scan in different formats and orientations gives the
// same world-space field; compressed MetaImage and a raw head CT.
#include <splinevdb/grid/GridFromDense.h>
#include <splinevdb/read/MedicalReaders.h>
#include <splinevdb/read/VolumeReader.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/io/VdbFile.h>

#include "TestSupport.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <filesystem>
#include <functional>
#include <random>
#include <sstream>
#include <vector>

using namespace splinevdb;

#include "ReaderTestSupport.h"

using namespace readertest;

// ----------------------------------------------------------------- real files, same world-space
// field

namespace {

/// Trilinear values of both files at the same world points (inside the first volume), in RAS.
void expectSameWorldField(const std::string& a, const std::string& b, double tol, int points = 3000)
{
    initialize();
    DenseVolume va = readVolume(a, {}), vb = readVolume(b, {});
    EXPECT_EQ(va.space, "RAS");
    EXPECT_EQ(vb.space, "RAS");
    openvdb::FloatGrid::Ptr ga = gridFromDense(va), gb = gridFromDense(vb);
    Sampler sa(*ga, nullptr, Filter::Trilinear, Gradient::None),
        sb(*gb, nullptr, Filter::Trilinear, Gradient::None);
    std::mt19937 rng(7);
    int compared = 0;
    double maxDiff = 0.0;
    for (int n = 0; n < points; ++n) {
        openvdb::Vec3d idx(std::uniform_real_distribution<double>(1, double(va.dims[0]) - 2)(rng),
                           std::uniform_real_distribution<double>(1, double(va.dims[1]) - 2)(rng),
                           std::uniform_real_distribution<double>(1, double(va.dims[2]) - 2)(rng));
        const openvdb::Vec3d w = ga->transform().indexToWorld(idx);
        const openvdb::Vec3d ib = gb->transform().worldToIndex(w);
        bool inside = true;
        for (int c = 0; c < 3; ++c)
            inside = inside && ib[c] >= 0 && ib[c] <= double(vb.dims[c]) - 1;
        if (!inside) continue;
        const float x = sa.sampleWorld(w).value, y = sb.sampleWorld(w).value;
        maxDiff = std::max(maxDiff, double(std::abs(x - y)));
        ++compared;
    }
    EXPECT_GT(compared, points / 2);
    EXPECT_LE(maxDiff, tol) << a << " vs " << b;
}

} // namespace

TEST(RealFiles, FlairNrrdAndNiftiGiveTheSameWorldField)
{
    SPLINEVDB_REQUIRE_SHARED_DATA(data);
    expectSameWorldField(data + "/FLAIR.nrrd", data + "/FLAIR.nii.gz", 1e-2);
    DenseVolume v = readVolume(data + "/FLAIR.nrrd", {});
    EXPECT_EQ(v.dims[0], 124u);
    EXPECT_EQ(v.dims[1], 160u);
    EXPECT_EQ(v.dims[2], 140u);
    EXPECT_EQ(v.fileSpace, "LPS");
}

TEST(RealFiles, OrientRasAndLpsGiveTheSameWorldField)
{
    SPLINEVDB_REQUIRE_SHARED_DATA(data);
    expectSameWorldField(data + "/orient_RAS.nii.gz", data + "/orient_LPS.nii.gz", 1e-3);
    DenseVolume v = readVolume(data + "/orient_RAS.nii.gz", {});
    EXPECT_NEAR(v.rescaleSlope, 0.363, 1e-3);
    EXPECT_EQ(v.dims[0], 64u);
    EXPECT_EQ(v.dims[1], 79u);
    EXPECT_EQ(v.dims[2], 67u);
}

TEST(RealFiles, CompressedMetaImage)
{
    SPLINEVDB_REQUIRE_SHARED_DATA(data);
    ReadOptions o;
    o.world = WorldConvention::File;
    DenseVolume v = readVolume(data + "/mr_compressed.mha", o);
    EXPECT_EQ(v.dims[0], 64u);
    EXPECT_EQ(v.dims[1], 64u);
    EXPECT_EQ(v.dims[2], 37u);
    EXPECT_EQ(v.sourceType, "i16");
    expectVec(v.geometry.spacing, {3.4375, 3.4375, 3.8});
    EXPECT_EQ(v.geometry.direction(1, 1), -1.0);
    double lo = 1e30, hi = -1e30;
    for (float x : v.values) lo = std::min(lo, double(x)), hi = std::max(hi, double(x));
    EXPECT_LT(lo, hi);
    EXPECT_GE(lo, -32768.0);
}

TEST(RealFiles, HeadCtRaw)
{
    SPLINEVDB_REQUIRE_SHARED_DATA(data);
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy");
    const std::string dir = testsupport::tempDir("headsq");
    auto r =
        testsupport::run(py + " -c \"import gzip;open('" + dir + "/h.raw','wb').write(gzip.open('"
                         + data + "/headsq_int16.raw.gz').read())\"");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    ReadOptions o;
    o.dims = std::array<std::uint64_t, 3>{{64, 64, 93}};
    o.type = ScalarType::I16;
    o.spacing = openvdb::Vec3d(3.2, 3.2, 1.5);
    DenseVolume v = readVolume(dir + "/h.raw", o);
    double lo = 1e30, hi = -1e30;
    for (float x : v.values) lo = std::min(lo, double(x)), hi = std::max(hi, double(x));
    EXPECT_EQ(lo, 0.0);
    EXPECT_EQ(hi, 3926.0);
}
