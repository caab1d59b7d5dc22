// .npy reader: header parsing, dtypes, C/Fortran order x zyx/xyz axes, and its errors.
#include <splinevdb/read/NpyReader.h>
#include <splinevdb/read/VolumeReader.h>
#include <splinevdb/util/Error.h>

#include "TestSupport.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <functional>
#include <vector>

using namespace splinevdb;

namespace {

constexpr std::size_t NX = 5, NY = 4, NZ = 3;

double ramp(std::size_t i, std::size_t j, std::size_t k) { return double(i + 10 * j + 100 * k); }

/// A .npy file: magic, version, header dict padded to 64 bytes, then @a data.
void writeNpy(const std::string& path, const std::string& dict,
              const std::vector<unsigned char>& data, int major = 1)
{
    const std::size_t prefix = major == 1 ? 10 : 12;
    std::string header = dict;
    while ((prefix + header.size() + 1) % 64 != 0) header += ' ';
    header += '\n';
    std::ofstream f(path, std::ios::binary);
    f.write("\x93NUMPY", 6);
    f.put(char(major));
    f.put(0);
    const std::size_t len = header.size();
    f.put(char(len & 0xff));
    f.put(char((len >> 8) & 0xff));
    if (major != 1) {
        f.put(char((len >> 16) & 0xff));
        f.put(char((len >> 24) & 0xff));
    }
    f.write(header.data(), std::streamsize(header.size()));
    f.write(reinterpret_cast<const char*>(data.data()), std::streamsize(data.size()));
}

/// Big-endian int16 ramp values in the memory order of an array of the given index order and memory
/// order.
std::vector<unsigned char> i16Ramp(bool zyx, bool fortran)
{
    // The memory is x fastest when (zyx, C) or (xyz, F); z fastest otherwise.
    const bool zFastest = zyx == fortran;
    std::vector<unsigned char> out;
    const auto put = [&](std::size_t i, std::size_t j, std::size_t k) {
        const auto v = std::int16_t(ramp(i, j, k) - 300.0);
        out.push_back(static_cast<unsigned char>((std::uint16_t(v) >> 8) & 0xff));
        out.push_back(static_cast<unsigned char>(std::uint16_t(v) & 0xff));
    };
    if (!zFastest) {
        for (std::size_t k = 0; k < NZ; ++k)
            for (std::size_t j = 0; j < NY; ++j)
                for (std::size_t i = 0; i < NX; ++i) put(i, j, k);
    } else {
        for (std::size_t i = 0; i < NX; ++i)
            for (std::size_t j = 0; j < NY; ++j)
                for (std::size_t k = 0; k < NZ; ++k) put(i, j, k);
    }
    return out;
}

void expectRamp(const DenseVolume& v, double bias, std::size_t nz = NZ)
{
    ASSERT_EQ(v.dims, (std::array<std::size_t, 3>{{NX, NY, nz}}));
    for (std::size_t k = 0; k < nz; ++k)
        for (std::size_t j = 0; j < NY; ++j)
            for (std::size_t i = 0; i < NX; ++i)
                ASSERT_EQ(v.at(i, j, k), float(ramp(i, j, k) + bias))
                    << "voxel " << i << "," << j << "," << k;
}

using testsupport::contains;
using testsupport::errorOf;

NpyOptions axes(Axes a)
{
    NpyOptions o;
    o.axes = a;
    return o;
}

} // namespace

TEST(NpyHeader, ParsesVersionDtypeOrderAndShape)
{
    const std::string dir = testsupport::tempDir("npy_header");
    writeNpy(dir + "/a.npy", "{'descr': '>i2', 'fortran_order': True, 'shape': (3, 4, 5), }",
             i16Ramp(true, true), 2);
    const NpyHeader h = readNpyHeader(dir + "/a.npy");
    EXPECT_EQ(h.major, 2);
    EXPECT_EQ(h.descr, ">i2");
    EXPECT_EQ(h.type, ScalarType::I16);
    EXPECT_EQ(h.endian, Endian::Big);
    EXPECT_TRUE(h.fortranOrder);
    EXPECT_EQ(h.shape, (std::vector<std::uint64_t>{3, 4, 5}));
    EXPECT_EQ(h.dataOffset % 64, 0u);
    // Double quotes, no trailing comma, Python 2 longs.
    writeNpy(dir + "/b.npy",
             "{\"shape\": (3L, 4L, 5L), \"fortran_order\": False, \"descr\": \"|u1\"}",
             std::vector<unsigned char>(60, 1));
    const NpyHeader b = readNpyHeader(dir + "/b.npy");
    EXPECT_EQ(b.type, ScalarType::U8);
    EXPECT_FALSE(b.fortranOrder);
    EXPECT_EQ(b.shape, (std::vector<std::uint64_t>{3, 4, 5}));
}

TEST(NpyReader, AllFourOrderAxisCombinationsWithHandWrittenFiles)
{
    const std::string dir = testsupport::tempDir("npy_combos");
    for (const bool zyx : {true, false})
        for (const bool fortran : {false, true}) {
            const std::string shape = zyx ? "(3, 4, 5)" : "(5, 4, 3)";
            const std::string path =
                dir + "/" + (zyx ? "zyx" : "xyz") + (fortran ? "_F" : "_C") + ".npy";
            writeNpy(path,
                     "{'descr': '>i2', 'fortran_order': " + std::string(fortran ? "True" : "False")
                         + ", 'shape': " + shape + ", }",
                     i16Ramp(zyx, fortran));
            SCOPED_TRACE(path);
            const DenseVolume v = readNpy(path, axes(zyx ? Axes::ZYX : Axes::XYZ));
            expectRamp(v, -300.0);
            EXPECT_EQ(v.sourceFormat, "npy");
            EXPECT_EQ(v.sourceType, "i16");
        }
}

TEST(NpyReader, TwoDimensionalArraysAreOneSlice)
{
    const std::string dir = testsupport::tempDir("npy_2d");
    std::vector<unsigned char> data;
    for (std::size_t j = 0; j < NY; ++j)
        for (std::size_t i = 0; i < NX; ++i)
            data.push_back(static_cast<unsigned char>(ramp(i, j, 0)));
    writeNpy(dir + "/s.npy", "{'descr': '|u1', 'fortran_order': False, 'shape': (4, 5), }", data);
    expectRamp(readNpy(dir + "/s.npy"), 0.0, 1);
    // The same bytes as a Fortran (nx, ny) array indexed [x][y].
    writeNpy(dir + "/t.npy", "{'descr': '|u1', 'fortran_order': True, 'shape': (5, 4), }", data);
    expectRamp(readNpy(dir + "/t.npy", axes(Axes::XYZ)), 0.0, 1);
}

TEST(NpyReader, RejectsWithClearMessages)
{
    const std::string dir = testsupport::tempDir("npy_errors");
    const auto err = [&](const std::string& name, const std::string& dict, std::size_t bytes,
                         Axes a = Axes::ZYX) {
        writeNpy(dir + "/" + name, dict, std::vector<unsigned char>(bytes, 0));
        return errorOf([&] { readNpy(dir + "/" + name, axes(a)); });
    };
    std::string m =
        err("bool.npy", "{'descr': '|b1', 'fortran_order': False, 'shape': (2, 2, 2), }", 8);
    EXPECT_TRUE(contains(m, "bool.npy") && contains(m, "boolean") && contains(m, "astype")) << m;
    m = err("i64.npy", "{'descr': '<i8', 'fortran_order': False, 'shape': (2, 2, 2), }", 64);
    EXPECT_TRUE(contains(m, "64-bit integer")) << m;
    m = err("f16.npy", "{'descr': '<f2', 'fortran_order': False, 'shape': (2, 2, 2), }", 16);
    EXPECT_TRUE(contains(m, "float16")) << m;
    m = err("c8.npy", "{'descr': '<c8', 'fortran_order': False, 'shape': (2, 2, 2), }", 64);
    EXPECT_TRUE(contains(m, "complex")) << m;
    m = err("obj.npy", "{'descr': '|O', 'fortran_order': False, 'shape': (2, 2, 2), }", 64);
    EXPECT_TRUE(contains(m, "not a")) << m;
    m = err("rec.npy",
            "{'descr': [('a', '<f4'), ('b', '<i2')], 'fortran_order': False, 'shape': (3,), }", 18);
    EXPECT_TRUE(contains(m, "structured")) << m;
    m = err("4d.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3, 4, 5), }", 480);
    EXPECT_TRUE(contains(m, "4-D") && contains(m, "axis 0 of size 2")
                && contains(m, "(2, 3, 4, 5)"))
        << m;
    m = err("4dx.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3, 4, 5), }", 480,
            Axes::XYZ);
    EXPECT_TRUE(contains(m, "axis 3 of size 5")) << m;
    m = err("1d.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (7,), }", 28);
    EXPECT_TRUE(contains(m, "1-D") && contains(m, "(7,)")) << m;
    m = err("0d.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (), }", 4);
    EXPECT_TRUE(contains(m, "0-dimensional")) << m;
    m = err("empty.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (0, 3, 4), }", 0);
    EXPECT_TRUE(contains(m, "empty array")) << m;
    m = err("short.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (3, 4, 5), }", 239);
    EXPECT_TRUE(contains(m, "truncated") && contains(m, "240 bytes") && contains(m, "found 239"))
        << m;
    m = err("bad.npy", "{'descr': '<f4', 'fortran_order': maybe, 'shape': (3, 4, 5), }", 240);
    EXPECT_TRUE(contains(m, "malformed")) << m;
    m = err("nokey.npy", "{'descr': '<f4', 'shape': (3, 4, 5), }", 240);
    EXPECT_TRUE(contains(m, "fortran_order")) << m;

    {
        std::ofstream f(dir + "/magic.npy", std::ios::binary);
        f << "PK\x03\x04 this is a zip";
    }
    m = errorOf([&] { readNpy(dir + "/magic.npy"); });
    EXPECT_TRUE(contains(m, "not a .npy file")) << m;
    writeNpy(dir + "/v4.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (1, 1, 1), }",
             {0, 0, 0, 0}, 4);
    m = errorOf([&] { readNpy(dir + "/v4.npy"); });
    EXPECT_TRUE(contains(m, "version 4.0")) << m;
    {
        std::ofstream f(dir + "/cut.npy", std::ios::binary);
        f.write("\x93NUMPY\x01\x00\x76\x00{'descr'", 17);
    }
    m = errorOf([&] { readNpy(dir + "/cut.npy"); });
    EXPECT_TRUE(contains(m, "truncated .npy header")) << m;
    m = errorOf([&] { readNpy(dir + "/none.npy"); });
    EXPECT_TRUE(contains(m, "none.npy") && contains(m, "no such file")) << m;
}

TEST(NpyReader, ReadVolumeRefusesRawOptionsForNpy)
{
    const std::string dir = testsupport::tempDir("npy_rawopts");
    writeNpy(dir + "/a.npy", "{'descr': '>i2', 'fortran_order': False, 'shape': (3, 4, 5), }",
             i16Ramp(true, false));
    ReadOptions opt;
    expectRamp(readVolume(dir + "/a.npy", opt), -300.0);
    opt.type = ScalarType::U8;
    EXPECT_TRUE(contains(errorOf([&] { readVolume(dir + "/a.npy", opt); }), "raw files only"));
    // The magic is recognised whatever the extension.
    std::ifstream src(dir + "/a.npy", std::ios::binary);
    std::ofstream(dir + "/a.data", std::ios::binary) << src.rdbuf();
    EXPECT_EQ(volumeFormat(dir + "/a.data", ""), "npy");
}

// Arrays written by numpy itself: every dtype, C and Fortran order, both axis conventions,
// versions 2.0/3.0.
TEST(NpyReader, ArraysWrittenByNumpy)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy");
    const std::string dir = testsupport::tempDir("npy_numpy");
    const std::string script = R"PY(
import sys, numpy as np
d = sys.argv[1]
nx, ny, nz = 5, 4, 3
k, j, i = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing='ij')
zyx = (i + 10 * j + 100 * k).astype(np.float64)   # zyx[k, j, i]
xyz = np.ascontiguousarray(zyx.transpose(2, 1, 0)) # xyz[i, j, k]
assert xyz[4, 3, 2] == 234 and xyz.shape == (5, 4, 3)
for dt, bias in [('<u1', 0), ('|i1', -120), ('<i2', -300), ('>i2', -300), ('>u2', 0), ('<u4', 0),
                 ('<i4', -70000), ('>u4', 0), ('<f4', 0.25), ('>f4', 0.25), ('<f8', -0.5), ('>f8', -0.5)]:
    tag = dt.replace('<', 'le').replace('>', 'be').replace('|', 'na')
    for name, a in (('zyx', zyx), ('xyz', xyz)):
        b = (a + bias).astype(dt)
        np.save('%s/%s_C_%s.npy' % (d, name, tag), b)
        f = np.asfortranarray(b)
        assert f.flags.f_contiguous and not f.flags.c_contiguous
        np.save('%s/%s_F_%s.npy' % (d, name, tag), f)
for v in [(2, 0), (3, 0)]:
    with open('%s/v%d.npy' % (d, v[0]), 'wb') as fh:
        np.lib.format.write_array(fh, np.asfortranarray(zyx.astype('<f4')), version=v)
np.save(d + '/slice.npy', zyx[0].astype('<f4'))
np.save(d + '/slice_xyz_F.npy', np.asfortranarray(xyz[:, :, 0].astype('>f8')))
np.save(d + '/bool.npy', zyx > 100)
np.save(d + '/int64.npy', zyx.astype(np.int64))
np.save(d + '/4d.npy', np.zeros((2, 3, 4, 5), np.float32))
)PY";
    {
        std::ofstream(dir + "/make.py") << script;
    }
    const auto r = testsupport::run(py + " " + dir + "/make.py " + dir);
    ASSERT_EQ(r.exitCode, 0) << r.err;

    const std::vector<std::pair<std::string, double>> types = {
        {"leu1", 0},    {"nai1", -120}, {"lei2", -300},   {"bei2", -300},
        {"beu2", 0},    {"leu4", 0},    {"lei4", -70000}, {"beu4", 0},
        {"lef4", 0.25}, {"bef4", 0.25}, {"lef8", -0.5},   {"bef8", -0.5}};
    for (const auto& t : types)
        for (const char* name : {"zyx", "xyz"})
            for (const char* order : {"C", "F"}) {
                const std::string path = dir + "/" + name + "_" + order + "_" + t.first + ".npy";
                SCOPED_TRACE(path);
                EXPECT_EQ(readNpyHeader(path).fortranOrder, std::string(order) == "F");
                expectRamp(readNpy(path, axes(std::string(name) == "zyx" ? Axes::ZYX : Axes::XYZ)),
                           t.second);
            }
    EXPECT_EQ(readNpyHeader(dir + "/v2.npy").major, 2);
    EXPECT_EQ(readNpyHeader(dir + "/v3.npy").major, 3);
    expectRamp(readNpy(dir + "/v2.npy"), 0.0);
    expectRamp(readNpy(dir + "/v3.npy"), 0.0);
    expectRamp(readNpy(dir + "/slice.npy"), 0.0, 1);
    expectRamp(readNpy(dir + "/slice_xyz_F.npy", axes(Axes::XYZ)), 0.0, 1);
    EXPECT_TRUE(contains(errorOf([&] { readNpy(dir + "/bool.npy"); }), "boolean"));
    EXPECT_TRUE(contains(errorOf([&] { readNpy(dir + "/int64.npy"); }), "64-bit integer"));
    EXPECT_TRUE(contains(errorOf([&] { readNpy(dir + "/4d.npy"); }), "axis 0 of size 2"));
}
