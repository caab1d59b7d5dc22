// HDF5 reader: files written here with h5py (chunked, gzip, shuffle, several types, attributes,
// groups) and netCDF4 (NetCDF-4 is HDF5), compared with the values they were made from; bad files.
#include <splinevdb/read/Hdf5Reader.h>
#include <splinevdb/read/VolumeReader.h>
#include <splinevdb/util/Error.h>

#include "TestSupport.h"

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

using namespace splinevdb;
using testsupport::contains;
using testsupport::errorOf;

namespace {

constexpr int NX = 13, NY = 11, NZ = 9;

/// The value of voxel (i,j,k) in every test file; types narrower than it get it modulo their range
/// below.
double value(int i, int j, int k) { return i + 20 * j + 300 * k - 1000; }

/// The python function that builds the same array, shape (nz, ny, nx), element [k][j][i].
const char* kPyArray = R"(import numpy as np
def ramp(dtype, nx=13, ny=11, nz=9):
    k, j, i = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing='ij')
    return (i + 20 * j + 300 * k - 1000).astype(dtype)
)";

/// Runs @a body (python, after kPyArray) in @a dir; false (and a failure) when python fails.
bool python(const std::string& py, const std::string& dir, const std::string& body)
{
    const std::string script = dir + "/make.py";
    std::ofstream(script) << kPyArray << body;
    const auto r = testsupport::run(py + " " + script);
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return r.exitCode == 0;
}

/// Expects @a v to hold value(i,j,k) converted by @a f.
template <typename F> void expectRamp(const DenseVolume& v, F f)
{
    ASSERT_EQ(v.dims[0], std::size_t(NX));
    ASSERT_EQ(v.dims[1], std::size_t(NY));
    ASSERT_EQ(v.dims[2], std::size_t(NZ));
    for (int k = 0; k < NZ; ++k)
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i)
                ASSERT_EQ(v.at(i, j, k), float(f(value(i, j, k)))) << i << "," << j << "," << k;
}

} // namespace

TEST(Hdf5, TypesLayoutsAndFiltersReadTheValues)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,h5py");
    const std::string dir = testsupport::tempDir("hdf5_types");
    ASSERT_TRUE(python(py, dir, R"(import h5py, sys
d = sys.argv[0].rsplit('/', 1)[0]
specs = {'i16_gzip': ('i2', dict(chunks=(4, 5, 6), compression='gzip', compression_opts=6)),
         'u8_plain': ('u1', {}),
         'f64_shuffle': ('f8', dict(chunks=(9, 11, 13), compression='gzip', shuffle=True)),
         'f32_be': ('>f4', dict(chunks=True)),
         'i32': ('i4', {}), 'u16': ('u2', dict(chunks=(1, 11, 13))), 'i64': ('i8', {}), 'f16': ('f2', {}),
         'i8': ('i1', {}), 'u32': ('u4', {})}
for name, (dt, kw) in specs.items():
    with h5py.File(d + '/' + name + '.h5', 'w') as f:
        a = ramp('i8')
        if dt[-2:] in ('u1', 'i1'): a = a % 256 - (128 if dt == 'i1' else 0)
        elif dt[-2:] == 'u2': a = a + 1000
        elif dt[-2:] == 'u4': a = a + 1000
        f.create_dataset('v', data=a.astype(dt), **kw)
)"));
    struct Case {
        const char* name;
        const char* type;
        double (*f)(double);
    };
    const Case cases[] = {
        {"i16_gzip", "i16", [](double v) { return v; }},
        {"u8_plain", "u8", [](double v) { return std::fmod(std::fmod(v, 256.0) + 256.0, 256.0); }},
        {"f64_shuffle", "f64", [](double v) { return v; }},
        {"f32_be", "f32", [](double v) { return v; }},
        {"i32", "i32", [](double v) { return v; }},
        {"u16", "u16", [](double v) { return v + 1000; }},
        {"i64", "i64", [](double v) { return v; }},
        // |v| < 2048: exact in half floats
        {"f16", "f16", [](double v) { return double(float(v)); }},
        {"i8", "i8", [](double v) { return std::fmod(std::fmod(v, 256.0) + 256.0, 256.0) - 128; }},
        {"u32", "u32", [](double v) { return v + 1000; }},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.name);
        const DenseVolume v = readHdf5(dir + "/" + c.name + ".h5");
        EXPECT_EQ(v.sourceFormat, "hdf5");
        EXPECT_EQ(v.sourceType, c.type);
        expectRamp(v, c.f);
        // Through readVolume by the extension, and by the magic bytes under another name.
        expectRamp(readVolume(dir + "/" + c.name + ".h5", ReadOptions()), c.f);
    }
    std::filesystem::copy_file(dir + "/i16_gzip.h5", dir + "/noext");
    EXPECT_EQ(volumeFormat(dir + "/noext", ""), "hdf5");
    expectRamp(readVolume(dir + "/noext", ReadOptions()), cases[0].f);
}

TEST(Hdf5, XyzAxesReadTheTransposedDataset)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,h5py");
    const std::string dir = testsupport::tempDir("hdf5_xyz");
    ASSERT_TRUE(python(py, dir, R"(import h5py, sys
d = sys.argv[0].rsplit('/', 1)[0]
with h5py.File(d + '/xyz.h5', 'w') as f:
    f.create_dataset('v', data=ramp('f4').transpose(2, 1, 0), chunks=(5, 4, 3), compression='gzip')
    f['v'].attrs['spacing'] = [0.5, 0.25, 2.0]
)"));
    ReadOptions o;
    o.axes = Axes::XYZ;
    const DenseVolume v = readVolume(dir + "/xyz.h5", o);
    expectRamp(v, [](double x) { return x; });
    // Attributes are in the dataset's dimension order, here x, y, z.
    EXPECT_EQ(v.geometry.spacing, openvdb::Vec3d(0.5, 0.25, 2.0));
    // Read as zyx the shape (13, 11, 9) gives dims 9 x 11 x 13.
    EXPECT_EQ(readVolume(dir + "/xyz.h5", ReadOptions()).dims,
              (std::array<std::size_t, 3>{{9, 11, 13}}));
}

TEST(Hdf5, AttributesGiveTheGeometryAndFlagsReplaceThem)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,h5py");
    const std::string dir = testsupport::tempDir("hdf5_attrs");
    ASSERT_TRUE(python(py, dir, R"(import h5py, sys
d = sys.argv[0].rsplit('/', 1)[0]
with h5py.File(d + '/a.h5', 'w') as f:
    v = f.create_dataset('scan/ct', data=ramp('i2'))
    v.attrs['spacing'] = [3.0, 2.0, 0.5]      # z, y, x
    v.attrs['origin'] = [-30.0, 20.0, 10.0]
with h5py.File(d + '/um.h5', 'w') as f:
    f.create_dataset('v', data=ramp('i2')).attrs['element_size_um'] = [1.5, 0.25, 0.25]
with h5py.File(d + '/bad.h5', 'w') as f:
    f.create_dataset('v', data=ramp('i2')).attrs['spacing'] = [1.0, 2.0]
with h5py.File(d + '/neg.h5', 'w') as f:
    f.create_dataset('v', data=ramp('i2')).attrs['spacing'] = [1.0, -2.0, 1.0]
)"));
    DenseVolume v = readVolume(dir + "/a.h5", ReadOptions());
    EXPECT_EQ(v.geometry.spacing, openvdb::Vec3d(0.5, 2.0, 3.0));
    EXPECT_EQ(v.geometry.origin, openvdb::Vec3d(10.0, 20.0, -30.0));
    EXPECT_EQ(v.space, ""); // HDF5 states no world convention
    expectRamp(v, [](double x) { return x; });
    ReadOptions o;
    o.spacing = openvdb::Vec3d(1, 1, 1);
    o.origin = openvdb::Vec3d(0, 0, 0);
    v = readVolume(dir + "/a.h5", o);
    EXPECT_EQ(v.geometry.spacing, openvdb::Vec3d(1, 1, 1));
    EXPECT_EQ(v.geometry.origin, openvdb::Vec3d(0, 0, 0));

    v = readVolume(dir + "/um.h5", ReadOptions());
    EXPECT_EQ(v.geometry.spacing, openvdb::Vec3d(0.25, 0.25, 1.5));
    EXPECT_EQ(v.units, "um");

    std::string m = errorOf([&] { readVolume(dir + "/bad.h5", ReadOptions()); });
    EXPECT_TRUE(contains(
        m, dir + "/bad.h5: /v: attribute 'spacing' holds 2 f64 values: expected 3 numbers"))
        << m;
    m = errorOf([&] { readVolume(dir + "/neg.h5", ReadOptions()); });
    EXPECT_TRUE(contains(m, "neg.h5: dataset (the file's only 3-D one): invalid geometry")) << m;
    o = ReadOptions();
    o.spacing = openvdb::Vec3d(1, 2, 1); // the flag replaces the bad attribute
    EXPECT_EQ(readVolume(dir + "/neg.h5", o).geometry.spacing, openvdb::Vec3d(1, 2, 1));
}

TEST(Hdf5, SeveralDatasetsNeedANameAndTheErrorListsThem)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,h5py");
    const std::string dir = testsupport::tempDir("hdf5_several");
    ASSERT_TRUE(python(py, dir, R"(import h5py, sys
d = sys.argv[0].rsplit('/', 1)[0]
with h5py.File(d + '/m.h5', 'w') as f:
    f.create_dataset('a', data=ramp('i2'))
    f.create_dataset('group/b', data=ramp('f4') * 2)
    f.create_dataset('plane', data=ramp('f4')[0])
    f.create_dataset('labels', data=ramp('i2') > 0)  # bool: an enum in HDF5
with h5py.File(d + '/flat.h5', 'w') as f:
    f.create_dataset('plane', data=ramp('f4')[0])
    f.create_dataset('labels', data=ramp('i2') > 0)
with h5py.File(d + '/empty.h5', 'w') as f:
    f.create_dataset('empty', shape=(0, 3, 4), dtype='f4')
with h5py.File(d + '/wide.h5', 'w') as f:  # a 16-byte integer type, which no conversion reads
    t = h5py.h5t.STD_I32LE.copy()
    t.set_size(16)
    h5py.h5d.create(f.id, b'wide', t, h5py.h5s.create_simple((2, 3, 4)))
)"));
    const std::string m = errorOf([&] { readVolume(dir + "/m.h5", ReadOptions()); });
    EXPECT_TRUE(contains(
        m, dir
               + "/m.h5: holds 2 3-D datasets (/a (9, 11, 13) i16, /group/b (9, 11, 13) f32): "
                 "expected --dataset NAME naming one of them"))
        << m;
    ReadOptions o;
    o.dataset = "/group/b";
    expectRamp(readVolume(dir + "/m.h5", o), [](double x) { return 2 * x; });
    o.dataset = "a"; // the leading / may be left out
    expectRamp(readVolume(dir + "/m.h5", o), [](double x) { return x; });

    std::vector<Hdf5DatasetInfo> all = listHdf5Datasets(dir + "/m.h5");
    ASSERT_EQ(all.size(), 4u);
    EXPECT_EQ(all[0].name, "/a");
    EXPECT_EQ(all[1].name, "/group/b");
    EXPECT_EQ(all[2].name, "/labels");
    EXPECT_FALSE(all[2].numeric);
    EXPECT_EQ(all[3].shape, (std::vector<std::uint64_t>{11, 13}));

    o.dataset = "/nope";
    std::string e = errorOf([&] { readVolume(dir + "/m.h5", o); });
    EXPECT_TRUE(contains(e, "m.h5: has no dataset '/nope': found /a (9, 11, 13) i16, /group/b"))
        << e;
    o.dataset = "/plane";
    e = errorOf([&] { readVolume(dir + "/m.h5", o); });
    EXPECT_TRUE(contains(e, "dataset /plane is 2-D, of shape (11, 13): expected a 3-D numeric "
                            "dataset of shape (nz, ny, nx)"))
        << e;
    o.dataset = "/labels";
    e = errorOf([&] { readVolume(dir + "/m.h5", o); });
    EXPECT_TRUE(contains(e, "dataset /labels holds enum values")) << e;
    e = errorOf([&] { readVolume(dir + "/flat.h5", ReadOptions()); });
    EXPECT_TRUE(contains(e, "flat.h5: holds no 3-D numeric dataset (found /labels (9, 11, 13) "
                            "enum, /plane (11, 13) f32): "
                            "expected a 3-D numeric dataset of shape (nz, ny, nx)"))
        << e;
    e = errorOf([&] { readVolume(dir + "/empty.h5", ReadOptions()); });
    EXPECT_TRUE(contains(e, "empty.h5: dataset /empty is empty, of shape (0, 3, 4)")) << e;
    e = errorOf([&] { readVolume(dir + "/wide.h5", ReadOptions()); });
    EXPECT_TRUE(contains(e, "wide.h5: holds no 3-D numeric dataset (found /wide (2, 3, 4) i128)"))
        << e;
    // --dataset on another format.
    o = ReadOptions();
    o.dataset = "/a";
    o.dims = std::array<std::uint64_t, 3>{{1, 1, 1}};
    o.type = ScalarType::U8;
    e = errorOf([&] { readVolume(dir + "/m.h5.raw", o); });
    EXPECT_TRUE(contains(e, "--dataset applies to HDF5 files only")) << e;
}

TEST(Hdf5, NetCdf4VariableIsReadWithItsCoordinatesSkipped)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,netCDF4");
    const std::string dir = testsupport::tempDir("hdf5_netcdf");
    ASSERT_TRUE(python(py, dir, R"(import netCDF4, sys
d = sys.argv[0].rsplit('/', 1)[0]
with netCDF4.Dataset(d + '/t.nc', 'w', format='NETCDF4') as f:
    for n, s in (('z', 9), ('y', 11), ('x', 13)):
        f.createDimension(n, s)
        f.createVariable(n, 'f8', (n,))[:] = np.arange(s) * 0.5
    v = f.createVariable('temperature', 'f4', ('z', 'y', 'x'), zlib=True, chunksizes=(3, 11, 13))
    v.set_auto_scale(False)
    v[:] = ramp('f4')
with netCDF4.Dataset(d + '/classic.nc', 'w', format='NETCDF3_CLASSIC') as f:
    f.createDimension('x', 3)
)"));
    const DenseVolume v = readVolume(dir + "/t.nc", ReadOptions());
    expectRamp(v, [](double x) { return x; });
    EXPECT_EQ(v.sourceType, "f32");
    const std::string m = errorOf([&] { readVolume(dir + "/classic.nc", ReadOptions()); });
    EXPECT_TRUE(contains(m, "classic.nc: not an HDF5 file")) << m;
    EXPECT_TRUE(contains(m, "NetCDF-3 classic files are not HDF5")) << m;
}

TEST(Hdf5, TruncatedCorruptAndOutOfRangeFilesGiveClearErrors)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,h5py");
    const std::string dir = testsupport::tempDir("hdf5_bad");
    ASSERT_TRUE(python(py, dir, R"(import h5py, sys
d = sys.argv[0].rsplit('/', 1)[0]
with h5py.File(d + '/ok.h5', 'w') as f:
    f.create_dataset('v', data=ramp('f4'), chunks=(3, 11, 13), compression='gzip')
data = open(d + '/ok.h5', 'rb').read()
open(d + '/cut.h5', 'wb').write(data[:len(data) // 2])
open(d + '/head.h5', 'wb').write(data[:300])
# Corrupt the gzip streams of the chunks: the metadata stays readable, the data does not.
with h5py.File(d + '/ok.h5', 'r') as f:
    v = f['v']
    offsets = [v.id.get_chunk_info(n).byte_offset for n in range(v.id.get_num_chunks())]
b = bytearray(data)
for o in offsets:
    b[o + 2:o + 40] = b'\xff' * 38
open(d + '/zcorrupt.h5', 'wb').write(bytes(b))
with h5py.File(d + '/big.h5', 'w') as f:
    a = ramp('f8'); a[4, 5, 6] = 1e300
    f.create_dataset('v', data=a)
open(d + '/text.h5', 'w').write('not hdf5 at all\n' * 20)
)"));
    std::string m = errorOf([&] { readVolume(dir + "/cut.h5", ReadOptions()); });
    EXPECT_TRUE(contains(m, dir + "/cut.h5: ")) << m;
    EXPECT_TRUE(contains(m, "truncated or corrupt")) << m;
    m = errorOf([&] { readVolume(dir + "/head.h5", ReadOptions()); });
    EXPECT_TRUE(contains(m, "head.h5: ") && contains(m, "truncated or corrupt")) << m;
    m = errorOf([&] { readVolume(dir + "/zcorrupt.h5", ReadOptions()); });
    EXPECT_TRUE(contains(m, "zcorrupt.h5: /v: cannot read slices 0 to 8")) << m;
    EXPECT_TRUE(contains(m, "the file is truncated or corrupt")) << m;
    m = errorOf([&] { readVolume(dir + "/big.h5", ReadOptions()); });
    EXPECT_TRUE(contains(m, "big.h5: /v: value 1e+300 at voxel (6,5,4) ")) << m; // a[z=4, y=5, x=6]
    EXPECT_TRUE(contains(m, "beyond the float range")) << m;
    m = errorOf([&] { readVolume(dir + "/text.h5", ReadOptions()); });
    EXPECT_TRUE(contains(m, "text.h5: not an HDF5 file")) << m;
    m = errorOf([&] { readVolume(dir + "/missing.h5", ReadOptions()); });
    EXPECT_TRUE(contains(m, "missing.h5")) << m;
}
