// Raw, uncompressed NRRD and MetaImage inputs convert slab by slab: the streamed grid equals the
// in-memory conversion.
#include <splinevdb/grid/GridFromDense.h>
#include <splinevdb/read/VolumeReader.h>
#include <splinevdb/pipeline/Convert.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/util/Error.h>

#include "TestSupport.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <type_traits>
#include <vector>

using namespace splinevdb;

namespace {

constexpr int NX = 256, NY = 256, NZ = 150; // 64-slice slabs: three of them

float value(int i, int j, int k)
{
    const double r =
        std::sqrt(double((i - 128) * (i - 128) + (j - 100) * (j - 100) + (k - 70) * (k - 70)));
    return r < 60 ? float(std::round(200.0 - 3.0 * r)) : 0.0f; // a ball, 0 outside
}

void writeBoth(const std::string& raw, const std::string& npy, int nanAtK = -1)
{
    std::vector<float> v(std::size_t(NX) * NY * NZ);
    for (int k = 0; k < NZ; ++k)
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i)
                v[std::size_t(i) + NX * (std::size_t(j) + NY * std::size_t(k))] = value(i, j, k);
    if (nanAtK >= 0) v[std::size_t(3) + NX * (std::size_t(4) + NY * std::size_t(nanAtK))] = NAN;
    std::ofstream(raw, std::ios::binary)
        .write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * 4));
    std::string dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(NZ)
                       + ", " + std::to_string(NY) + ", " + std::to_string(NX) + "), }";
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
                o->background = -1.0f;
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
            EXPECT_EQ(readVdbFile(dir + "/raw.vdb")
                          .metadata->metaValue<std::string>(filemeta::kValueTransform),
                      readVdbFile(dir + "/npy.vdb")
                          .metadata->metaValue<std::string>(filemeta::kValueTransform));
        }
    }
}

// The default background (the values go below 0 here) is chosen after the streamed build and set in
// place: the grid equals the in-memory path's, which chooses it before building, samples outside
// the threshold and --nan background replacements included.
TEST(Streaming, DefaultBackgroundEqualsTheInMemoryConversion)
{
    const std::string dir = testsupport::tempDir("streaming_auto_background");
    writeBoth(dir + "/v.raw", dir + "/v.npy", 130);
    ConvertOptions raw, npy;
    raw.read.dims = std::array<std::uint64_t, 3>{{NX, NY, NZ}};
    raw.read.type = ScalarType::F32;
    for (ConvertOptions* o : {&raw, &npy}) {
        o->values.rescale = std::make_pair(1.0, -50.0); // -50 outside the ball, up to 150 inside
        // the ball's core (above 100) becomes the background
        o->values.threshold = std::make_pair(-60.0, 100.0);
        o->grid.nonFinite = NonFinitePolicy::Background;
        o->grid.tolerance = 0.5f;
    }
    const ConvertResult a = convertToVdb(dir + "/v.raw", dir + "/raw.vdb", raw);
    const ConvertResult b = convertToVdb(dir + "/v.npy", dir + "/npy.vdb", npy);
    EXPECT_EQ(a.background, -50.0f);
    EXPECT_EQ(a.backgroundRule, "boundary");
    EXPECT_EQ(b.background, a.background);
    EXPECT_EQ(b.backgroundRule, a.backgroundRule);
    EXPECT_EQ(a.nonFinite, 1u);
    EXPECT_EQ(a.activeVoxels, b.activeVoxels);
    EXPECT_GT(a.activeVoxels, 100000u);
    EXPECT_EQ(a.storedMin, b.storedMin);
    EXPECT_EQ(a.storedMax, b.storedMax);
    openvdb::FloatGrid::Ptr ga = grid(dir + "/raw.vdb"), gb = grid(dir + "/npy.vdb");
    EXPECT_EQ(ga->background(), -50.0f);
    EXPECT_EQ(gb->background(), -50.0f);
    EXPECT_FALSE(ga->tree().isValueOn(openvdb::Coord(3, 4, 130)))
        << "the NaN became the background";
    EXPECT_FALSE(ga->tree().isValueOn(openvdb::Coord(128, 100, 70)))
        << "the core above the threshold too";
    EXPECT_EQ(ga->tree().getValue(openvdb::Coord(128, 100, 70)), -50.0f);
    EXPECT_EQ(ga->tree().getValue(openvdb::Coord(3, 4, 130)), -50.0f);
    auto acc = gb->getConstAccessor();
    for (auto it = ga->cbeginValueOn(); it; ++it) {
        ASSERT_TRUE(acc.isValueOn(it.getCoord())) << it.getCoord();
        ASSERT_EQ(*it, acc.getValue(it.getCoord())) << it.getCoord();
    }
    // Every value of the box reads the same in both, active or not.
    auto aa = ga->getConstAccessor();
    for (int k = 0; k < NZ; k += 7)
        for (int j = 0; j < NY; j += 5)
            for (int i = 0; i < NX; i += 3)
                ASSERT_EQ(aa.getValue(openvdb::Coord(i, j, k)),
                          acc.getValue(openvdb::Coord(i, j, k)))
                    << i << "," << j << "," << k;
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

// Uncompressed NRRD and MetaImage stream their raw payload the same way.
namespace {

struct Recorder : openvdb::util::NullInterrupter {
    std::vector<std::string> names;
    void start(const char* name) override { names.emplace_back(name ? name : ""); }
};

std::int16_t value16(int i, int j, int k)
{
    return std::int16_t(std::lround(value(i, j, k)) - 7 * ((i + j + k) % 3 == 0));
}

template <typename T> void putSamples(std::ofstream& f, bool bigEndian)
{
    std::vector<char> bytes;
    bytes.reserve(std::size_t(NX) * NY * NZ * sizeof(T));
    for (int k = 0; k < NZ; ++k)
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i) {
                const T v = std::is_same<T, float>::value ? T(value(i, j, k)) : T(value16(i, j, k));
                char b[sizeof(T)];
                std::memcpy(b, &v, sizeof(T));
                if (bigEndian) std::reverse(b, b + sizeof(T));
                bytes.insert(bytes.end(), b, b + sizeof(T));
            }
    f.write(bytes.data(), std::streamsize(bytes.size()));
}

/// Writes the four layouts; returns their paths.
std::vector<std::string> writeHeaderFiles(const std::string& dir)
{
    const std::string sizes =
        std::to_string(NX) + " " + std::to_string(NY) + " " + std::to_string(NZ);
    {
        std::ofstream f(dir + "/attached.nrrd", std::ios::binary);
        f << "NRRD0004\n# attached raw, big endian\ntype: short\ndimension: 3\nspace: "
             "left-posterior-superior\n"
          << "sizes: " << sizes << "\nspace directions: (0.9,0,0) (0,0.8,0.1) (0,0,1.5)\n"
          << "space origin: (-10,20,30.5)\nspace units: \"mm\" \"mm\" \"mm\"\nendian: "
             "big\nencoding: raw\n\n";
        putSamples<std::int16_t>(f, true);
    }
    {
        std::ofstream h(dir + "/detached.nhdr", std::ios::binary);
        h << "NRRD0004\ntype: float\ndimension: 3\nsizes: " << sizes
          << "\nspacings: 0.5 0.7 2\naxis mins: 1 2 3\n"
          << "endian: little\nencoding: raw\nline skip: 1\nbyte skip: 16\ndata file: "
             "detached.data\n";
        std::ofstream f(dir + "/detached.data", std::ios::binary);
        f << "a text line\n" << std::string(16, 'x');
        putSamples<float>(f, false);
    }
    {
        std::ofstream f(dir + "/local.mha", std::ios::binary);
        f << "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
          << "TransformMatrix = 0 1 0 -1 0 0 0 0 1\nOffset = 5 -6 7\nElementSpacing = 0.6 0.6 "
             "1.25\n"
          << "DimSize = " << sizes << "\nElementType = MET_SHORT\nElementDataFile = LOCAL\n";
        putSamples<std::int16_t>(f, false);
    }
    {
        std::ofstream h(dir + "/detached.mhd", std::ios::binary);
        h << "ObjectType = Image\nNDims = 3\nElementByteOrderMSB = True\nHeaderSize = "
             "32\nElementSpacing = 1 2 3\n"
          << "DimSize = " << sizes << "\nElementType = MET_FLOAT\nElementDataFile = detached.img\n";
        std::ofstream f(dir + "/detached.img", std::ios::binary);
        f << std::string(32, '\0');
        putSamples<float>(f, true);
    }
    return {dir + "/attached.nrrd", dir + "/detached.nhdr", dir + "/local.mha",
            dir + "/detached.mhd"};
}

} // namespace

TEST(Streaming, UncompressedNrrdAndMetaImageEqualTheInMemoryConversion)
{
    const std::string dir = testsupport::tempDir("streaming_headers");
    for (const std::string& path : writeHeaderFiles(dir)) {
        for (const std::string variant : {"plain", "world file, spacing, background"}) {
            SCOPED_TRACE(path + " " + variant);
            ConvertOptions o;
            if (variant != "plain") {
                o.read.world = WorldConvention::File;
                o.read.spacing = openvdb::Vec3d(0.25, 0.5, 4.0);
                o.background = 3.0f;
                o.grid.tolerance = 0.5f;
            }
            Recorder rec;
            const ConvertResult a = convertToVdb(path, dir + "/out.vdb", o, &rec);
            ASSERT_FALSE(rec.names.empty());
            EXPECT_EQ(rec.names[0], "streaming " + path);

            // The in-memory conversion of the same file.
            const DenseVolume vol = readVolume(path, o.read);
            GridOptions go = o.grid;
            go.background = o.background.value_or(0.0f);
            const openvdb::FloatGrid::Ptr ref = gridFromDense(vol, go);
            const openvdb::FloatGrid::Ptr got = grid(dir + "/out.vdb");
            EXPECT_EQ(a.dims, vol.dims);
            EXPECT_EQ(a.sourceFormat, vol.sourceFormat);
            EXPECT_EQ(a.sourceType, vol.sourceType);
            EXPECT_EQ(a.world, vol.space.empty() ? "file" : vol.space);
            EXPECT_EQ(got->transform(), ref->transform());
            EXPECT_EQ(got->background(), ref->background());
            EXPECT_GT(a.activeVoxels, 100000u);
            EXPECT_EQ(a.activeVoxels, ref->activeVoxelCount());
            auto acc = ref->getConstAccessor();
            for (auto it = got->cbeginValueOn(); it; ++it) {
                ASSERT_TRUE(acc.isValueOn(it.getCoord())) << it.getCoord();
                ASSERT_EQ(*it, acc.getValue(it.getCoord())) << it.getCoord();
            }
            const VdbFileContents file = readVdbFile(dir + "/out.vdb");
            EXPECT_EQ(file.metadata->metaValue<std::string>(filemeta::kSourceSpace), vol.fileSpace);
            const auto units =
                file.metadata->getMetadata<openvdb::StringMetadata>(filemeta::kUnits);
            EXPECT_EQ(units ? units->value() : std::string(), vol.units);
        }
    }
}

TEST(Streaming, TruncatedPayloadGivesTheReadersError)
{
    const std::string dir = testsupport::tempDir("streaming_truncated");
    const std::vector<std::string> paths = writeHeaderFiles(dir);
    std::filesystem::resize_file(dir + "/detached.img", 1000);
    const std::string viaConvert =
        testsupport::errorOf([&] { convertToVdb(paths[3], dir + "/out.vdb", ConvertOptions()); });
    const std::string viaRead = testsupport::errorOf([&] { readVolume(paths[3], ReadOptions()); });
    EXPECT_FALSE(viaRead.empty());
    EXPECT_EQ(viaConvert, viaRead);
    EXPECT_FALSE(testsupport::exists(dir + "/out.vdb"));
}

TEST(Streaming, TiffStackSlicesEqualTheInMemoryConversion)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,OpenImageIO");
    const std::string dir = testsupport::tempDir("streaming_tiff");
    // 512 x 300 slices: 24-slice slabs, so 40 slices make two of them.
    std::ofstream(dir + "/make.py")
        << "import OpenImageIO as oiio, numpy as np, os\n"
           "d='"
        << dir
        << "'\nos.makedirs(d+'/s', exist_ok=True)\n"
           "j,i=np.meshgrid(np.arange(300),np.arange(512),indexing='ij')\n"
           "for k in range(40):\n"
           "  r=np.sqrt((i-256.0)**2+(j-150.0)**2+((k-20)*6.0)**2)\n"
           "  a=np.where(r<120,np.round(1000-5*r),0).astype('uint16')\n"
           "  o=oiio.ImageOutput.create('x.tif'); "
           "o.open(d+'/s/z%d.tif'%k,oiio.ImageSpec(512,300,1,'uint16'))\n"
           "  o.write_image(np.ascontiguousarray(a.reshape(300,512,1))); o.close()\n";
    auto r = testsupport::run(py + " " + dir + "/make.py");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    for (const std::string variant : {"plain", "values"}) {
        SCOPED_TRACE(variant);
        ConvertOptions o;
        o.read.spacing = openvdb::Vec3d(0.5, 0.5, 3.0);
        o.read.origin = openvdb::Vec3d(1, 2, 3);
        if (variant == "values") {
            o.values.rescale = std::make_pair(0.5, 1.0);
            o.values.threshold = std::make_pair(50.0, 400.0);
            o.background = -1.0f;
        }
        Recorder rec;
        const ConvertResult a = convertToVdb(dir + "/s", dir + "/out.vdb", o, &rec);
        ASSERT_FALSE(rec.names.empty());
        EXPECT_EQ(rec.names[0], "streaming " + dir + "/s");
        DenseVolume vol = readVolume(dir + "/s", o.read);
        EXPECT_EQ(a.dims, (std::array<std::size_t, 3>{{512, 300, 40}}));
        EXPECT_EQ(a.sourceType, "u16");
        GridOptions go = o.grid;
        go.background = o.background.value_or(0.0f);
        applyValueOptions(vol, o.values, go.background);
        const openvdb::FloatGrid::Ptr ref = gridFromDense(vol, go);
        const openvdb::FloatGrid::Ptr got = grid(dir + "/out.vdb");
        EXPECT_EQ(got->transform(), ref->transform());
        EXPECT_GT(a.activeVoxels, 100000u);
        EXPECT_EQ(a.activeVoxels, ref->activeVoxelCount());
        auto acc = ref->getConstAccessor();
        for (auto it = got->cbeginValueOn(); it; ++it) {
            ASSERT_TRUE(acc.isValueOn(it.getCoord())) << it.getCoord();
            ASSERT_EQ(*it, acc.getValue(it.getCoord())) << it.getCoord();
        }
    }
}

TEST(Streaming, TiffResolutionTagsGiveTheSliceSpacingXY)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,OpenImageIO");
    const std::string dir = testsupport::tempDir("streaming_tiff_tags");
    std::ofstream(dir + "/make.py")
        << "import OpenImageIO as oiio, numpy as np\n"
           "d='"
        << dir
        << "'\n"
           "for name,unit in [('cm.tif','cm'),('none.tif','none'),('bare.tif','')]:\n"
           "  s=oiio.ImageSpec(6,5,1,'uint8')\n"
           "  if unit: s.attribute('XResolution',40.0); s.attribute('YResolution',40.0); "
           "s.attribute('ResolutionUnit',unit)\n"
           "  o=oiio.ImageOutput.create('x.tif'); o.open(d+'/'+name,s); "
           "o.write_image(np.full((5,6,1),7,'uint8')); o.close()\n";
    auto r = testsupport::run(py + " " + dir + "/make.py");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    ReadOptions o;
    o.sliceSpacing = 2.5;
    const DenseVolume v = readVolume(dir + "/cm.tif", o);
    EXPECT_DOUBLE_EQ(v.geometry.spacing[0], 0.25); // 40 pixels per cm
    EXPECT_DOUBLE_EQ(v.geometry.spacing[1], 0.25);
    EXPECT_DOUBLE_EQ(v.geometry.spacing[2], 2.5);
    EXPECT_EQ(v.units, "mm");
    ConvertOptions c;
    c.read = o;
    convertToVdb(dir + "/cm.tif", dir + "/cm.vdb", c);
    EXPECT_EQ(grid(dir + "/cm.vdb")->transform(), *makeTransform(v.geometry));
    EXPECT_EQ(readVdbFile(dir + "/cm.vdb").metadata->metaValue<std::string>(filemeta::kUnits),
              "mm");
    for (const char* name : {"none.tif", "bare.tif"}) {
        const std::string msg = testsupport::errorOf([&] { readVolume(dir + "/" + name, o); });
        EXPECT_TRUE(testsupport::contains(msg, "no resolution tags")) << msg;
        EXPECT_TRUE(testsupport::contains(
            testsupport::errorOf([&] { convertToVdb(dir + "/" + name, dir + "/x.vdb", c); }),
            "no resolution tags"));
    }
    EXPECT_FALSE(testsupport::exists(dir + "/x.vdb"));
    o.spacing = openvdb::Vec3d(1, 2, 3); // three values: the tags are ignored
    o.sliceSpacing.reset();
    const DenseVolume w = readVolume(dir + "/cm.tif", o);
    EXPECT_DOUBLE_EQ(w.geometry.spacing[0], 1.0);
    EXPECT_TRUE(w.units.empty());
    const std::string msg =
        testsupport::errorOf([&] { readVolume(dir + "/none.tif", ReadOptions()); });
    EXPECT_TRUE(testsupport::contains(msg, "--spacing SZ")) << msg;
}

// HDF5 datasets stream in hyperslabs of the same slabs: the grid equals the in-memory conversion of
// the same samples (as .npy), chunked + gzip and [x][y][z] layouts included.
TEST(Streaming, Hdf5HyperslabsEqualTheInMemoryConversion)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,h5py");
    const std::string dir = testsupport::tempDir("streaming_hdf5");
    writeBoth(dir + "/v.raw", dir + "/v.npy", -1);
    std::ofstream(dir + "/make.py")
        << "import numpy as np, h5py\n"
           "a = np.fromfile('"
        << dir << "/v.raw', dtype='<f4').reshape(" << NZ << ", " << NY << ", " << NX
        << ")\n"
           "with h5py.File('"
        << dir
        << "/zyx.h5', 'w') as f:\n"
           "    f.create_dataset('ct', data=a.astype('i2'), chunks=(32, 64, 64), "
           "compression='gzip')\n"
           "    f['ct'].attrs['spacing'] = [2.0, 1.0, 0.5]\n"
           "with h5py.File('"
        << dir
        << "/xyz.h5', 'w') as f:\n"
           "    f.create_dataset('ct', data=a.transpose(2, 1, 0).copy(), chunks=(64, 64, 50))\n";
    const auto r = testsupport::run(py + " " + dir + "/make.py");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    for (const std::string variant : {"zyx.h5", "xyz.h5"}) {
        SCOPED_TRACE(variant);
        ConvertOptions o;
        o.values.threshold = std::make_pair(20.0, 150.0);
        if (variant == "xyz.h5") o.read.axes = Axes::XYZ;
        Recorder rec;
        const ConvertResult a = convertToVdb(dir + "/" + variant, dir + "/h5.vdb", o, &rec);
        ASSERT_FALSE(rec.names.empty());
        EXPECT_EQ(rec.names[0], "streaming " + dir + "/" + variant);
        ConvertOptions n;
        n.values.threshold = o.values.threshold;
        n.read.spacing =
            variant == "zyx.h5" ? openvdb::Vec3d(0.5, 1.0, 2.0) : openvdb::Vec3d(1, 1, 1);
        const ConvertResult b = convertToVdb(dir + "/v.npy", dir + "/npy.vdb", n);
        EXPECT_EQ(a.dims, b.dims);
        EXPECT_EQ(a.sourceFormat, "hdf5");
        EXPECT_EQ(a.sourceType, variant == "zyx.h5" ? "i16" : "f32");
        EXPECT_EQ(a.minValue, b.minValue);
        EXPECT_EQ(a.maxValue, b.maxValue);
        EXPECT_GT(a.activeVoxels, 100000u);
        EXPECT_EQ(a.activeVoxels, b.activeVoxels);
        const openvdb::FloatGrid::Ptr got = grid(dir + "/h5.vdb"), ref = grid(dir + "/npy.vdb");
        EXPECT_EQ(got->transform(), ref->transform());
        EXPECT_EQ(got->background(), ref->background());
        auto acc = ref->getConstAccessor();
        for (auto it = got->cbeginValueOn(); it; ++it) {
            ASSERT_TRUE(acc.isValueOn(it.getCoord())) << it.getCoord();
            ASSERT_EQ(*it, acc.getValue(it.getCoord())) << it.getCoord();
        }
        EXPECT_EQ(
            readVdbFile(dir + "/h5.vdb").metadata->metaValue<std::string>(filemeta::kSourceFormat),
            "hdf5");
    }
}
