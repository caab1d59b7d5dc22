// NRRD, NIfTI and MetaImage readers: files written here (C++, numpy, nibabel) with known values and
// geometry, real files from ../shared/data, world conventions, and bad inputs.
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

namespace {

constexpr int NX = 5, NY = 4, NZ = 3;
int ramp(int i, int j, int k) { return i + 10 * j + 100 * k - 20; }

std::vector<unsigned char> rampI16(bool big)
{
    std::vector<unsigned char> out;
    for (int k = 0; k < NZ; ++k)
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i) {
                const std::uint16_t v = std::uint16_t(std::int16_t(ramp(i, j, k)));
                if (big) out.push_back(std::uint8_t(v >> 8)), out.push_back(std::uint8_t(v & 0xff));
                else out.push_back(std::uint8_t(v & 0xff)), out.push_back(std::uint8_t(v >> 8));
            }
    return out;
}

void writeFile(const std::string& path, const std::string& head, const std::vector<unsigned char>& data = {})
{
    std::ofstream f(path, std::ios::binary);
    f << head;
    f.write(reinterpret_cast<const char*>(data.data()), std::streamsize(data.size()));
}

void expectRamp(const DenseVolume& v, double slope = 1.0, double inter = 0.0)
{
    ASSERT_EQ(v.dims[0], std::size_t(NX));
    ASSERT_EQ(v.dims[1], std::size_t(NY));
    ASSERT_EQ(v.dims[2], std::size_t(NZ));
    for (int k = 0; k < NZ; ++k)
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i)
                ASSERT_NEAR(v.at(i, j, k), ramp(i, j, k) * slope + inter, 1e-4) << i << "," << j << "," << k;
}

void expectVec(const openvdb::Vec3d& a, const openvdb::Vec3d& b, double tol = 1e-9)
{
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(a[c], b[c], tol) << "component " << c << " of " << a << " vs " << b;
}

std::string expectError(const std::function<void()>& f)
{
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    ADD_FAILURE() << "no splinevdb::Error thrown";
    return "";
}

const std::string kNrrdOblique = "space: left-posterior-superior\n"
                                 "space directions: (0,2,0) (-1.5,0,0) (0,0,3)\n"
                                 "space origin: (10,20,30)\n";

} // namespace

// ----------------------------------------------------------------- NRRD

TEST(Nrrd, AttachedRawWithSpaceDirectionsLpsToRas)
{
    const std::string dir = testsupport::tempDir("nrrd_raw");
    const std::string head = "NRRD0004\ntype: short\ndimension: 3\nsizes: 5 4 3\nendian: big\nencoding: raw\n" + kNrrdOblique + "\n";
    writeFile(dir + "/a.nrrd", head, rampI16(true));
    ReadOptions o;
    o.world = WorldConvention::File;
    DenseVolume v = readVolume(dir + "/a.nrrd", o);
    expectRamp(v);
    EXPECT_EQ(v.sourceFormat, "nrrd");
    EXPECT_EQ(v.sourceType, "i16");
    EXPECT_EQ(v.space, "LPS");
    expectVec(v.geometry.spacing, {2, 1.5, 3});
    expectVec(v.geometry.origin, {10, 20, 30});
    // world of voxel (1,1,1) in LPS: origin + (0,2,0) + (-1.5,0,0) + (0,0,3)
    openvdb::math::Transform::Ptr t = makeTransform(v.geometry);
    expectVec(t->indexToWorld(openvdb::Vec3d(1, 1, 1)), {8.5, 22, 33});

    o.world = WorldConvention::Ras; // the default: x and y flip
    v = readVolume(dir + "/a.nrrd", o);
    EXPECT_EQ(v.space, "RAS");
    EXPECT_EQ(v.fileSpace, "LPS");
    expectVec(makeTransform(v.geometry)->indexToWorld(openvdb::Vec3d(1, 1, 1)), {-8.5, -22, 33});
}

TEST(Nrrd, DetachedHeaderGzipAndBzip2)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy");
    const std::string dir = testsupport::tempDir("nrrd_detached");
    writeFile(dir + "/d.raw", "", rampI16(false));
    for (const std::string enc : {"raw", "gzip", "bzip2"}) {
        std::string data = "d.raw";
        if (enc != "raw") {
            data = "d." + enc;
            const std::string mod = enc == "gzip" ? "gzip" : "bz2";
            auto r = testsupport::run(py + " -c \"import " + mod + ";open('" + dir + "/" + data + "','wb').write(" + mod
                                      + ".compress(open('" + dir + "/d.raw','rb').read()))\"");
            ASSERT_EQ(r.exitCode, 0) << r.err;
        }
        writeFile(dir + "/h_" + enc + ".nhdr", "NRRD0004\ntype: int16\ndimension: 3\nsizes: 5 4 3\nendian: little\nencoding: "
                                               + enc + "\nspacings: 0.5 0.25 2\ndata file: " + data + "\n");
        ReadOptions o;
        DenseVolume v = readVolume(dir + "/h_" + enc + ".nhdr", o);
        expectRamp(v);
        expectVec(v.geometry.spacing, {0.5, 0.25, 2});
        EXPECT_EQ(v.space, ""); // no space field: coordinates kept
    }
}

TEST(Nrrd, FourDNeedsAFrame)
{
    const std::string dir = testsupport::tempDir("nrrd_4d");
    std::vector<unsigned char> two = rampI16(false);
    std::vector<unsigned char> data;
    // interleaved 2-vector per voxel (axis 0 is the vector axis): (ramp, 7)
    for (std::size_t n = 0; n < two.size(); n += 2) {
        data.push_back(two[n]), data.push_back(two[n + 1]);
        data.push_back(7), data.push_back(0);
    }
    writeFile(dir + "/v.nrrd", "NRRD0004\ntype: short\ndimension: 4\nsizes: 2 5 4 3\nkinds: vector domain domain domain\n"
                               "endian: little\nencoding: raw\nspace: right-anterior-superior\n"
                               "space directions: none (1,0,0) (0,1,0) (0,0,1)\n\n", data);
    const std::string msg = expectError([&] { readVolume(dir + "/v.nrrd", {}); });
    EXPECT_NE(msg.find("v.nrrd"), std::string::npos) << msg;
    EXPECT_NE(msg.find("--channel"), std::string::npos) << msg;
    ReadOptions o;
    o.select.channel = 0;
    expectRamp(readVolume(dir + "/v.nrrd", o));
    o.select.channel = 1;
    EXPECT_EQ(readVolume(dir + "/v.nrrd", o).at(2, 2, 2), 7.0f);
    o.select.channel = 2;
    EXPECT_NE(expectError([&] { readVolume(dir + "/v.nrrd", o); }).find("out of range"), std::string::npos);
}

TEST(Nrrd, BadInputsNameTheFile)
{
    const std::string dir = testsupport::tempDir("nrrd_bad");
    std::vector<unsigned char> data = rampI16(false);
    data.resize(data.size() / 2);
    writeFile(dir + "/short.nrrd", "NRRD0004\ntype: short\ndimension: 3\nsizes: 5 4 3\nendian: little\nencoding: raw\n\n", data);
    writeFile(dir + "/garbage.nrrd", "NRRD0004\ntype: short\ndimension: 3\nthis is not a field\nsizes: 5 4 3\nencoding: raw\n\n",
              rampI16(false));
    writeFile(dir + "/huge.nrrd", "NRRD0004\ntype: float\ndimension: 3\nsizes: 10000 10000 10000\nencoding: raw\n\n");
    for (const std::string f : {"short.nrrd", "garbage.nrrd", "huge.nrrd"}) {
        const std::string msg = expectError([&] { readVolume(dir + "/" + f, {}); });
        EXPECT_NE(msg.find(f), std::string::npos) << msg;
    }
}

// ----------------------------------------------------------------- NIfTI (nibabel)

TEST(Nifti, NibabelFilesSformScalingEndiannessNifti2AndPairs)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,nibabel");
    const std::string dir = testsupport::tempDir("nifti_nib");
    std::ostringstream s;
    s << "import numpy as np, nibabel as nib\n"
         "i,j,k=np.meshgrid(np.arange(5),np.arange(4),np.arange(3),indexing='ij')\n"
         "a=(i+10*j+100*k-20).astype('>i2')\n"
         "sf=np.array([[0,-2,0,10],[1.5,0,0,20],[0,0,3,30],[0,0,0,1.]])\n"
         "qf=np.diag([7.,7,7,1])\n"
         "for name,cls,dt in [('be.nii',nib.Nifti1Image,'>i2'),('le.nii.gz',nib.Nifti1Image,'<i2'),"
         "('n2.nii',nib.Nifti2Image,'<i2'),('pair.img',nib.Nifti1Pair,'>i2')]:\n"
         "  img=cls(a.astype(dt),sf)\n"
         "  img.set_qform(qf,code=1); img.set_sform(sf,code=2)\n"
         "  img.header.set_slope_inter(0.5,3)\n"
         "  img.header.set_xyzt_units('mm')\n"
         "  nib.save(img,'" << dir << "/'+name)\n"
         "q=nib.Nifti1Image(a.astype('<f4'),None); q.set_qform(np.diag([2.,3,4,1]),code=1); q.set_sform(None,code=0)\n"
         "q.header.set_slope_inter(1,0); nib.save(q,'" << dir << "/qonly.nii')\n"
         "t=nib.Nifti1Image(np.stack([a,a+1000],axis=3).astype('<i2'),sf); t.header.set_slope_inter(1,0); nib.save(t,'" << dir << "/t.nii')\n";
    writeFile(dir + "/make.py", s.str());
    auto r = testsupport::run(py + " " + dir + "/make.py");
    ASSERT_EQ(r.exitCode, 0) << r.err;

    for (const std::string f : {"be.nii", "le.nii.gz", "n2.nii", "pair.img", "pair.hdr"}) {
        SCOPED_TRACE(f);
        ReadOptions o;
        o.world = WorldConvention::File;
        DenseVolume v = readVolume(dir + "/" + f, o);
        expectRamp(v, 0.5, 3.0);
        EXPECT_EQ(v.rescaleSlope, 0.5);
        EXPECT_EQ(v.rescaleIntercept, 3.0);
        EXPECT_EQ(v.sourceFormat, f == "n2.nii" ? "nifti2" : "nifti1");
        EXPECT_EQ(v.space, "RAS");
        EXPECT_EQ(v.units, "mm");
        // sform wins over the (different) qform
        expectVec(makeTransform(v.geometry)->indexToWorld(openvdb::Vec3d(1, 1, 1)), {8, 21.5, 33});
        o.world = WorldConvention::Lps;
        v = readVolume(dir + "/" + f, o);
        expectVec(makeTransform(v.geometry)->indexToWorld(openvdb::Vec3d(1, 1, 1)), {-8, -21.5, 33});
    }
    DenseVolume q = readVolume(dir + "/qonly.nii", {});
    expectRamp(q);
    expectVec(q.geometry.spacing, {2, 3, 4});

    const std::string msg = expectError([&] { readVolume(dir + "/t.nii", {}); });
    EXPECT_NE(msg.find("--frame"), std::string::npos) << msg;
    ReadOptions o;
    o.select.frame = 1;
    expectRamp(readVolume(dir + "/t.nii", o), 1.0, 1000.0);

    // truncated
    std::string bytes = testsupport::readFile(dir + "/be.nii");
    writeFile(dir + "/cut.nii", bytes.substr(0, bytes.size() - 20));
    const std::string cut = expectError([&] { readVolume(dir + "/cut.nii", {}); });
    EXPECT_NE(cut.find("cut.nii"), std::string::npos) << cut;
    writeFile(dir + "/garbage.nii", std::string(400, 'x'));
    EXPECT_NE(expectError([&] { readVolume(dir + "/garbage.nii", {}); }).find("garbage.nii"), std::string::npos);
}

// ----------------------------------------------------------------- MetaImage

TEST(MetaImage, LocalDetachedListCompressedAndMsb)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy");
    const std::string dir = testsupport::tempDir("mha");
    const std::string common = "ObjectType = Image\nNDims = 3\nDimSize = 5 4 3\nElementType = MET_SHORT\n"
                               "ElementSpacing = 0.5 2 3\nOffset = 1 2 3\nTransformMatrix = 0 1 0 -1 0 0 0 0 1\n";
    writeFile(dir + "/local.mha", common + "ElementDataFile = LOCAL\n", rampI16(false));
    writeFile(dir + "/msb.mha", common + "BinaryDataByteOrderMSB = True\nElementDataFile = LOCAL\n", rampI16(true));
    writeFile(dir + "/data.raw", "", rampI16(false));
    writeFile(dir + "/det.mhd", common + "ElementDataFile = data.raw\n");
    std::vector<unsigned char> all = rampI16(false);
    std::string list;
    for (int k = 0; k < NZ; ++k) {
        const std::size_t n = std::size_t(NX * NY * 2);
        writeFile(dir + "/s" + std::to_string(k) + ".raw", "",
                  std::vector<unsigned char>(all.begin() + std::ptrdiff_t(k * n), all.begin() + std::ptrdiff_t((k + 1) * n)));
        list += "s" + std::to_string(k) + ".raw\n";
    }
    writeFile(dir + "/list.mhd", common + "ElementDataFile = LIST\n" + list);
    auto r = testsupport::run(py + " -c \"import zlib;open('" + dir + "/z.bin','wb').write(zlib.compress(open('" + dir
                              + "/data.raw','rb').read()))\"");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    writeFile(dir + "/comp.mha", common + "CompressedData = True\nElementDataFile = LOCAL\n");
    {
        std::ofstream f(dir + "/comp.mha", std::ios::binary | std::ios::app);
        f << testsupport::readFile(dir + "/z.bin");
    }
    for (const std::string f : {"local.mha", "msb.mha", "det.mhd", "list.mhd", "comp.mha"}) {
        SCOPED_TRACE(f);
        ReadOptions o;
        o.world = WorldConvention::File;
        DenseVolume v = readVolume(dir + "/" + f, o);
        expectRamp(v);
        EXPECT_EQ(v.space, "LPS");
        expectVec(v.geometry.spacing, {0.5, 2, 3});
        // axis i points along +y, axis j along -x
        expectVec(makeTransform(v.geometry)->indexToWorld(openvdb::Vec3d(1, 1, 1)), {1 - 2, 2 + 0.5, 3 + 3});
    }

    // bad inputs
    writeFile(dir + "/lying.mha", "NDims = 3\nDimSize = 50 4 3\nElementType = MET_SHORT\nElementDataFile = LOCAL\n", rampI16(false));
    writeFile(dir + "/garbage.mha", "NDims = 3\nthis line is garbage\nDimSize = 5 4 3\nElementType = MET_SHORT\nElementDataFile = LOCAL\n",
              rampI16(false));
    writeFile(dir + "/badz.mha", common + "CompressedData = True\nElementDataFile = LOCAL\n", rampI16(false));
    writeFile(dir + "/huge.mha", "NDims = 3\nDimSize = 100000 100000 100000\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n");
    writeFile(dir + "/nodata.mhd", common + "ElementDataFile = missing.raw\n");
    for (const std::string f : {"lying.mha", "garbage.mha", "badz.mha", "huge.mha", "nodata.mhd"}) {
        const std::string msg = expectError([&] { readVolume(dir + "/" + f, {}); });
        EXPECT_TRUE(msg.find(f) != std::string::npos || msg.find("missing.raw") != std::string::npos) << msg;
    }
}

// ----------------------------------------------------------------- real files, same world-space field

namespace {

/// Trilinear values of both files at the same world points (inside the first volume), in RAS.
void expectSameWorldField(const std::string& a, const std::string& b, double tol, int points = 3000)
{
    initialize();
    DenseVolume va = readVolume(a, {}), vb = readVolume(b, {});
    EXPECT_EQ(va.space, "RAS");
    EXPECT_EQ(vb.space, "RAS");
    openvdb::FloatGrid::Ptr ga = gridFromDense(va), gb = gridFromDense(vb);
    Sampler sa(*ga, nullptr, Filter::Trilinear, Gradient::None), sb(*gb, nullptr, Filter::Trilinear, Gradient::None);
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
        for (int c = 0; c < 3; ++c) inside = inside && ib[c] >= 0 && ib[c] <= double(vb.dims[c]) - 1;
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
    auto r = testsupport::run(py + " -c \"import gzip;open('" + dir + "/h.raw','wb').write(gzip.open('" + data
                              + "/headsq_int16.raw.gz').read())\"");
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

// ----------------------------------------------------------------- .npz

TEST(Npz, StoredAndDeflatedMembersAndTheStentCt)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy");
    const std::string dir = testsupport::tempDir("npz");
    auto r = testsupport::run(py + " -c \"import numpy as np;k,j,i=np.meshgrid(np.arange(3),np.arange(4),np.arange(5),indexing='ij');"
                                   "a=(i+10*j+100*k-20).astype('<i2');np.savez('" + dir + "/s.npz',vol=a,other=a.astype('f4')*2);"
                                   "np.savez_compressed('" + dir + "/c.npz',a);np.savez('" + dir + "/one.npz',only=a)\"");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    ReadOptions o;
    o.array = "vol";
    expectRamp(readVolume(dir + "/s.npz", o));
    o.array = "other";
    expectRamp(readVolume(dir + "/s.npz", o), 2.0);
    o.array = "";
    expectRamp(readVolume(dir + "/c.npz", o));
    expectRamp(readVolume(dir + "/one.npz", o));
    EXPECT_EQ(readVolume(dir + "/one.npz", o).sourceFormat, "npz");
    const std::string several = expectError([&] { readVolume(dir + "/s.npz", {}); });
    EXPECT_NE(several.find("--array"), std::string::npos) << several;
    EXPECT_NE(several.find("other"), std::string::npos) << several;
    o.array = "nope";
    EXPECT_NE(expectError([&] { readVolume(dir + "/s.npz", o); }).find("no array 'nope'"), std::string::npos);
    std::string bytes = testsupport::readFile(dir + "/c.npz");
    writeFile(dir + "/cut.npz", bytes.substr(0, bytes.size() / 2));
    EXPECT_NE(expectError([&] { readVolume(dir + "/cut.npz", {}); }).find("cut.npz"), std::string::npos);
    writeFile(dir + "/garbage.npz", std::string(100, 'g'));
    EXPECT_NE(expectError([&] { readVolume(dir + "/garbage.npz", {}); }).find("garbage.npz"), std::string::npos);

    // Real data: imageio's stent CT (int16 256x128x128), when python3-imageio is installed.
    r = testsupport::run(py + " -c \"import imageio,os;print(os.path.join(os.path.dirname(imageio.__file__),'resources','images','stent.npz'))\"");
    std::string stent = r.out.substr(0, r.out.find('\n'));
    if (r.exitCode != 0 || !testsupport::exists(stent)) GTEST_SKIP() << "imageio's stent.npz is not installed: skipped";
    DenseVolume v = readVolume(stent, {});
    EXPECT_EQ(v.sourceType, "i16");
    EXPECT_EQ(v.dims[0] * v.dims[1] * v.dims[2], std::size_t(256) * 128 * 128);
}

// ----------------------------------------------------------------- TIFF stacks

TEST(Tiff, MultiPageDirectoryAndGlobInNaturalOrder)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,OpenImageIO");
    const std::string dir = testsupport::tempDir("tiff");
    std::ostringstream s;
    s << "import OpenImageIO as oiio, numpy as np, os\n"
         "d='" << dir << "'\n"
         "j,i=np.meshgrid(np.arange(4),np.arange(5),indexing='ij')\n"
         "sl=[(i+10*j+100*k).astype('uint16') for k in range(3)]\n"
         "os.makedirs(d+'/slices')\n"
         "for k,name in enumerate(['s1.tif','s2.tif','s10.tif']):\n"
         "  o=oiio.ImageOutput.create(name); o.open(d+'/slices/'+name,oiio.ImageSpec(5,4,1,'uint16')); o.write_image(np.ascontiguousarray(sl[k].reshape(4,5,1))); o.close()\n"
         "o=oiio.ImageOutput.create('m.tif'); specs=[oiio.ImageSpec(5,4,1,'uint16') for k in range(3)]\n"
         "assert o.open(d+'/m.tif',specs), o.geterror()\n"
         "for k in range(3):\n"
         "  if k: assert o.open(d+'/m.tif',specs[k],'AppendSubimage'), o.geterror()\n"
         "  o.write_image(np.ascontiguousarray(sl[k].reshape(4,5,1)))\n"
         "o.close()\n"
         "o=oiio.ImageOutput.create('odd.tif'); o.open(d+'/slices/s3.tif',oiio.ImageSpec(6,4,1,'uint16')); o.write_image(np.zeros((4,6),'uint16')); o.close()\n";
    writeFile(dir + "/make.py", s.str());
    auto r = testsupport::run(py + " " + dir + "/make.py");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    ReadOptions o;
    o.spacing = openvdb::Vec3d(0.5, 0.5, 2);
    DenseVolume v = readVolume(dir + "/m.tif", o);
    expectRamp(v, 1.0, 20.0);
    EXPECT_EQ(v.sourceFormat, "tiff");
    EXPECT_EQ(v.sourceType, "u16");
    expectVec(v.geometry.spacing, {0.5, 0.5, 2});
    // s?.tif matches s1, s2 and the 6-pixel-wide s3
    EXPECT_NE(expectError([&] { readVolume(dir + "/slices/s?.tif", o); }).find("s3.tif"), std::string::npos);
    // natural order s1, s2, s10 (not s1, s10, s2), with the odd-sized slice removed
    std::filesystem::remove(dir + "/slices/s3.tif");
    expectRamp(readVolume(dir + "/slices", o), 1.0, 20.0);
    expectRamp(readVolume(dir + "/slices/s*.tif", o), 1.0, 20.0);
    EXPECT_NE(expectError([&] { readVolume(dir + "/m.tif", {}); }).find("--spacing"), std::string::npos);
}

TEST(Tiff, SlicesOfDifferentSizesAreRefused)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,OpenImageIO");
    const std::string dir = testsupport::tempDir("tiff_bad");
    auto r = testsupport::run(py + " -c \"import OpenImageIO as oiio, numpy as np\nfor n,w in [('a1',5),('a2',6)]:\n"
                                   "  o=oiio.ImageOutput.create('x.tif'); o.open('" + dir + "/'+n+'.tif',oiio.ImageSpec(w,4,1,'uint8')); "
                                   "o.write_image(np.zeros((4,w),'uint8')); o.close()\"");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    ReadOptions o;
    o.spacing = openvdb::Vec3d(1, 1, 1);
    const std::string msg = expectError([&] { readVolume(dir, o); });
    EXPECT_NE(msg.find("a2.tif"), std::string::npos) << msg;
    EXPECT_NE(msg.find("expected 5 x 4"), std::string::npos) << msg;
    writeFile(dir + "/junk.tif", "not a tiff at all");
    EXPECT_NE(expectError([&] { readVolume(dir + "/junk.tif", o); }).find("junk.tif"), std::string::npos);
}

// ----------------------------------------------------------------- DICOM series (pydicom-written from its CT_small)

namespace {

/// Writes @a n slices of pydicom's CT_small.dcm into @a dir, slice k at z = 5 + 2.5k with pixel values
/// raw + 10k, rescale 2x - 100, in shuffled file order; @a extra is Python run on each dataset `ds` (k known).
bool writeDicomSeries(const std::string& py, const std::string& dir, int n, const std::string& extra = "")
{
    std::ostringstream s;
    s << "import pydicom, os, numpy as np\n"
         "from pydicom.data import get_testdata_file\n"
         "src=pydicom.dcmread(get_testdata_file('CT_small.dcm'))\n"
         "os.makedirs('" << dir << "', exist_ok=True)\n"
         "uid=pydicom.uid.generate_uid()\n"
         "ks=list(range(" << n << "))\n"
         "for k in ks[1::2]+ks[0::2]:\n"
         "  ds=pydicom.dcmread(get_testdata_file('CT_small.dcm'))\n"
         "  ds.SeriesInstanceUID=uid; ds.SOPInstanceUID=pydicom.uid.generate_uid(); ds.InstanceNumber=k+1\n"
         "  ds.ImageOrientationPatient=[1,0,0,0,1,0]\n"
         "  ds.ImagePositionPatient=[-10.0,-20.0,5+2.5*k]\n"
         "  ds.RescaleSlope=2; ds.RescaleIntercept=-100\n"
         "  a=src.pixel_array.astype(np.int16)+10*k; ds.PixelData=a.tobytes()\n"
         << extra <<
         "  ds.save_as('" << dir << "/img%02d.dcm' % (7*k % 10))\n";
    std::ofstream(dir + ".py") << s.str();
    auto r = testsupport::run(py + " " + dir + ".py");
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return r.exitCode == 0;
}

} // namespace

TEST(Dicom, SeriesSortedAlongTheNormalWithRescale)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,pydicom");
    const std::string dir = testsupport::tempDir("dicom");
    ASSERT_TRUE(writeDicomSeries(py, dir + "/s", 5));
    auto r = testsupport::run(py + " -c \"import pydicom;from pydicom.data import get_testdata_file as g;"
                                   "import numpy as np;a=pydicom.dcmread(g('CT_small.dcm')).pixel_array;print(int(a[3,7]))\"");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const double raw37 = std::stod(r.out); // pixel row 3, column 7 = voxel (7,3)
    ReadOptions o;
    o.world = WorldConvention::File;
    DenseVolume v = readVolume(dir + "/s", o);
    EXPECT_EQ(v.sourceFormat, "dicom");
    ASSERT_EQ(v.dims[0], 128u);
    ASSERT_EQ(v.dims[1], 128u);
    ASSERT_EQ(v.dims[2], 5u);
    for (int k = 0; k < 5; ++k) EXPECT_EQ(v.at(7, 3, k), float(2 * (raw37 + 10 * k) - 100)) << "slice " << k;
    EXPECT_NEAR(v.geometry.spacing[2], 2.5, 1e-9);
    expectVec(v.geometry.origin, {-10, -20, 5});
    EXPECT_EQ(v.space, "LPS");
    o.world = WorldConvention::Ras;
    expectVec(readVolume(dir + "/s", o).geometry.origin, {10, 20, 5});

    // missing slice
    ASSERT_TRUE(writeDicomSeries(py, dir + "/gap", 5));
    std::filesystem::remove(dir + "/gap/img01.dcm"); // k = 3
    EXPECT_NE(expectError([&] { readVolume(dir + "/gap", {}); }).find("missing"), std::string::npos);
    // gantry tilt: x shifts with z
    ASSERT_TRUE(writeDicomSeries(py, dir + "/tilt", 5, "  ds.ImagePositionPatient=[-10.0+1.0*k,-20.0,5+2.5*k]\n"));
    EXPECT_NE(expectError([&] { readVolume(dir + "/tilt", {}); }).find("gantry tilt"), std::string::npos);
    // one slice of another size (64 x 64 instead of 128 x 128)
    ASSERT_TRUE(writeDicomSeries(py, dir + "/mixed", 4,
                                 "  if k == 2: ds.Rows=64; ds.Columns=64; ds.PixelData=a[::2, ::2].copy().tobytes()\n"));
    const std::string mixed = expectError([&] { readVolume(dir + "/mixed", {}); });
    EXPECT_NE(mixed.find("is 64 x 64: expected 128"), std::string::npos) << mixed;
    // two series in one directory
    ASSERT_TRUE(writeDicomSeries(py, dir + "/two", 3));
    ASSERT_TRUE(writeDicomSeries(py, dir + "/two2", 2));
    for (const auto& e : std::filesystem::directory_iterator(dir + "/two2"))
        std::filesystem::copy_file(e.path(), dir + "/two/b_" + e.path().filename().string());
    const std::string several = expectError([&] { readVolume(dir + "/two", {}); });
    EXPECT_NE(several.find("--series"), std::string::npos) << several;
    const auto list = listDicomSeries(dir + "/two");
    ASSERT_EQ(list.size(), 2u);
    ReadOptions pick;
    pick.series = list[0].first;
    EXPECT_EQ(readVolume(dir + "/two", pick).dims[2], list[0].second);
}

TEST(Dicom, PydicomCtSmallAsASingleSlice)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "pydicom");
    auto r = testsupport::run(py + " -c \"from pydicom.data import get_testdata_file as g;print(g('CT_small.dcm'))\"");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const std::string dir = testsupport::tempDir("dicom_one");
    std::filesystem::copy_file(r.out.substr(0, r.out.find('\n')), dir + "/ct.dcm");
    DenseVolume v = readVolume(dir, {});
    EXPECT_EQ(v.dims[0], 128u);
    EXPECT_EQ(v.dims[2], 1u);
    double lo = 1e30, hi = -1e30;
    for (float x : v.values) lo = std::min(lo, double(x)), hi = std::max(hi, double(x));
    EXPECT_LT(lo, hi);
}

TEST(Dicom, PydicomDicomdirSeries)
{
    // pydicom's dicomdirtests: real scanner series of 16x16 thumbnails. CT5N is a regular 5-slice
    // stack; CT2 misses slices (gaps of 202.5 mm against 67.5 mm); MR700 is a radial localizer (each
    // slice at another orientation); MR2 holds three 3-plane localizer series.
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,pydicom");
    const std::string dir = testsupport::tempDir("dicom_dirtests");
    std::ostringstream s;
    s << "import pydicom, os, glob, numpy as np\n"
         "import pydicom.data\n"
         "d=os.path.join(os.path.dirname(pydicom.data.__file__),'test_files','dicomdirtests')\n"
         "fs=[pydicom.dcmread(f) for f in glob.glob(os.path.join(d,'98892001','CT5N','*'))]\n"
         "n=np.cross(np.array(fs[0].ImageOrientationPatient[:3],float),np.array(fs[0].ImageOrientationPatient[3:],float))\n"
         "fs.sort(key=lambda x: float(np.dot(n,np.array(x.ImagePositionPatient,float))))\n"
         "a=np.stack([f.pixel_array*float(f.get('RescaleSlope',1))+float(f.get('RescaleIntercept',0)) for f in fs]).astype('f4')\n"
         "open('" << dir << "/ct5n.ref','wb').write(a.tobytes())\n"
         "p=[np.array(f.ImagePositionPatient,float) for f in fs]\n"
         "print(d); print(a.shape[2],a.shape[1],a.shape[0]); print(np.linalg.norm(p[-1]-p[0])/(len(p)-1)); print(*p[0])\n";
    writeFile(dir + "/make.py", s.str());
    auto r = testsupport::run(py + " " + dir + "/make.py");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    std::istringstream out(r.out);
    std::string root;
    std::size_t nx, ny, nz;
    double dz;
    openvdb::Vec3d p0;
    out >> root >> nx >> ny >> nz >> dz >> p0[0] >> p0[1] >> p0[2];
    ReadOptions o;
    o.world = WorldConvention::File;
    DenseVolume v = readVolume(root + "/98892001/CT5N", o);
    ASSERT_EQ(v.dims[0], nx);
    ASSERT_EQ(v.dims[1], ny);
    ASSERT_EQ(v.dims[2], nz);
    EXPECT_NEAR(v.geometry.spacing[2], dz, 1e-6);
    expectVec(v.geometry.origin, {p0[0], p0[1], p0[2]}, 1e-6);
    const std::string ref = testsupport::readFile(dir + "/ct5n.ref");
    ASSERT_EQ(ref.size(), v.values.size() * 4);
    std::vector<float> want(v.values.size());
    std::memcpy(want.data(), ref.data(), ref.size());
    for (std::size_t i = 0; i < want.size(); ++i) ASSERT_EQ(v.values[i], want[i]) << "voxel " << i;

    EXPECT_NE(expectError([&] { readVolume(root + "/77654033/CT2", o); }).find("slice gap"), std::string::npos);
    EXPECT_NE(expectError([&] { readVolume(root + "/98892003/MR700", o); }).find("ImageOrientationPatient"),
              std::string::npos);
    const std::string several = expectError([&] { readVolume(root + "/98892003/MR2", o); });
    EXPECT_NE(several.find("3 DICOM series"), std::string::npos) << several;
    EXPECT_EQ(listDicomSeries(root + "/98892003/MR2").size(), 3u);
}

namespace {

/// pydicom's test_files directory, or "" when python3-pydicom is not installed.
std::string pydicomTestFiles()
{
    const std::string d = "/usr/lib/python3/dist-packages/pydicom/data/test_files";
    return std::filesystem::is_directory(d) ? d : "";
}

} // namespace

TEST(Dicom, SignedPixelsAreSignExtendedFromBitsStored)
{
    // A generated series whose 12-bit two's complement samples are stored without sign extension
    // (0x0fff is -1), and pydicom's J2K_pixelrep_mismatch.dcm (PixelRepresentation 1, BitsStored 13,
    // the JPEG 2000 stream marked unsigned). Both must read as pydicom reads them.
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,pydicom");
    const std::string dir = testsupport::tempDir("dicom_signed");
    ASSERT_TRUE(writeDicomSeries(py, dir + "/s12", 2,
                                 "  ds.BitsStored=12; ds.HighBit=11; ds.PixelRepresentation=1; ds.RescaleSlope=1; ds.RescaleIntercept=0\n"
                                 "  b=(np.arange(128*128).reshape(128,128) % 4096 - 2048).astype(np.int16)\n"
                                 "  ds.PixelData=(b.astype(np.uint16) & 0x0fff).tobytes()\n"));
    // The reference: the stored 12 bits as two's complement, decoded here (pydicom's native
    // reader leaves such samples unextended).
    std::ostringstream s;
    s << "import pydicom, glob, numpy as np\n"
         "f=sorted(glob.glob('" << dir << "/s12/*.dcm'))[0]\n"
         "raw=np.frombuffer(pydicom.dcmread(f).PixelData, '<u2').reshape(128,128).astype(np.int32) & 0x0fff\n"
         "a=np.where(raw & 0x800, raw - 4096, raw); print(int(a.min()), int(a.max()), int(a[0,0]), int(a[5,3]))\n";
    writeFile(dir + "/ref.py", s.str());
    auto r = testsupport::run(py + " " + dir + "/ref.py");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    std::istringstream ref(r.out);
    int lo, hi, a00, a53;
    ref >> lo >> hi >> a00 >> a53;
    ASSERT_LT(lo, 0) << r.out;
    DenseVolume v = readVolume(dir + "/s12", {});
    EXPECT_EQ(v.sourceType, "i16");
    EXPECT_EQ(v.at(0, 0, 0), float(a00));
    EXPECT_EQ(v.at(3, 5, 0), float(a53));
    EXPECT_EQ(*std::min_element(v.values.begin(), v.values.end()), float(lo));
    EXPECT_EQ(*std::max_element(v.values.begin(), v.values.end()), float(hi));

    const std::string files = pydicomTestFiles();
    if (files.empty()) GTEST_SKIP() << "python3-pydicom's test_files are not installed: J2K_pixelrep_mismatch.dcm skipped";
    std::filesystem::create_directories(dir + "/j2k");
    std::filesystem::copy_file(files + "/J2K_pixelrep_mismatch.dcm", dir + "/j2k/a.dcm");
    r = testsupport::run(py + " -c \"import pydicom, numpy as np; a=pydicom.dcmread('" + dir +
                         "/j2k/a.dcm').pixel_array.astype('<f4'); open('" + dir + "/j2k.ref','wb').write(a.tobytes())\"");
    if (r.exitCode != 0) GTEST_SKIP() << "pydicom cannot decode JPEG 2000 here: " << r.err;
    const std::string want = testsupport::readFile(dir + "/j2k.ref");
    DenseVolume j = readVolume(dir + "/j2k", {});
    ASSERT_EQ(want.size(), j.values.size() * 4);
    EXPECT_EQ(std::memcmp(want.data(), j.values.data(), want.size()), 0);
    EXPECT_LT(*std::min_element(j.values.begin(), j.values.end()), 0.0f);
}

TEST(Dicom, MultiFrameRtDoseFileIsAVolume)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,pydicom");
    const std::string files = pydicomTestFiles();
    if (files.empty()) GTEST_SKIP() << "python3-pydicom's test_files are not installed: skipped";
    const std::string dir = testsupport::tempDir("dicom_rtdose");
    for (const std::string f : {"rtdose.dcm", "rtdose_expb.dcm", "rtdose_rle.dcm"}) {
        SCOPED_TRACE(f);
        const std::string path = files + "/" + f;
        auto r = testsupport::run(py + " -c \"import pydicom, numpy as np; d=pydicom.dcmread('" + path +
                                  "'); a=(d.pixel_array*float(d.DoseGridScaling)).astype('<f4'); open('" + dir +
                                  "/ref','wb').write(a.tobytes()); o=d.GridFrameOffsetVector; print(*d.ImagePositionPatient, "
                                  "float(o[1])-float(o[0]), *d.PixelSpacing)\"");
        ASSERT_EQ(r.exitCode, 0) << r.err;
        std::istringstream out(r.out);
        openvdb::Vec3d p;
        double dz, rowSpacing, colSpacing;
        out >> p[0] >> p[1] >> p[2] >> dz >> rowSpacing >> colSpacing;
        ReadOptions o;
        o.world = WorldConvention::File;
        DenseVolume v = readVolume(path, o);
        const std::string want = testsupport::readFile(dir + "/ref");
        ASSERT_EQ(want.size(), v.values.size() * 4);
        std::vector<float> w(v.values.size());
        std::memcpy(w.data(), want.data(), want.size());
        for (std::size_t i = 0; i < w.size(); ++i) ASSERT_FLOAT_EQ(v.values[i], w[i]) << "voxel " << i;
        EXPECT_EQ(v.dims[2], 15u);
        expectVec(v.geometry.origin, {p[0], p[1], p[2]}, 1e-9);
        expectVec(v.geometry.spacing, {colSpacing, rowSpacing, dz}, 1e-9);
        EXPECT_EQ(v.sourceType, "u32");
    }
    // One slice given alone: series are read from their directory.
    const std::string one = expectError([&] { readVolume(files + "/CT_small.dcm", {}); });
    EXPECT_NE(one.find("CT_small.dcm"), std::string::npos) << one;
    EXPECT_NE(one.find("directory"), std::string::npos) << one;
}

TEST(Dicom, InconsistentSeriesNameTheSlices)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,pydicom");
    const std::string dir = testsupport::tempDir("dicom_inconsistent");
    // slice k = 2 (file img04.dcm) with another PixelSpacing
    ASSERT_TRUE(writeDicomSeries(py, dir + "/spacing", 4, "  if k == 2: ds.PixelSpacing=[0.25, 0.25]\n"));
    const std::string spacing = expectError([&] { readVolume(dir + "/spacing", {}); });
    EXPECT_NE(spacing.find("PixelSpacing"), std::string::npos) << spacing;
    EXPECT_NE(spacing.find("img04.dcm"), std::string::npos) << spacing;
    // a duplicate slice: the same file twice under two names
    ASSERT_TRUE(writeDicomSeries(py, dir + "/dup", 4));
    std::filesystem::copy_file(dir + "/dup/img07.dcm", dir + "/dup/img99.dcm"); // k = 1, z = 7.5
    const std::string dup = expectError([&] { readVolume(dir + "/dup", {}); });
    EXPECT_NE(dup.find("duplicate"), std::string::npos) << dup;
    EXPECT_NE(dup.find("img07.dcm"), std::string::npos) << dup;
    EXPECT_NE(dup.find("img99.dcm"), std::string::npos) << dup;
    EXPECT_NE(dup.find("7.5"), std::string::npos) << dup;
    EXPECT_EQ(dup.find("missing"), std::string::npos) << dup;
    // a slice of the series whose pixel data is cut to 100 bytes (k = 1, img07.dcm)
    ASSERT_TRUE(writeDicomSeries(py, dir + "/cut", 3, "  if k == 1: ds.PixelData=ds.PixelData[:100]\n"));
    const std::string cut = expectError([&] { readVolume(dir + "/cut", {}); });
    EXPECT_NE(cut.find("img07.dcm"), std::string::npos) << cut;
    EXPECT_NE(cut.find("100 bytes of pixel data"), std::string::npos) << cut;
    EXPECT_EQ(listDicomSeries(dir + "/cut").at(0).second, 2u);
    // series in subdirectories
    std::filesystem::create_directories(dir + "/top");
    ASSERT_TRUE(writeDicomSeries(py, dir + "/top/series1", 2));
    const std::string top = expectError([&] { readVolume(dir + "/top", {}); });
    EXPECT_NE(top.find("subdirectories"), std::string::npos) << top;
}

TEST(Nifti, NibabelTestDataBigEndianNifti2And4D)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,nibabel");
    const std::string dir = testsupport::tempDir("nifti_nibdata");
    std::ostringstream s;
    s << "import nibabel as nib, numpy as np, os\n"
         "d=os.path.join(os.path.dirname(nib.__file__),'tests','data')\n"
         "for f,fr in [('anatomical.nii',None),('example4d.nii.gz',1),('example_nifti2.nii.gz',1)]:\n"
         "  i=nib.load(os.path.join(d,f)); a=np.asanyarray(i.dataobj).astype('f4')\n"
         "  if fr is not None: a=a[...,fr]\n"
         "  open('" << dir << "/'+f+'.ref','wb').write(a.flatten(order='F').tobytes())\n"
         "  w=i.affine@np.array([1,2,3,1.])\n"
         "  open('" << dir << "/'+f+'.txt','w').write('%s\\n%.12g %.12g %.12g\\n' % (os.path.join(d,f),w[0],w[1],w[2]))\n";
    writeFile(dir + "/make.py", s.str());
    auto r = testsupport::run(py + " " + dir + "/make.py");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    for (const std::string f : {"anatomical.nii", "example4d.nii.gz", "example_nifti2.nii.gz"}) {
        SCOPED_TRACE(f);
        std::istringstream txt(testsupport::readFile(dir + "/" + f + ".txt"));
        std::string path;
        openvdb::Vec3d w;
        txt >> path >> w[0] >> w[1] >> w[2];
        ReadOptions o;
        o.world = WorldConvention::File;
        if (f != "anatomical.nii") {
            EXPECT_NE(expectError([&] { readVolume(path, o); }).find("--frame"), std::string::npos);
            o.select.frame = 1;
        }
        DenseVolume v = readVolume(path, o);
        const std::string ref = testsupport::readFile(dir + "/" + f + ".ref");
        ASSERT_EQ(ref.size(), v.values.size() * 4);
        EXPECT_EQ(std::memcmp(ref.data(), v.values.data(), ref.size()), 0);
        expectVec(makeTransform(v.geometry)->indexToWorld(openvdb::Vec3d(1, 2, 3)), w, 1e-4);
        EXPECT_EQ(v.sourceFormat, f == "example_nifti2.nii.gz" ? "nifti2" : "nifti1");
    }
}
