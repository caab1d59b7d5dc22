// TIFF stacks: multi-page files, directories and globs in natural order, mismatched slices.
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

// ----------------------------------------------------------------- TIFF stacks

TEST(Tiff, MultiPageDirectoryAndGlobInNaturalOrder)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,OpenImageIO");
    const std::string dir = testsupport::tempDir("tiff");
    std::ostringstream s;
    s << "import OpenImageIO as oiio, numpy as np, os\n"
         "d='"
      << dir
      << "'\n"
         "j,i=np.meshgrid(np.arange(4),np.arange(5),indexing='ij')\n"
         "sl=[(i+10*j+100*k).astype('uint16') for k in range(3)]\n"
         "os.makedirs(d+'/slices')\n"
         "for k,name in enumerate(['s1.tif','s2.tif','s10.tif']):\n"
         "  o=oiio.ImageOutput.create(name); "
         "o.open(d+'/slices/'+name,oiio.ImageSpec(5,4,1,'uint16')); "
         "o.write_image(np.ascontiguousarray(sl[k].reshape(4,5,1))); o.close()\n"
         "o=oiio.ImageOutput.create('m.tif'); specs=[oiio.ImageSpec(5,4,1,'uint16') for k in "
         "range(3)]\n"
         "assert o.open(d+'/m.tif',specs), o.geterror()\n"
         "for k in range(3):\n"
         "  if k: assert o.open(d+'/m.tif',specs[k],'AppendSubimage'), o.geterror()\n"
         "  o.write_image(np.ascontiguousarray(sl[k].reshape(4,5,1)))\n"
         "o.close()\n"
         "o=oiio.ImageOutput.create('odd.tif'); "
         "o.open(d+'/slices/s3.tif',oiio.ImageSpec(6,4,1,'uint16')); "
         "o.write_image(np.zeros((4,6),'uint16')); o.close()\n";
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
    EXPECT_NE(expectError([&] { readVolume(dir + "/slices/s?.tif", o); }).find("s3.tif"),
              std::string::npos);
    // natural order s1, s2, s10 (not s1, s10, s2), with the odd-sized slice removed
    std::filesystem::remove(dir + "/slices/s3.tif");
    expectRamp(readVolume(dir + "/slices", o), 1.0, 20.0);
    expectRamp(readVolume(dir + "/slices/s*.tif", o), 1.0, 20.0);
    EXPECT_NE(expectError([&] { readVolume(dir + "/m.tif", {}); }).find("--spacing"),
              std::string::npos);
}

TEST(Tiff, SlicesOfDifferentSizesAreRefused)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,OpenImageIO");
    const std::string dir = testsupport::tempDir("tiff_bad");
    auto r = testsupport::run(
        py
        + " -c \"import OpenImageIO as oiio, numpy as np\nfor n,w in [('a1',5),('a2',6)]:\n"
          "  o=oiio.ImageOutput.create('x.tif'); o.open('"
        + dir
        + "/'+n+'.tif',oiio.ImageSpec(w,4,1,'uint8')); "
          "o.write_image(np.zeros((4,w),'uint8')); o.close()\"");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    ReadOptions o;
    o.spacing = openvdb::Vec3d(1, 1, 1);
    const std::string msg = expectError([&] { readVolume(dir, o); });
    EXPECT_NE(msg.find("a2.tif"), std::string::npos) << msg;
    EXPECT_NE(msg.find("expected 5 x 4"), std::string::npos) << msg;
    writeFile(dir + "/junk.tif", "not a tiff at all");
    EXPECT_NE(expectError([&] { readVolume(dir + "/junk.tif", o); }).find("junk.tif"),
              std::string::npos);
}
