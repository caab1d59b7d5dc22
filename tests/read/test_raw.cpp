// Raw reader, format dispatch (readVolume) and command-line value parsing.
#include <splinevdb/read/RawReader.h>
#include <splinevdb/read/VolumeReader.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/util/Parse.h>

#include "TestSupport.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <vector>

using namespace splinevdb;

namespace {

template <typename T> void appendValue(std::vector<unsigned char>& out, T v, bool big)
{
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if (big)
        for (std::size_t n = 0; n < sizeof(T) / 2; ++n) std::swap(b[n], b[sizeof(T) - 1 - n]);
    out.insert(out.end(), b, b + sizeof(T));
}

void writeBytes(const std::string& path, const std::vector<unsigned char>& bytes)
{
    std::ofstream f(path, std::ios::binary);
    f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

/// v = i + 10 j + 100 k (plus @a bias), x fastest, as type T.
template <typename T>
std::vector<unsigned char> rampBytes(std::size_t nx, std::size_t ny, std::size_t nz, bool big,
                                     double bias = 0.0, bool zFastest = false)
{
    std::vector<unsigned char> out;
    if (!zFastest) {
        for (std::size_t k = 0; k < nz; ++k)
            for (std::size_t j = 0; j < ny; ++j)
                for (std::size_t i = 0; i < nx; ++i)
                    appendValue<T>(out, T(double(i + 10 * j + 100 * k) + bias), big);
    } else {
        for (std::size_t i = 0; i < nx; ++i)
            for (std::size_t j = 0; j < ny; ++j)
                for (std::size_t k = 0; k < nz; ++k)
                    appendValue<T>(out, T(double(i + 10 * j + 100 * k) + bias), big);
    }
    return out;
}

void expectRamp(const DenseVolume& v, std::size_t nx, std::size_t ny, std::size_t nz,
                double bias = 0.0)
{
    ASSERT_EQ(v.dims, (std::array<std::size_t, 3>{{nx, ny, nz}}));
    ASSERT_EQ(v.values.size(), nx * ny * nz);
    for (std::size_t k = 0; k < nz; ++k)
        for (std::size_t j = 0; j < ny; ++j)
            for (std::size_t i = 0; i < nx; ++i)
                ASSERT_EQ(v.at(i, j, k), float(double(i + 10 * j + 100 * k) + bias))
                    << i << "," << j << "," << k;
}

using testsupport::contains;
using testsupport::errorOf;

} // namespace

template <typename T> void checkType(ScalarType type, double bias)
{
    const std::string dir = testsupport::tempDir(std::string("raw_type_") + scalarTypeName(type));
    for (const bool big : {false, true}) {
        const std::string path = dir + (big ? "/be.raw" : "/le.raw");
        writeBytes(path, rampBytes<T>(5, 4, 3, big, bias));
        RawOptions opt;
        opt.dims = {{5, 4, 3}};
        opt.type = type;
        opt.endian = big ? Endian::Big : Endian::Little;
        const DenseVolume v = readRaw(path, opt);
        SCOPED_TRACE(std::string(scalarTypeName(type)) + (big ? " big" : " little"));
        expectRamp(v, 5, 4, 3, bias);
        EXPECT_EQ(v.sourceType, scalarTypeName(type));
        EXPECT_EQ(v.sourceFormat, "raw");
        EXPECT_EQ(v.sourceFile, path);
    }
}

TEST(RawReader, EveryTypeAndByteOrder)
{
    checkType<std::uint8_t>(ScalarType::U8, 0.0);   // values up to 234
    checkType<std::int8_t>(ScalarType::I8, -120.0); // negative values
    checkType<std::uint16_t>(ScalarType::U16, 60000.0);
    checkType<std::int16_t>(ScalarType::I16, -30000.0);
    checkType<std::uint32_t>(ScalarType::U32, 1000000.0);
    checkType<std::int32_t>(ScalarType::I32, -1000000.0);
    checkType<float>(ScalarType::F32, 0.25);
    checkType<double>(ScalarType::F64, -0.5);
}

TEST(RawReader, OffsetTrailingBytesAndZFastestAxes)
{
    const std::string dir = testsupport::tempDir("raw_offset");
    std::vector<unsigned char> bytes(37, 0xAB); // a 37-byte header
    const auto body = rampBytes<std::uint16_t>(6, 5, 4, false);
    bytes.insert(bytes.end(), body.begin(), body.end());
    bytes.push_back(0x7F); // trailing byte: ignored
    writeBytes(dir + "/h.raw", bytes);
    RawOptions opt;
    opt.dims = {{6, 5, 4}};
    opt.type = ScalarType::U16;
    opt.offset = 37;
    expectRamp(readRaw(dir + "/h.raw", opt), 6, 5, 4);

    writeBytes(dir + "/z.raw", rampBytes<float>(6, 5, 4, false, 0.0, /*zFastest=*/true));
    RawOptions z;
    z.dims = {{6, 5, 4}};
    z.type = ScalarType::F32;
    z.axes = Axes::XYZ;
    expectRamp(readRaw(dir + "/z.raw", z), 6, 5, 4);
}

TEST(RawReader, LargeIntegersLosePrecisionAsDocumented)
{
    const std::string dir = testsupport::tempDir("raw_u32");
    std::vector<unsigned char> bytes;
    appendValue<std::uint32_t>(bytes, (1u << 24) + 1u, false);
    appendValue<std::uint32_t>(bytes, 4294967295u, false);
    writeBytes(dir + "/u.raw", bytes);
    RawOptions opt;
    opt.dims = {{2, 1, 1}};
    opt.type = ScalarType::U32;
    const DenseVolume v = readRaw(dir + "/u.raw", opt);
    EXPECT_EQ(v.values[0], 16777216.0f); // 2^24 + 1 rounds to 2^24 in float
    EXPECT_EQ(v.values[1], 4294967296.0f);
}

TEST(RawReader, F64BeyondFloatRangeNamesTheVoxelButNaNPassesThrough)
{
    const std::string dir = testsupport::tempDir("raw_f64");
    std::vector<double> vals(2 * 3 * 2, 1.0);
    vals[1 + 2 * (2 + 3 * 1)] = std::numeric_limits<double>::quiet_NaN(); // voxel (1,2,1)
    std::vector<unsigned char> bytes;
    for (double d : vals) appendValue(bytes, d, false);
    writeBytes(dir + "/nan.raw", bytes);
    RawOptions opt;
    opt.dims = {{2, 3, 2}};
    opt.type = ScalarType::F64;
    const DenseVolume v = readRaw(dir + "/nan.raw", opt);
    EXPECT_TRUE(std::isnan(v.at(1, 2, 1)));

    vals[1 + 2 * (2 + 3 * 1)] = 1.0;
    vals[0 + 2 * (1 + 3 * 1)] = -1e300; // voxel (0,1,1)
    bytes.clear();
    for (double d : vals) appendValue(bytes, d, false);
    writeBytes(dir + "/big.raw", bytes);
    const std::string m = errorOf([&] { readRaw(dir + "/big.raw", opt); });
    EXPECT_TRUE(contains(m, "big.raw")) << m;
    EXPECT_TRUE(contains(m, "(0,1,1)")) << m;
    EXPECT_TRUE(contains(m, "float range")) << m;
}

TEST(RawReader, ChecksDimsAndSizeBeforeAllocating)
{
    const std::string dir = testsupport::tempDir("raw_errors");
    writeBytes(dir + "/small.raw", std::vector<unsigned char>(100, 1));
    RawOptions opt;
    opt.type = ScalarType::U16;

    opt.dims = {{10, 0, 5}};
    EXPECT_TRUE(contains(errorOf([&] { readRaw(dir + "/small.raw", opt); }), "at least 1"));

    opt.dims = {{4294967296ull, 4294967296ull, 2}};
    std::string m = errorOf([&] { readRaw(dir + "/small.raw", opt); });
    EXPECT_TRUE(contains(m, "overflow")) << m;
    EXPECT_TRUE(contains(m, "4294967296 x 4294967296 x 2")) << m;

    opt.dims = {{1ull << 31, 1ull << 31, 2}}; // 2^63 samples fit, 2^64 bytes do not
    m = errorOf([&] { readRaw(dir + "/small.raw", opt); });
    EXPECT_TRUE(contains(m, "overflow")) << m;

    opt.dims = {{10, 5, 2}}; // 100 samples = 200 bytes > 100
    m = errorOf([&] { readRaw(dir + "/small.raw", opt); });
    EXPECT_TRUE(contains(m, "small.raw")) << m;
    EXPECT_TRUE(contains(m, "200 bytes")) << m;
    EXPECT_TRUE(contains(m, "found 100 bytes")) << m;

    opt.dims = {{5, 5, 2}}; // exactly 100 bytes, but with a header it no longer fits
    EXPECT_NO_THROW(readRaw(dir + "/small.raw", opt));
    opt.offset = 1;
    EXPECT_TRUE(contains(errorOf([&] { readRaw(dir + "/small.raw", opt); }), "found 100 bytes"));
    opt.offset = 1000;
    EXPECT_TRUE(contains(errorOf([&] { readRaw(dir + "/small.raw", opt); }), "too small"));

    opt.offset = 0;
    m = errorOf([&] { readRaw(dir + "/missing.raw", opt); });
    EXPECT_TRUE(contains(m, "missing.raw") && contains(m, "no such file")) << m;
    m = errorOf([&] { readRaw(dir, opt); });
    EXPECT_TRUE(contains(m, "directory")) << m;
}

TEST(ReadVolume, DispatchesOnExtensionMagicOrHint)
{
    const std::string dir = testsupport::tempDir("read_volume");
    writeBytes(dir + "/a.raw", rampBytes<std::uint8_t>(3, 2, 2, false));
    writeBytes(dir + "/a.weird", rampBytes<std::uint8_t>(3, 2, 2, false));
    ReadOptions opt;
    opt.dims = std::array<std::uint64_t, 3>{{3, 2, 2}};
    opt.type = ScalarType::U8;
    opt.spacing = openvdb::Vec3d(0.5, 1.0, 2.0);
    opt.origin = openvdb::Vec3d(-1.0, 0.0, 1.0);
    DenseVolume v = readVolume(dir + "/a.raw", opt);
    expectRamp(v, 3, 2, 2);
    EXPECT_TRUE(v.geometry.spacing.eq(openvdb::Vec3d(0.5, 1.0, 2.0)));
    EXPECT_TRUE(v.geometry.origin.eq(openvdb::Vec3d(-1.0, 0.0, 1.0)));
    EXPECT_NO_THROW(readVolume(dir + "/a.weird", opt)); // raw options given: raw

    EXPECT_EQ(volumeFormat(dir + "/x.NPY", ""), "npy");
    EXPECT_EQ(volumeFormat(dir + "/x.bin", ""), "raw");
    EXPECT_EQ(volumeFormat(dir + "/a.weird", "npy"), "npy");
    EXPECT_TRUE(contains(errorOf([&] { volumeFormat(dir + "/a.weird", ""); }), "cannot tell"));
    EXPECT_TRUE(
        contains(errorOf([&] { volumeFormat(dir + "/a.raw", "dicomx"); }), "unknown input format"));
    EXPECT_EQ(volumeFormat(dir + "/a.npz", ""), "npz");

    ReadOptions missing;
    missing.dims = opt.dims;
    std::string m = errorOf([&] { readVolume(dir + "/a.raw", missing); });
    EXPECT_TRUE(contains(m, "element type") && !contains(m, "--dims")) << m;
    missing = ReadOptions();
    m = errorOf([&] { readVolume(dir + "/a.raw", missing); });
    EXPECT_TRUE(contains(m, "--dims") && contains(m, "--type")) << m;

    ReadOptions badSpacing = opt;
    badSpacing.spacing = openvdb::Vec3d(1.0, -1.0, 1.0);
    m = errorOf([&] { readVolume(dir + "/a.raw", badSpacing); });
    EXPECT_TRUE(contains(m, "a.raw") && contains(m, "spacing")) << m;
}

TEST(Parse, TriplesAndNumbers)
{
    EXPECT_EQ(parseUnsignedTriple("4294967296,4294967296,2", "dims"),
              (std::array<std::uint64_t, 3>{{4294967296ull, 4294967296ull, 2}}));
    EXPECT_EQ(parseUnsignedTriple(" 1, 2 ,3", "dims"), (std::array<std::uint64_t, 3>{{1, 2, 3}}));
    EXPECT_THROW(parseUnsignedTriple("1,2", "dims"), Error);
    EXPECT_THROW(parseUnsignedTriple("1,2,3,4", "dims"), Error);
    EXPECT_THROW(parseUnsignedTriple("-1,2,3", "dims"), Error);
    EXPECT_THROW(parseUnsignedTriple("1.5,2,3", "dims"), Error);
    EXPECT_THROW(parseUnsignedTriple("1,,3", "dims"), Error);
    EXPECT_THROW(parseUnsigned("18446744073709551616", "offset"), Error); // 2^64
    EXPECT_EQ(parseUnsigned("18446744073709551615", "offset"), 18446744073709551615ull);
    EXPECT_EQ(parseDoubleTriple("0.5,-2,1e3", "spacing"),
              (std::array<double, 3>{{0.5, -2.0, 1000.0}}));
    EXPECT_THROW(parseDoubleTriple("1,nan,1", "spacing"), Error);
    EXPECT_THROW(parseDoubleTriple("1,inf,1", "spacing"), Error);
    EXPECT_THROW(parseDoubleTriple("1,2,3x", "spacing"), Error);
    EXPECT_EQ(parseScalarType("i16"), ScalarType::I16);
    EXPECT_TRUE(contains(errorOf([] { parseScalarType("float"); }), "u8, i8, u16"));
    EXPECT_THROW(parseEndian("middle"), Error);
    EXPECT_EQ(parseAxes("xyz"), Axes::XYZ);
    EXPECT_THROW(parseAxes("yxz"), Error);
}
