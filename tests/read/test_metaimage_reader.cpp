// The MetaImage reader: local, detached, LIST and compressed data, either byte order.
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

// ----------------------------------------------------------------- MetaImage

TEST(MetaImage, LocalDetachedListCompressedAndMsb)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy");
    const std::string dir = testsupport::tempDir("mha");
    const std::string common =
        "ObjectType = Image\nNDims = 3\nDimSize = 5 4 3\nElementType = MET_SHORT\n"
        "ElementSpacing = 0.5 2 3\nOffset = 1 2 3\nTransformMatrix = 0 1 0 -1 0 0 0 0 1\n";
    writeFile(dir + "/local.mha", common + "ElementDataFile = LOCAL\n", rampI16(false));
    writeFile(dir + "/msb.mha", common + "BinaryDataByteOrderMSB = True\nElementDataFile = LOCAL\n",
              rampI16(true));
    writeFile(dir + "/data.raw", "", rampI16(false));
    writeFile(dir + "/det.mhd", common + "ElementDataFile = data.raw\n");
    std::vector<unsigned char> all = rampI16(false);
    std::string list;
    for (int k = 0; k < NZ; ++k) {
        const std::size_t n = std::size_t(NX * NY * 2);
        writeFile(dir + "/s" + std::to_string(k) + ".raw", "",
                  std::vector<unsigned char>(all.begin() + std::ptrdiff_t(k * n),
                                             all.begin() + std::ptrdiff_t((k + 1) * n)));
        list += "s" + std::to_string(k) + ".raw\n";
    }
    writeFile(dir + "/list.mhd", common + "ElementDataFile = LIST\n" + list);
    auto r = testsupport::run(py + " -c \"import zlib;open('" + dir
                              + "/z.bin','wb').write(zlib.compress(open('" + dir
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
        expectVec(makeTransform(v.geometry)->indexToWorld(openvdb::Vec3d(1, 1, 1)),
                  {1 - 2, 2 + 0.5, 3 + 3});
    }

    // bad inputs
    writeFile(dir + "/lying.mha",
              "NDims = 3\nDimSize = 50 4 3\nElementType = MET_SHORT\nElementDataFile = LOCAL\n",
              rampI16(false));
    writeFile(dir + "/garbage.mha",
              "NDims = 3\nthis line is garbage\nDimSize = 5 4 3\nElementType = "
              "MET_SHORT\nElementDataFile = LOCAL\n",
              rampI16(false));
    writeFile(dir + "/badz.mha", common + "CompressedData = True\nElementDataFile = LOCAL\n",
              rampI16(false));
    writeFile(dir + "/huge.mha", "NDims = 3\nDimSize = 100000 100000 100000\nElementType = "
                                 "MET_FLOAT\nElementDataFile = LOCAL\n");
    writeFile(dir + "/nodata.mhd", common + "ElementDataFile = missing.raw\n");
    for (const std::string f : {"lying.mha", "garbage.mha", "badz.mha", "huge.mha", "nodata.mhd"}) {
        const std::string msg = expectError([&] { readVolume(dir + "/" + f, {}); });
        EXPECT_TRUE(msg.find(f) != std::string::npos
                    || msg.find("missing.raw") != std::string::npos)
            << msg;
    }
}
