// The NRRD reader (teem): attached and detached headers, gzip and bzip2, space directions, 4-D
// frames, and bad inputs naming the file.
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

// ----------------------------------------------------------------- NRRD

TEST(Nrrd, AttachedRawWithSpaceDirectionsLpsToRas)
{
    const std::string dir = testsupport::tempDir("nrrd_raw");
    const std::string head =
        "NRRD0004\ntype: short\ndimension: 3\nsizes: 5 4 3\nendian: big\nencoding: raw\n"
        + kNrrdOblique + "\n";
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
            auto r = testsupport::run(py + " -c \"import " + mod + ";open('" + dir + "/" + data
                                      + "','wb').write(" + mod + ".compress(open('" + dir
                                      + "/d.raw','rb').read()))\"");
            ASSERT_EQ(r.exitCode, 0) << r.err;
        }
        writeFile(dir + "/h_" + enc + ".nhdr",
                  "NRRD0004\ntype: int16\ndimension: 3\nsizes: 5 4 3\nendian: little\nencoding: "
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
    writeFile(
        dir + "/v.nrrd",
        "NRRD0004\ntype: short\ndimension: 4\nsizes: 2 5 4 3\nkinds: vector domain domain domain\n"
        "endian: little\nencoding: raw\nspace: right-anterior-superior\n"
        "space directions: none (1,0,0) (0,1,0) (0,0,1)\n\n",
        data);
    const std::string msg = expectError([&] { readVolume(dir + "/v.nrrd", {}); });
    EXPECT_NE(msg.find("v.nrrd"), std::string::npos) << msg;
    EXPECT_NE(msg.find("--channel"), std::string::npos) << msg;
    ReadOptions o;
    o.select.channel = 0;
    expectRamp(readVolume(dir + "/v.nrrd", o));
    o.select.channel = 1;
    EXPECT_EQ(readVolume(dir + "/v.nrrd", o).at(2, 2, 2), 7.0f);
    o.select.channel = 2;
    EXPECT_NE(expectError([&] { readVolume(dir + "/v.nrrd", o); }).find("out of range"),
              std::string::npos);
}

TEST(Nrrd, BadInputsNameTheFile)
{
    const std::string dir = testsupport::tempDir("nrrd_bad");
    std::vector<unsigned char> data = rampI16(false);
    data.resize(data.size() / 2);
    writeFile(
        dir + "/short.nrrd",
        "NRRD0004\ntype: short\ndimension: 3\nsizes: 5 4 3\nendian: little\nencoding: raw\n\n",
        data);
    writeFile(
        dir + "/garbage.nrrd",
        "NRRD0004\ntype: short\ndimension: 3\nthis is not a field\nsizes: 5 4 3\nencoding: raw\n\n",
        rampI16(false));
    writeFile(dir + "/huge.nrrd",
              "NRRD0004\ntype: float\ndimension: 3\nsizes: 10000 10000 10000\nencoding: raw\n\n");
    for (const std::string f : {"short.nrrd", "garbage.nrrd", "huge.nrrd"}) {
        const std::string msg = expectError([&] { readVolume(dir + "/" + f, {}); });
        EXPECT_NE(msg.find(f), std::string::npos) << msg;
    }
}
