// Raw inputs convert slab by slab: the streamed grid equals the in-memory conversion of the same data.
#include <splinevdb/write/Convert.h>
#include <splinevdb/write/GridFile.h>
#include <splinevdb/util/Error.h>

#include "TestSupport.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <vector>

using namespace splinevdb;

namespace {

constexpr int NX = 256, NY = 256, NZ = 150; // 64-slice slabs: three of them

float value(int i, int j, int k)
{
    const double r = std::sqrt(double((i - 128) * (i - 128) + (j - 100) * (j - 100) + (k - 70) * (k - 70)));
    return r < 60 ? float(std::round(200.0 - 3.0 * r)) : 0.0f; // a ball, 0 outside
}

void writeBoth(const std::string& raw, const std::string& npy, int nanAtK = -1)
{
    std::vector<float> v(std::size_t(NX) * NY * NZ);
    for (int k = 0; k < NZ; ++k)
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i) v[std::size_t(i) + NX * (std::size_t(j) + NY * std::size_t(k))] = value(i, j, k);
    if (nanAtK >= 0) v[std::size_t(3) + NX * (std::size_t(4) + NY * std::size_t(nanAtK))] = NAN;
    std::ofstream(raw, std::ios::binary).write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * 4));
    std::string dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(NZ) + ", " + std::to_string(NY)
                       + ", " + std::to_string(NX) + "), }";
    while ((10 + dict.size() + 1) % 64) dict += ' ';
    dict += '\n';
    std::ofstream f(npy, std::ios::binary);
    f.write("\x93NUMPY\x01\x00", 8);
    const std::uint16_t len = std::uint16_t(dict.size());
    f.write(reinterpret_cast<const char*>(&len), 2);
    f << dict;
    f.write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * 4));
}

openvdb::FloatGrid::Ptr grid(const std::string& path)
{
    return openvdb::gridPtrCast<openvdb::FloatGrid>(readGrids(path).at(0));
}

} // namespace

TEST(Streaming, RawSlabsEqualTheInMemoryConversion)
{
    const std::string dir = testsupport::tempDir("streaming");
    writeBoth(dir + "/v.raw", dir + "/v.npy");
    for (const std::string variant : {"plain", "values"}) {
        SCOPED_TRACE(variant);
        ConvertOptions raw, npy;
        raw.read.dims = std::array<std::uint64_t, 3>{{NX, NY, NZ}};
        raw.read.type = ScalarType::F32;
        if (variant == "values") {
            for (ConvertOptions* o : {&raw, &npy}) {
                o->values.rescale = std::make_pair(0.5, 1.0);
                o->values.threshold = std::make_pair(20.0, 90.0);
                o->values.normalize = true;
                o->values.window = std::make_pair(0.0, 100.0);
                o->grid.background = -1.0f;
            }
        }
        const ConvertResult a = convertToVdb(dir + "/v.raw", dir + "/raw.vdb", raw);
        const ConvertResult b = convertToVdb(dir + "/v.npy", dir + "/npy.vdb", npy);
        EXPECT_EQ(a.activeVoxels, b.activeVoxels);
        EXPECT_GT(a.activeVoxels, 100000u);
        EXPECT_EQ(a.minValue, b.minValue);
        EXPECT_EQ(a.maxValue, b.maxValue);
        openvdb::FloatGrid::Ptr ga = grid(dir + "/raw.vdb"), gb = grid(dir + "/npy.vdb");
        EXPECT_EQ(ga->background(), gb->background());
        auto acc = gb->getConstAccessor();
        std::size_t checked = 0;
        for (auto it = ga->cbeginValueOn(); it; ++it, ++checked) {
            ASSERT_TRUE(acc.isValueOn(it.getCoord())) << it.getCoord();
            ASSERT_EQ(*it, acc.getValue(it.getCoord())) << it.getCoord();
        }
        EXPECT_EQ(checked, a.activeVoxels);
        if (variant == "values") {
            EXPECT_EQ(readVdbFile(dir + "/raw.vdb").metadata->metaValue<std::string>(filemeta::kValueTransform),
                  readVdbFile(dir + "/npy.vdb").metadata->metaValue<std::string>(filemeta::kValueTransform));
        }
    }
}

TEST(Streaming, NonFiniteInALaterSlabNamesItsVoxel)
{
    const std::string dir = testsupport::tempDir("streaming_nan");
    writeBoth(dir + "/v.raw", dir + "/v.npy", 130);
    ConvertOptions o;
    o.read.dims = std::array<std::uint64_t, 3>{{NX, NY, NZ}};
    o.read.type = ScalarType::F32;
    try {
        convertToVdb(dir + "/v.raw", dir + "/out.vdb", o);
        ADD_FAILURE() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("(3,4,130)"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(testsupport::exists(dir + "/out.vdb"));
    o.grid.nonFinite = NonFinitePolicy::Zero;
    EXPECT_EQ(convertToVdb(dir + "/v.raw", dir + "/out.vdb", o).nonFinite, 1u);
}
