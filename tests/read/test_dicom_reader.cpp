// The DICOM reader: pydicom-written series (sorting, rescale, DICOMDIR), pydicom's test files,
// signed samples, multi-frame RT Dose, inconsistent series.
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

// ----------------------------------------------------------------- DICOM series (pydicom-written
// from its CT_small)

namespace {

/// Writes @a n slices of pydicom's CT_small.dcm into @a dir, slice k at z = 5 + 2.5k with pixel
/// values raw + 10k, rescale 2x - 100, in shuffled file order; @a extra is Python run on each
/// dataset `ds` (k known).
bool writeDicomSeries(const std::string& py, const std::string& dir, int n,
                      const std::string& extra = "")
{
    std::ostringstream s;
    s << "import pydicom, os, numpy as np\n"
         "from pydicom.data import get_testdata_file\n"
         "src=pydicom.dcmread(get_testdata_file('CT_small.dcm'))\n"
         "os.makedirs('"
      << dir
      << "', exist_ok=True)\n"
         "uid=pydicom.uid.generate_uid()\n"
         "ks=list(range("
      << n
      << "))\n"
         "for k in ks[1::2]+ks[0::2]:\n"
         "  ds=pydicom.dcmread(get_testdata_file('CT_small.dcm'))\n"
         "  ds.SeriesInstanceUID=uid; ds.SOPInstanceUID=pydicom.uid.generate_uid(); "
         "ds.InstanceNumber=k+1\n"
         "  ds.ImageOrientationPatient=[1,0,0,0,1,0]\n"
         "  ds.ImagePositionPatient=[-10.0,-20.0,5+2.5*k]\n"
         "  ds.RescaleSlope=2; ds.RescaleIntercept=-100\n"
         "  a=src.pixel_array.astype(np.int16)+10*k; ds.PixelData=a.tobytes()\n"
      << extra << "  ds.save_as('" << dir << "/img%02d.dcm' % (7*k % 10))\n";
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
    auto r = testsupport::run(
        py
        + " -c \"import pydicom;from pydicom.data import get_testdata_file as g;"
          "import numpy as "
          "np;a=pydicom.dcmread(g('CT_small.dcm')).pixel_array;print(int(a[3,7]))\"");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const double raw37 = std::stod(r.out); // pixel row 3, column 7 = voxel (7,3)
    ReadOptions o;
    o.world = WorldConvention::File;
    DenseVolume v = readVolume(dir + "/s", o);
    EXPECT_EQ(v.sourceFormat, "dicom");
    ASSERT_EQ(v.dims[0], 128u);
    ASSERT_EQ(v.dims[1], 128u);
    ASSERT_EQ(v.dims[2], 5u);
    for (int k = 0; k < 5; ++k)
        EXPECT_EQ(v.at(7, 3, k), float(2 * (raw37 + 10 * k) - 100)) << "slice " << k;
    EXPECT_NEAR(v.geometry.spacing[2], 2.5, 1e-9);
    expectVec(v.geometry.origin, {-10, -20, 5});
    EXPECT_EQ(v.space, "LPS");
    o.world = WorldConvention::Ras;
    expectVec(readVolume(dir + "/s", o).geometry.origin, {10, 20, 5});

    // missing slice
    ASSERT_TRUE(writeDicomSeries(py, dir + "/gap", 5));
    std::filesystem::remove(dir + "/gap/img01.dcm"); // k = 3
    EXPECT_NE(expectError([&] { readVolume(dir + "/gap", {}); }).find("missing"),
              std::string::npos);
    // gantry tilt: x shifts with z
    ASSERT_TRUE(writeDicomSeries(py, dir + "/tilt", 5,
                                 "  ds.ImagePositionPatient=[-10.0+1.0*k,-20.0,5+2.5*k]\n"));
    EXPECT_NE(expectError([&] { readVolume(dir + "/tilt", {}); }).find("gantry tilt"),
              std::string::npos);
    // one slice of another size (64 x 64 instead of 128 x 128)
    ASSERT_TRUE(writeDicomSeries(
        py, dir + "/mixed", 4,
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
    auto r = testsupport::run(
        py + " -c \"from pydicom.data import get_testdata_file as g;print(g('CT_small.dcm'))\"");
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
    // stack; CT2 misses slices (gaps of 202.5 mm against 67.5 mm); MR700 is a radial localizer
    // (each slice at another orientation); MR2 holds three 3-plane localizer series.
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,pydicom");
    const std::string dir = testsupport::tempDir("dicom_dirtests");
    std::ostringstream s;
    s << "import pydicom, os, glob, numpy as np\n"
         "import pydicom.data\n"
         "d=os.path.join(os.path.dirname(pydicom.data.__file__),'test_files','dicomdirtests')\n"
         "fs=[pydicom.dcmread(f) for f in glob.glob(os.path.join(d,'98892001','CT5N','*'))]\n"
         "n=np.cross(np.array(fs[0].ImageOrientationPatient[:3],float),np.array(fs[0]."
         "ImageOrientationPatient[3:],float))\n"
         "fs.sort(key=lambda x: float(np.dot(n,np.array(x.ImagePositionPatient,float))))\n"
         "a=np.stack([f.pixel_array*float(f.get('RescaleSlope',1))+float(f.get('RescaleIntercept',"
         "0)) for f in fs]).astype('f4')\n"
         "open('"
      << dir
      << "/ct5n.ref','wb').write(a.tobytes())\n"
         "p=[np.array(f.ImagePositionPatient,float) for f in fs]\n"
         "print(d); print(a.shape[2],a.shape[1],a.shape[0]); "
         "print(np.linalg.norm(p[-1]-p[0])/(len(p)-1)); print(*p[0])\n";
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

    EXPECT_NE(expectError([&] { readVolume(root + "/77654033/CT2", o); }).find("slice gap"),
              std::string::npos);
    EXPECT_NE(expectError([&] {
                  readVolume(root + "/98892003/MR700", o);
              }).find("ImageOrientationPatient"),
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
    // (0x0fff is -1), and pydicom's J2K_pixelrep_mismatch.dcm (PixelRepresentation 1, BitsStored
    // 13, the JPEG 2000 stream marked unsigned). Both must read as pydicom reads them.
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,pydicom");
    const std::string dir = testsupport::tempDir("dicom_signed");
    ASSERT_TRUE(writeDicomSeries(
        py, dir + "/s12", 2,
        "  ds.BitsStored=12; ds.HighBit=11; ds.PixelRepresentation=1; ds.RescaleSlope=1; "
        "ds.RescaleIntercept=0\n"
        "  b=(np.arange(128*128).reshape(128,128) % 4096 - 2048).astype(np.int16)\n"
        "  ds.PixelData=(b.astype(np.uint16) & 0x0fff).tobytes()\n"));
    // The reference: the stored 12 bits as two's complement, decoded here (pydicom's native
    // reader leaves such samples unextended).
    std::ostringstream s;
    s << "import pydicom, glob, numpy as np\n"
         "f=sorted(glob.glob('"
      << dir
      << "/s12/*.dcm'))[0]\n"
         "raw=np.frombuffer(pydicom.dcmread(f).PixelData, '<u2').reshape(128,128).astype(np.int32) "
         "& 0x0fff\n"
         "a=np.where(raw & 0x800, raw - 4096, raw); print(int(a.min()), int(a.max()), int(a[0,0]), "
         "int(a[5,3]))\n";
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
    if (files.empty())
        GTEST_SKIP()
            << "python3-pydicom's test_files are not installed: J2K_pixelrep_mismatch.dcm skipped";
    std::filesystem::create_directories(dir + "/j2k");
    std::filesystem::copy_file(files + "/J2K_pixelrep_mismatch.dcm", dir + "/j2k/a.dcm");
    r = testsupport::run(py + " -c \"import pydicom, numpy as np; a=pydicom.dcmread('" + dir
                         + "/j2k/a.dcm').pixel_array.astype('<f4'); open('" + dir
                         + "/j2k.ref','wb').write(a.tobytes())\"");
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
        auto r = testsupport::run(
            py + " -c \"import pydicom, numpy as np; d=pydicom.dcmread('" + path
            + "'); a=(d.pixel_array*float(d.DoseGridScaling)).astype('<f4'); open('" + dir
            + "/ref','wb').write(a.tobytes()); o=d.GridFrameOffsetVector; "
              "print(*d.ImagePositionPatient, "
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
        for (std::size_t i = 0; i < w.size(); ++i)
            ASSERT_FLOAT_EQ(v.values[i], w[i]) << "voxel " << i;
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
    ASSERT_TRUE(
        writeDicomSeries(py, dir + "/spacing", 4, "  if k == 2: ds.PixelSpacing=[0.25, 0.25]\n"));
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
    ASSERT_TRUE(
        writeDicomSeries(py, dir + "/cut", 3, "  if k == 1: ds.PixelData=ds.PixelData[:100]\n"));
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
