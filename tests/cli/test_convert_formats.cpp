// `splinevdb convert` on NRRD, NIfTI and MetaImage inputs: world conventions, value options,
// output read back by vdb_print and pyopenvdb, and failures that leave no output.
#include "TestSupport.h"

#include <array>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <vector>

namespace {

std::string cli() { return "'" + testsupport::cliPath() + "'"; }
std::string q(const std::string& s) { return "'" + s + "'"; }

constexpr int NX = 5, NY = 4, NZ = 3;
int ramp(int i, int j, int k) { return i + 10 * j + 100 * k - 20; }

/// A 5x4x3 MET_SHORT ramp with spacing 0.5,2,3, offset 1,2,3, identity directions (LPS).
void writeRampMha(const std::string& path)
{
    std::ofstream f(path, std::ios::binary);
    f << "ObjectType = Image\nNDims = 3\nDimSize = 5 4 3\nElementType = MET_SHORT\nElementSpacing "
         "= 0.5 2 3\n"
         "Offset = 1 2 3\nElementDataFile = LOCAL\n";
    for (int k = 0; k < NZ; ++k)
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i) {
                const auto v = std::int16_t(ramp(i, j, k));
                f.write(reinterpret_cast<const char*>(&v), 2);
            }
}

/// Values (4th column) printed by `sample` for @a points.
std::vector<double> sampleValues(const std::string& vdb, const std::string& points,
                                 const std::string& extra)
{
    auto r = testsupport::run(
        cli() + " sample -q " + q(vdb) + " --filter trilinear --gradient none " + extra, points);
    EXPECT_EQ(r.exitCode, 0) << r.err;
    std::vector<double> v;
    std::istringstream in(r.out);
    std::string line;
    while (std::getline(in, line)) {
        std::istringstream ls(line);
        double x, y, z, val;
        if (ls >> x >> y >> z >> val) v.push_back(val);
    }
    return v;
}

std::string indexPoints()
{
    std::ostringstream s;
    for (int k = 0; k < NZ; ++k)
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i) s << i << " " << j << " " << k << "\n";
    return s.str();
}

} // namespace

TEST(ConvertFormats, FlairNrrdAndNiftiSampleTheSameInWorldSpace)
{
    SPLINEVDB_REQUIRE_SHARED_DATA(data);
    const std::string dir = testsupport::tempDir("cli_flair");
    for (const std::string f : {"FLAIR.nrrd", "FLAIR.nii.gz"}) {
        auto r = testsupport::run(cli() + " convert -q " + q(data + "/" + f) + " "
                                  + q(dir + "/" + f + ".vdb"));
        ASSERT_EQ(r.exitCode, 0) << r.err;
        r = testsupport::run(cli() + " info " + q(dir + "/" + f + ".vdb"));
        EXPECT_NE(r.out.find("splinevdb_world: RAS"), std::string::npos) << r.out;
    }
    std::mt19937 rng(3);
    std::ostringstream pts;
    for (int n = 0; n < 500; ++n)
        pts << std::uniform_real_distribution<double>(-50, 50)(rng) << " "
            << std::uniform_real_distribution<double>(-70, 50)(rng) << " "
            << std::uniform_real_distribution<double>(-20, 50)(rng) << "\n";
    const auto a = sampleValues(dir + "/FLAIR.nrrd.vdb", pts.str(), "--space world");
    const auto b = sampleValues(dir + "/FLAIR.nii.gz.vdb", pts.str(), "--space world");
    ASSERT_EQ(a.size(), 500u);
    ASSERT_EQ(b.size(), 500u);
    double sum = 0.0;
    for (std::size_t n = 0; n < a.size(); ++n) {
        EXPECT_NEAR(a[n], b[n], 1e-2) << "point " << n;
        sum += a[n];
    }
    EXPECT_GT(sum / 500.0, 10.0); // the points hit the head, not only background
}

TEST(ConvertFormats, WorldConventionFlipsAndIsRecorded)
{
    const std::string dir = testsupport::tempDir("cli_world");
    writeRampMha(dir + "/r.mha");
    auto r = testsupport::run(cli() + " convert -q " + q(dir + "/r.mha") + " " + q(dir + "/lps.vdb")
                              + " --world lps");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    r = testsupport::run(cli() + " convert -q " + q(dir + "/r.mha") + " " + q(dir + "/ras.vdb"));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    r = testsupport::run(cli() + " info " + q(dir + "/lps.vdb"));
    EXPECT_NE(r.out.find("splinevdb_world: LPS"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("splinevdb_source_format: metaimage"), std::string::npos) << r.out;
    r = testsupport::run(cli() + " info " + q(dir + "/ras.vdb"));
    EXPECT_NE(r.out.find("splinevdb_world: RAS"), std::string::npos) << r.out;
    // voxel (2,1,1): LPS (1+1, 2+2, 3+3) = (2, 4, 6); RAS (-2, -4, 6)
    EXPECT_EQ(sampleValues(dir + "/lps.vdb", "2 4 6\n", "--space world"),
              std::vector<double>{double(ramp(2, 1, 1))});
    EXPECT_EQ(sampleValues(dir + "/ras.vdb", "-2 -4 6\n", "--space world"),
              std::vector<double>{double(ramp(2, 1, 1))});
    r = testsupport::run(cli() + " convert -q " + q(dir + "/r.mha") + " " + q(dir + "/x.vdb")
                         + " --world up");
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(r.err.find("ras, lps or file"), std::string::npos) << r.err;
}

TEST(ConvertFormats, ValueOptions)
{
    const std::string dir = testsupport::tempDir("cli_values");
    writeRampMha(dir + "/r.mha");
    const double lo = -20, hi = ramp(4, 3, 2);
    const std::vector<std::pair<std::string, std::function<double(double)>>> cases = {
        {"--rescale 2,1", [](double v) { return 2 * v + 1; }},
        {"--threshold 0,100 --background -5", [](double v) { return v >= 0 && v <= 100 ? v : -5; }},
        {"--threshold 50", [](double v) { return v >= 50 ? v : 0; }},
        {"--normalize", [=](double v) { return (v - lo) / (hi - lo); }},
        {"--normalize --window 0,100",
         [](double v) { return std::min(1.0, std::max(0.0, v / 100)); }},
        {"--normalize --invert", [=](double v) { return 1 - (v - lo) / (hi - lo); }},
        {"--invert", [=](double v) { return lo + hi - v; }},
        {"--half", [](double v) { return v; }},
    };
    for (const auto& c : cases) {
        SCOPED_TRACE(c.first);
        auto r = testsupport::run(cli() + " convert -q " + q(dir + "/r.mha") + " "
                                  + q(dir + "/o.vdb") + " " + c.first);
        ASSERT_EQ(r.exitCode, 0) << r.err;
        const auto v = sampleValues(dir + "/o.vdb", indexPoints(), "");
        ASSERT_EQ(v.size(), std::size_t(NX * NY * NZ));
        std::size_t n = 0;
        for (int k = 0; k < NZ; ++k)
            for (int j = 0; j < NY; ++j)
                for (int i = 0; i < NX; ++i, ++n)
                    EXPECT_NEAR(v[n], c.second(ramp(i, j, k)), 1e-5 * (1 + std::abs(v[n])));
    }
    auto r = testsupport::run(cli() + " convert -q " + q(dir + "/r.mha") + " " + q(dir + "/o.vdb")
                              + " --threshold 10");
    ASSERT_EQ(r.exitCode, 0);
    r = testsupport::run(cli() + " info " + q(dir + "/o.vdb"));
    EXPECT_NE(r.out.find("splinevdb_value_transform: threshold 10,inf"), std::string::npos)
        << r.out;
    for (const std::string bad : {"--window 0,1", "--rescale 0,1", "--threshold 5,1", "--rescale 1",
                                  "--compression lzma"}) {
        r = testsupport::run(cli() + " convert -q " + q(dir + "/r.mha") + " " + q(dir + "/bad.vdb")
                             + " " + bad);
        EXPECT_NE(r.exitCode, 0) << bad;
        EXPECT_FALSE(testsupport::exists(dir + "/bad.vdb")) << bad;
    }
}

TEST(ConvertFormats, ReadBackByVdbPrintAndPyopenvdb)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,nibabel,pyopenvdb");
    const std::string dir = testsupport::tempDir("cli_readback");
    std::ofstream(dir + "/make.py")
        << "import numpy as np, nibabel as nib\n"
           "a=np.zeros((6,5,4),'<f4'); a[2,3,1]=7.5; a[5,0,3]=-2\n"
           "img=nib.Nifti1Image(a,np.array([[2.,0,0,10],[0,3,0,20],[0,0,4,30],[0,0,0,1]]))\n"
           "nib.save(img,'"
               + dir + "/a.nii.gz')\n";
    auto r = testsupport::run(py + " " + dir + "/make.py");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    r = testsupport::run(cli() + " convert -q " + q(dir + "/a.nii.gz") + " " + q(dir + "/a.vdb")
                         + " --name mri");
    ASSERT_EQ(r.exitCode, 0) << r.err;

    r = testsupport::run("vdb_print -l " + q(dir + "/a.vdb"));
    if (r.exitCode == 127) GTEST_SKIP() << "vdb_print is not installed";
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_NE(r.out.find("mri"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("splinevdb_source_format: nifti1"), std::string::npos) << r.out;

    std::ofstream(dir + "/check.py")
        << "import pyopenvdb as vdb\n"
           "g=vdb.read('"
               + dir
               + "/a.vdb','mri')\n"
                 "acc=g.getConstAccessor()\n"
                 "assert abs(acc.getValue((2,3,1))-7.5)<1e-6, acc.getValue((2,3,1))\n"
                 "assert abs(acc.getValue((5,0,3))+2)<1e-6\n"
                 "assert g.activeVoxelCount()==2, g.activeVoxelCount()\n"
                 "w=g.transform.indexToWorld((2,3,1))\n"
                 "assert max(abs(w[0]-14),abs(w[1]-29),abs(w[2]-34))<1e-9, w\n"
                 "m=vdb.readAllGridMetadata('"
               + dir
               + "/a.vdb')\n"
                 "print('ok')\n";
    r = testsupport::run(py + " " + dir + "/check.py");
    EXPECT_EQ(r.exitCode, 0) << r.err;
    EXPECT_NE(r.out.find("ok"), std::string::npos);
}

TEST(ConvertFormats, BadInputsFailCleanly)
{
    const std::string dir = testsupport::tempDir("cli_bad");
    std::ofstream(dir + "/trunc.nrrd") << "NRRD0004\ntype: short\ndimension: 3\nsizes: 50 40 "
                                          "30\nencoding: raw\nendian: little\n\nshort";
    std::ofstream(dir + "/lying.mha")
        << "NDims = 3\nDimSize = 50 40 30\nElementType = MET_SHORT\nElementDataFile = LOCAL\nxx";
    std::ofstream(dir + "/garbage.mha") << "NDims = 3\n@@@ garbage\nElementDataFile = LOCAL\n";
    std::ofstream(dir + "/huge.nrrd")
        << "NRRD0004\ntype: float\ndimension: 3\nsizes: 10000 10000 10000\nencoding: raw\n\n";
    std::ofstream(dir + "/t4.mha")
        << "NDims = 4\nDimSize = 2 2 2 3\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n"
        << std::string(24, 'a');
    std::ofstream(dir + "/bad.nii") << std::string(352, '\0');
    std::ofstream(dir + "/keep.vdb") << "existing";
    for (const std::string f :
         {"trunc.nrrd", "lying.mha", "garbage.mha", "huge.nrrd", "t4.mha", "bad.nii"}) {
        SCOPED_TRACE(f);
        auto r = testsupport::run(cli() + " convert -q " + q(dir + "/" + f) + " "
                                  + q(dir + "/keep.vdb"));
        EXPECT_NE(r.exitCode, 0);
        EXPECT_NE(r.err.find(f), std::string::npos) << r.err;
        EXPECT_EQ(testsupport::readFile(dir + "/keep.vdb"), "existing");
        r = testsupport::run(cli() + " convert -q " + q(dir + "/" + f) + " " + q(dir + "/new.vdb"));
        EXPECT_NE(r.exitCode, 0);
        EXPECT_FALSE(testsupport::exists(dir + "/new.vdb"));
    }
    auto r =
        testsupport::run(cli() + " convert -q " + q(dir + "/t4.mha") + " " + q(dir + "/new.vdb"));
    EXPECT_NE(r.err.find("--frame"), std::string::npos) << r.err;
    r = testsupport::run(cli() + " convert -q " + q(dir + "/t4.mha") + " " + q(dir + "/f.vdb")
                         + " --frame 2");
    EXPECT_EQ(r.exitCode, 0) << r.err;
}

TEST(ConvertFormats, LevelSetOfAnIsosurface)
{
    const std::string dir = testsupport::tempDir("cli_levelset");
    const int n = 40;
    {
        std::ofstream f(dir + "/ball.raw", std::ios::binary);
        for (int k = 0; k < n; ++k)
            for (int j = 0; j < n; ++j)
                for (int i = 0; i < n; ++i) {
                    const float v =
                        100.0f
                        - 10.0f
                              * float(std::sqrt(double((i - 20) * (i - 20) + (j - 20) * (j - 20)
                                                       + (k - 20) * (k - 20))));
                    f.write(reinterpret_cast<const char*>(&v), 4); // 0 at radius 10, larger inside
                }
    }
    auto r = testsupport::run(
        cli() + " convert -q " + q(dir + "/ball.raw") + " " + q(dir + "/ls.vdb")
        + " --dims 40,40,40 --type f32 --spacing 0.5,0.5,0.5 --class levelset --iso 0");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    r = testsupport::run(cli() + " info " + q(dir + "/ls.vdb"));
    EXPECT_NE(r.out.find("level set"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("splinevdb_levelset_iso: 0"), std::string::npos) << r.out;
    // signed distance in world units (0.5 per voxel): centre at world (10,10,10), radius 5
    const auto v =
        sampleValues(dir + "/ls.vdb", "10 10 10\n15 10 10\n10 13 10\n10 10 17\n", "--space world");
    ASSERT_EQ(v.size(), 4u);
    EXPECT_NEAR(v[0], -5.0, 0.1);
    EXPECT_NEAR(v[1], 0.0, 0.1);
    EXPECT_NEAR(v[2], -2.0, 0.1);
    EXPECT_NEAR(v[3], 2.0, 0.1);
    r = testsupport::run(cli() + " convert -q " + q(dir + "/ball.raw") + " " + q(dir + "/no.vdb")
                         + " --dims 40,40,40 --type f32 --class levelset");
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(r.err.find("--iso"), std::string::npos) << r.err;
    r = testsupport::run(cli() + " convert -q " + q(dir + "/ball.raw") + " " + q(dir + "/no.vdb")
                         + " --dims 40,40,40 --type f32 --class levelset --iso 1000");
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(r.err.find("no surface"), std::string::npos) << r.err;
    EXPECT_FALSE(testsupport::exists(dir + "/no.vdb"));
}

TEST(ConvertFormats, NanPolicyAndItsAlias)
{
    const std::string dir = testsupport::tempDir("cli_nan");
    {
        std::ofstream f(dir + "/n.mha", std::ios::binary);
        f << "NDims = 3\nDimSize = 2 2 2\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n";
        const float v[8] = {1, 2, 3, NAN, 5, 6, 7, 8};
        f.write(reinterpret_cast<const char*>(v), sizeof(v));
    }
    auto r = testsupport::run(cli() + " convert -q " + q(dir + "/n.mha") + " " + q(dir + "/o.vdb"));
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(r.err.find("1 non-finite sample"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("(1,1,0)"), std::string::npos) << r.err;
    EXPECT_FALSE(testsupport::exists(dir + "/o.vdb"));
    for (const std::string flag : {"--nan zero", "--non-finite zero"}) {
        r = testsupport::run(cli() + " convert -q " + q(dir + "/n.mha") + " " + q(dir + "/o.vdb")
                             + " " + flag);
        ASSERT_EQ(r.exitCode, 0) << r.err;
        EXPECT_EQ(sampleValues(dir + "/o.vdb", "1 1 0\n0 1 0\n", ""),
                  (std::vector<double>{0.0, 3.0}));
    }
    r = testsupport::run(cli() + " convert -q " + q(dir + "/n.mha") + " " + q(dir + "/o.vdb")
                         + " --nan --background 4");
    EXPECT_NE(r.exitCode, 0);
}

TEST(ConvertFormats, Hdf5DatasetsAndBadHdf5Files)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,h5py");
    const std::string dir = testsupport::tempDir("cli_hdf5");
    std::ofstream(dir + "/make.py")
        << "import numpy as np, h5py\n"
           "k, j, i = np.meshgrid(np.arange(3), np.arange(4), np.arange(5), indexing='ij')\n"
           "a = (i + 10 * j + 100 * k - 20).astype('i2')\n"
           "with h5py.File('"
        << dir
        << "/two.h5', 'w') as f:\n"
           "    f.create_dataset('scan/ct', data=a, chunks=(1, 4, 5), "
           "compression='gzip').attrs['spacing'] = [3.0, 2.0, 0.5]\n"
           "    f.create_dataset('mask', data=(a > 0).astype('u1'))\n"
           "d = open('"
        << dir
        << "/two.h5', 'rb').read()\n"
           "open('"
        << dir << "/cut.h5', 'wb').write(d[:len(d) * 2 // 3])\n";
    auto r = testsupport::run(py + " " + dir + "/make.py");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    std::ofstream(dir + "/keep.vdb") << "existing";
    // Several 3-D datasets and none named: one line naming the file and listing them; nothing
    // written.
    for (const std::string f : {"two.h5", "cut.h5"}) {
        SCOPED_TRACE(f);
        r = testsupport::run(cli() + " convert " + q(dir + "/" + f) + " " + q(dir + "/keep.vdb"));
        EXPECT_NE(r.exitCode, 0);
        EXPECT_EQ(r.err.rfind("splinevdb: " + dir + "/" + f + ": ", 0), 0u) << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err; // no HDF5 error stack
        EXPECT_EQ(testsupport::readFile(dir + "/keep.vdb"), "existing");
    }
    r = testsupport::run(cli() + " convert " + q(dir + "/two.h5") + " " + q(dir + "/keep.vdb"));
    EXPECT_NE(r.err.find("holds 2 3-D datasets (/mask (3, 4, 5) u8, /scan/ct (3, 4, 5) i16): "
                         "expected --dataset NAME"),
              std::string::npos)
        << r.err;
    r = testsupport::run(cli() + " convert -q " + q(dir + "/two.h5") + " " + q(dir + "/ct.vdb")
                         + " --dataset /scan/ct");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    // Index point (i,j,k) is world (0.5 i, 2 j, 3 k): the spacing attribute in (z, y, x) order.
    std::ostringstream world;
    for (int k = 0; k < NZ; ++k)
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i)
                world << 0.5 * i << " " << 2.0 * j << " " << 3.0 * k << "\n";
    const std::vector<double> v = sampleValues(dir + "/ct.vdb", world.str(), "--space world");
    ASSERT_EQ(v.size(), std::size_t(NX * NY * NZ));
    std::size_t n = 0;
    for (int k = 0; k < NZ; ++k)
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i)
                EXPECT_NEAR(v[n++], ramp(i, j, k), 1e-4) << i << "," << j << "," << k;
    r = testsupport::run(cli() + " info " + q(dir + "/ct.vdb"));
    EXPECT_NE(r.out.find("splinevdb_source_format: hdf5"), std::string::npos) << r.out;
}

TEST(ConvertFormats, NanoVdbOutputByExtensionOrFlag)
{
    const std::string dir = testsupport::tempDir("cli_nanovdb");
    writeRampMha(dir + "/r.mha");
    auto r = testsupport::run(cli() + " convert -q " + q(dir + "/r.mha") + " " + q(dir + "/r.nvdb")
                              + " --coefficients");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    if (testsupport::exists("/usr/bin/nanovdb_print")) {
        r = testsupport::run("/usr/bin/nanovdb_print " + q(dir + "/r.nvdb"));
        EXPECT_EQ(r.exitCode, 0) << r.err;
        EXPECT_NE(r.out.find("density"), std::string::npos) << r.out;
        EXPECT_NE(r.out.find("density_bspline_coeff"), std::string::npos) << r.out;
    }
    r = testsupport::run(cli() + " convert -q " + q(dir + "/r.mha") + " " + q(dir + "/r.nano")
                         + " --nanovdb --nanovdb-type fp16");
    EXPECT_EQ(r.exitCode, 0) << r.err;
    EXPECT_TRUE(testsupport::exists(dir + "/r.nano"));
    r = testsupport::run(cli() + " convert -q " + q(dir + "/r.mha") + " " + q(dir + "/bad.nvdb")
                         + " --nanovdb-type fp8");
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(
        r.err.find("--nanovdb-type: unknown NanoVDB precision 'fp8': expected float, fp16 or fpn"),
        std::string::npos)
        << r.err;
    EXPECT_FALSE(testsupport::exists(dir + "/bad.nvdb"));
}

TEST(ConvertFormats, VtiSamplesAtVtksWorldPositions)
{
    // Fixtures written by VTK (tests/data/vti); expected.txt holds what VTK's reader gives: values
    // x fastest and the world positions of the corner points. The converted grid, sampled at those
    // world positions, returns the values there: the rotated Direction and the extent's lower
    // corner reach the VDB transform. plain_raw_f32 and be_raw_f32_h64 take the streamed path.
    const std::string dir = testsupport::tempDir("cli_vti");
    const std::string data = testsupport::testDataDir() + "/vti/";
    struct Record {
        std::string file, array, component;
        std::vector<std::string> corners;
        std::vector<std::string> values;
        std::array<int, 3> dims;
    };
    std::vector<Record> records;
    for (const std::string& line : testsupport::dataLines(data + "expected.txt")) {
        std::istringstream in(line);
        std::string key, w;
        in >> key;
        if (key == "file") {
            Record r;
            in >> r.file >> w >> r.array >> w >> r.component >> w >> r.dims[0] >> r.dims[1]
                >> r.dims[2];
            records.push_back(r);
        } else if (key == "world") {
            records.back().corners.push_back(line.substr(6));
        } else if (key == "values") {
            std::string v;
            while (in >> v) records.back().values.push_back(v);
        }
    }
    std::size_t checked = 0;
    for (const Record& rec : records) {
        if (rec.file != "plain_raw_f32.vti" && rec.file != "be_raw_f32_h64.vti"
            && rec.file != "raw_i32_zlib.vti" && rec.file != "ascii_f32.vti"
            && rec.file != "base64_f32_zlib_h64.vti" && rec.file != "multi.vti")
            continue;
        SCOPED_TRACE(rec.file + " " + rec.array);
        const std::string out = dir + "/" + rec.file + "." + rec.array + ".vdb";
        std::string extra =
            rec.file == "multi.vti"
                ? " --array " + rec.array
                      + (rec.array == "velocity" ? " --channel " + rec.component : "")
                : "";
        auto r =
            testsupport::run(cli() + " convert -q " + q(data + rec.file) + " " + q(out) + extra);
        ASSERT_EQ(r.exitCode, 0) << r.err;
        std::string points;
        std::vector<double> want;
        for (const std::string& c : rec.corners) {
            std::istringstream in(c);
            int i, j, k;
            double x, y, z;
            in >> i >> j >> k >> x >> y >> z;
            std::ostringstream p;
            p.precision(17);
            p << x << " " << y << " " << z << "\n";
            points += p.str();
            want.push_back(std::strtod(
                rec.values[std::size_t(i + rec.dims[0] * (j + rec.dims[1] * k))].c_str(), nullptr));
        }
        auto got = testsupport::run(cli() + " sample -q " + q(out)
                                        + " --filter nearest --gradient none --space world",
                                    points);
        ASSERT_EQ(got.exitCode, 0) << got.err;
        std::istringstream in(got.out);
        std::string line;
        std::size_t n = 0;
        while (std::getline(in, line)) {
            std::istringstream ls(line);
            double x, y, z, v;
            if (!(ls >> x >> y >> z >> v)) continue;
            ASSERT_LT(n, want.size());
            EXPECT_EQ(float(v), float(want[n])) << "corner " << n << ": " << line;
            ++n;
        }
        EXPECT_EQ(n, want.size());
        r = testsupport::run(cli() + " info " + q(out));
        EXPECT_NE(r.out.find("splinevdb_source_format: vti"), std::string::npos) << r.out;
        ++checked;
    }
    EXPECT_EQ(checked, 7u);
    // Several point arrays and none named: the message lists them, no output.
    auto r = testsupport::run(cli() + " convert -q " + q(data + "multi.vti") + " "
                              + q(dir + "/none.vdb"));
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(r.err.find("has 3 point data arrays: density (Float32), temperature (Int16), "
                         "velocity (Float32, 3 components): expected --array NAME"),
              std::string::npos)
        << r.err;
    EXPECT_FALSE(testsupport::exists(dir + "/none.vdb"));
    r = testsupport::run(cli() + " convert -q " + q(data + "binary_i16.vti") + " "
                         + q(dir + "/d.vdb") + " --dataset /x");
    EXPECT_NE(r.err.find("--dataset applies to HDF5 files only"), std::string::npos) << r.err;
}
