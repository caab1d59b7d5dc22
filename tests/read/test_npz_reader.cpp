// The .npz reader: stored and deflated members, the stent CT.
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

// ----------------------------------------------------------------- .npz

TEST(Npz, StoredAndDeflatedMembersAndTheStentCt)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy");
    const std::string dir = testsupport::tempDir("npz");
    auto r = testsupport::run(
        py
        + " -c \"import numpy as "
          "np;k,j,i=np.meshgrid(np.arange(3),np.arange(4),np.arange(5),indexing='ij');"
          "a=(i+10*j+100*k-20).astype('<i2');np.savez('"
        + dir
        + "/s.npz',vol=a,other=a.astype('f4')*2);"
          "np.savez_compressed('"
        + dir + "/c.npz',a);np.savez('" + dir + "/one.npz',only=a)\"");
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
    EXPECT_NE(expectError([&] { readVolume(dir + "/s.npz", o); }).find("no array 'nope'"),
              std::string::npos);
    std::string bytes = testsupport::readFile(dir + "/c.npz");
    writeFile(dir + "/cut.npz", bytes.substr(0, bytes.size() / 2));
    EXPECT_NE(expectError([&] { readVolume(dir + "/cut.npz", {}); }).find("cut.npz"),
              std::string::npos);
    writeFile(dir + "/garbage.npz", std::string(100, 'g'));
    EXPECT_NE(expectError([&] { readVolume(dir + "/garbage.npz", {}); }).find("garbage.npz"),
              std::string::npos);

    // Real data: imageio's stent CT (int16 256x128x128), when python3-imageio is installed.
    r = testsupport::run(py
                         + " -c \"import "
                           "imageio,os;print(os.path.join(os.path.dirname(imageio.__file__),'"
                           "resources','images','stent.npz'))\"");
    std::string stent = r.out.substr(0, r.out.find('\n'));
    if (r.exitCode != 0 || !testsupport::exists(stent))
        GTEST_SKIP() << "imageio's stent.npz is not installed: skipped";
    DenseVolume v = readVolume(stent, {});
    EXPECT_EQ(v.sourceType, "i16");
    EXPECT_EQ(v.dims[0] * v.dims[1] * v.dims[2], std::size_t(256) * 128 * 128);
}
