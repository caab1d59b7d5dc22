// VTK ImageData (.vti) reader: the fixtures of tests/data/vti, written by VTK's
// vtkXMLImageDataWriter (tools/make_vti_fixtures.py) in every encoding, compared with what VTK's
// own reader got from them (expected.txt: the values and the world positions of the corner points);
// selection and refusals.
#include <splinevdb/read/VolumeReader.h>
#include <splinevdb/read/VtkImageReader.h>
#include <splinevdb/util/Error.h>

#include "../src/read/ArrayDecode.h"
#include "TestSupport.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

using namespace splinevdb;
using testsupport::contains;
using testsupport::errorOf;

namespace {

std::string fixture(const std::string& name) { return testsupport::testDataDir() + "/vti/" + name; }

/// One record of expected.txt.
struct Expected {
    std::string file, array, type;
    unsigned component = 0;
    std::array<std::size_t, 3> dims{};
    std::vector<std::pair<std::array<int, 3>, openvdb::Vec3d>> corners;
    std::vector<float> values;
};

/// An expected value as a float, converted from its exact text as the reader converts the file's
/// type.
float valueOf(const std::string& tok, const std::string& type)
{
    if (type[0] == 'f') return float(std::strtod(tok.c_str(), nullptr));
    if (type[0] == 'u') return float(std::strtoull(tok.c_str(), nullptr, 10));
    return float(std::strtoll(tok.c_str(), nullptr, 10));
}

std::vector<Expected> loadExpected()
{
    std::vector<Expected> out;
    Expected e;
    for (const std::string& line : testsupport::dataLines(fixture("expected.txt"))) {
        std::istringstream in(line);
        std::string key;
        in >> key;
        if (key == "file") {
            e = Expected{};
            std::string w;
            in >> e.file >> w >> e.array >> w >> e.component >> w >> e.dims[0] >> e.dims[1]
                >> e.dims[2] >> w >> e.type;
        } else if (key == "world") {
            std::array<int, 3> ijk{};
            openvdb::Vec3d p;
            in >> ijk[0] >> ijk[1] >> ijk[2] >> p[0] >> p[1] >> p[2];
            e.corners.emplace_back(ijk, p);
        } else if (key == "values") {
            std::string tok;
            while (in >> tok) e.values.push_back(valueOf(tok, e.type));
        } else if (key == "end") {
            out.push_back(e);
        }
    }
    return out;
}

/// splinevdb's name of numpy's type string ("f4" -> "f32", "i2" -> "i16", "u1" -> "u8").
std::string shortType(const std::string& np)
{
    return np.substr(0, 1) + std::to_string(8 * std::stoi(np.substr(1)));
}

void expectMatches(const DenseVolume& v, const Expected& e)
{
    ASSERT_EQ(v.dims, e.dims);
    EXPECT_EQ(v.sourceFormat, "vti");
    EXPECT_EQ(v.sourceType, shortType(e.type));
    EXPECT_EQ(v.space, "");
    ASSERT_EQ(v.values.size(), e.values.size());
    for (std::size_t n = 0; n < e.values.size(); ++n)
        ASSERT_EQ(v.values[n], e.values[n]) << "sample " << n;
    const auto xf = makeTransform(v.geometry);
    for (const auto& [ijk, world] : e.corners) {
        const openvdb::Vec3d got = xf->indexToWorld(openvdb::Vec3d(ijk[0], ijk[1], ijk[2]));
        for (int a = 0; a < 3; ++a)
            EXPECT_NEAR(got[a], world[a], 1e-12 * (1 + std::abs(world[a])))
                << "corner " << ijk[0] << "," << ijk[1] << "," << ijk[2];
    }
}

} // namespace

TEST(VtkImageReader, EveryEncodingReadsWhatVtkReads)
{
    const std::vector<Expected> all = loadExpected();
    ASSERT_GE(all.size(), 19u);
    std::size_t rotated = 0;
    for (const Expected& e : all) {
        SCOPED_TRACE(e.file + " " + e.array);
        VtiOptions o;
        if (e.file == "multi.vti") {
            o.array = e.array;
            if (e.array == "velocity") o.component = e.component;
        }
        const DenseVolume v = readVti(fixture(e.file), o);
        expectMatches(v, e);
        if (!v.geometry.direction.eq(openvdb::Mat3d::identity())) ++rotated;
    }
    EXPECT_GE(rotated, 17u) << "the fixtures are meant to have a non-identity Direction";
}

TEST(VtkImageReader, ExtentLowerCornerAndDirectionPlaceVoxelZero)
{
    // Origin (1.5,-2,3.25), Spacing (0.5,1.25,2), extent from (2,-1,3): voxel (0,0,0) is the point
    // VTK indexes (2,-1,3), at Origin + Direction * (1, -1.25, 6).
    const DenseVolume v = readVti(fixture("binary_i16.vti"));
    const openvdb::Mat3d& d = v.geometry.direction;
    const openvdb::Vec3d expect = openvdb::Vec3d(1.5, -2, 3.25) + d * openvdb::Vec3d(1, -1.25, 6);
    EXPECT_TRUE(v.geometry.origin.eq(expect, 1e-12)) << v.geometry.origin << " vs " << expect;
    EXPECT_TRUE(v.geometry.spacing.eq(openvdb::Vec3d(0.5, 1.25, 2)));
    // Row-major in the file: the first row is the first three numbers of Direction.
    EXPECT_NEAR(d(0, 1), -0.4340488298882199, 1e-15);
    EXPECT_NEAR(d(1, 0), 0.4857196743770794, 1e-15);
}

TEST(VtkImageReader, ReadVolumeDetectsTheFormatByNameAndContent)
{
    const Expected e = loadExpected()[0];
    ReadOptions r;
    DenseVolume v = readVolume(fixture(e.file), r);
    expectMatches(v, e);
    EXPECT_EQ(volumeFormat(fixture(e.file), ""), "vti");
    const std::string dir = testsupport::tempDir("vti_magic");
    std::filesystem::copy_file(fixture(e.file), dir + "/volume.xml",
                               std::filesystem::copy_options::overwrite_existing);
    EXPECT_EQ(volumeFormat(dir + "/volume.xml", ""), "vti");
    EXPECT_EQ(volumeFormat(dir + "/volume.xml", "vti"), "vti");
    // The world convention: VTK states none, so ras and lps keep the file's coordinates.
    r.world = WorldConvention::Lps;
    v = readVolume(dir + "/volume.xml", r);
    expectMatches(v, e);
}

TEST(VtkImageReader, StreamsOnlyUncompressedRawAppendedScalars)
{
    std::optional<detail::RawPayload> p;
    DenseVolume meta = detail::readVtiHeader(fixture("plain_raw_f32.vti"), {}, p);
    ASSERT_TRUE(p.has_value());
    EXPECT_EQ(p->type, ScalarType::F32);
    EXPECT_EQ(p->endian, Endian::Little);
    EXPECT_TRUE(meta.values.empty());
    // The bytes at the payload's offset are the samples VTK reads.
    const Expected e = loadExpected()[16];
    ASSERT_EQ(e.file, "plain_raw_f32.vti");
    std::ifstream in(p->file, std::ios::binary);
    in.seekg(std::streamoff(p->offset));
    std::vector<float> got(e.values.size());
    in.read(reinterpret_cast<char*>(got.data()), std::streamsize(got.size() * 4));
    EXPECT_EQ(got, e.values);

    meta = detail::readVtiHeader(fixture("be_raw_f32_h64.vti"), {}, p);
    ASSERT_TRUE(p.has_value());
    EXPECT_EQ(p->endian, Endian::Big);
    for (const char* name :
         {"raw_i32_zlib.vti", "base64_u16.vti", "binary_i16.vti", "ascii_f32.vti"}) {
        detail::readVtiHeader(fixture(name), {}, p);
        EXPECT_FALSE(p.has_value()) << name;
    }
}

TEST(VtkImageReader, SeveralArraysNeedANameAndComponentsAChannel)
{
    const std::string multi = fixture("multi.vti");
    std::string e = errorOf([&] { readVti(multi); });
    EXPECT_TRUE(contains(e, "multi.vti: has 3 point data arrays: density (Float32), temperature "
                            "(Int16), velocity (Float32, 3 components): expected --array NAME"))
        << e;
    VtiOptions o;
    o.array = "velocity";
    e = errorOf([&] { readVti(multi, o); });
    EXPECT_TRUE(contains(
        e, "velocity has 3 components per point: expected --channel N to pick one, 0 <= N < 3"))
        << e;
    o.component = 3;
    e = errorOf([&] { readVti(multi, o); });
    EXPECT_TRUE(contains(e, "component 3 is out of range")) << e;
    o.array = "density";
    o.component = 0;
    e = errorOf([&] { readVti(multi, o); });
    EXPECT_TRUE(contains(e, "--channel applies to multi-component arrays only")) << e;
    o.array = "pressure";
    o.component.reset();
    e = errorOf([&] { readVti(multi, o); });
    EXPECT_TRUE(contains(e, "array pressure is cell data")) << e;
    EXPECT_TRUE(contains(e, "vtkCellDataToPointData")) << e;
    o.array = "nothere";
    e = errorOf([&] { readVti(multi, o); });
    EXPECT_TRUE(
        contains(e, "has no point data array named nothere: expected one of density (Float32)"))
        << e;
    e = errorOf([&] { readVti(fixture("cells_only.vti")); });
    EXPECT_TRUE(contains(e, "holds cell data only (pressure (Float32))")) << e;

    const std::vector<VtiArrayInfo> list = listVtiArrays(multi);
    ASSERT_EQ(list.size(), 4u);
    EXPECT_EQ(list[2].name, "velocity");
    EXPECT_EQ(list[2].components, 3u);
    EXPECT_EQ(list[3].name, "pressure");
    EXPECT_FALSE(list[3].pointData);
    EXPECT_EQ(list[0].format, "appended");

    // Through readVolume: --array and --channel carry the selection, --frame is refused.
    ReadOptions r;
    r.array = "velocity";
    r.select.channel = 2;
    const DenseVolume v = readVolume(multi, r);
    r.array = "density";
    r.select.channel.reset();
    const DenseVolume d = readVolume(multi, r);
    ASSERT_EQ(v.values.size(), d.values.size());
    for (std::size_t n = 0; n < v.values.size(); ++n)
        ASSERT_EQ(v.values[n], -d.values[n]); // the generator's third component
    r.select.frame = 0;
    e = errorOf([&] { readVolume(multi, r); });
    EXPECT_TRUE(contains(e, "--frame does not apply to .vti files")) << e;
}

TEST(VtkImageReader, BadFilesNameTheProblem)
{
    const std::string dir = testsupport::tempDir("vti_bad");
    const std::string ok = testsupport::readFile(fixture("binary_i16.vti"));
    auto put = [&](const std::string& name, const std::string& bytes) {
        std::ofstream(dir + "/" + name, std::ios::binary) << bytes;
        return dir + "/" + name;
    };
    auto replaced = [&](std::string s, const std::string& from, const std::string& to) {
        const std::size_t at = s.find(from);
        EXPECT_NE(at, std::string::npos) << from;
        return s.replace(at, from.size(), to);
    };
    struct Case {
        const char* name;
        std::string bytes;
        const char* message;
    };
    const Case cases[] = {
        {"cut.vti", ok.substr(0, ok.size() / 2), "not well-formed XML"},
        {"poly.vti", replaced(ok, "type=\"ImageData\"", "type=\"PolyData\""),
         "type PolyData: expected type=\"ImageData\""},
        {"extent.vti", replaced(ok, "WholeExtent=\"2 6", "WholeExtent=\"6 2"),
         "WholeExtent=\"6 2 -1 2 3 5\": expected whole numbers"},
        {"extent_text.vti", replaced(ok, "WholeExtent=\"2 6", "WholeExtent=\"2 x"),
         "'x' is not a finite number"},
        {"piece.vti", replaced(ok, "<Piece Extent=\"2 6", "<Piece Extent=\"2 5"),
         "the piece's Extent differs from WholeExtent"},
        {"type.vti", replaced(ok, "type=\"Int16\"", "type=\"Int128\""),
         "type \"Int128\" is not supported"},
        {"format.vti", replaced(ok, "format=\"binary\"", "format=\"hex\""),
         "format=\"hex\": expected ascii, binary or appended"},
        {"byteorder.vti", replaced(ok, "byte_order=\"LittleEndian\"", "byte_order=\"Middle\""),
         "expected LittleEndian or BigEndian"},
        {"header.vti", replaced(ok, "header_type=\"UInt32\"", "header_type=\"UInt16\""),
         "expected UInt32 or UInt64"},
        {"lz4.vti",
         replaced(ok, "header_type=\"UInt32\"",
                  "header_type=\"UInt32\" compressor=\"vtkLZ4DataCompressor\""),
         "compressor=\"vtkLZ4DataCompressor\" is not supported"},
        {"components.vti",
         replaced(ok, "Name=\"density\"", "Name=\"density\" NumberOfComponents=\"0\""),
         "NumberOfComponents=\"0\""},
        {"base64.vti", replaced(ok, "eAAAAFDJ", "eAAA!FDJ"), "character '!'"},
        {"count.vti", replaced(ok, "eAAAAFDJ", "fAAAAFDJ"),
         "the header says 124 bytes, expected 120 for WholeExtent 5 x 4 x 3 x 1 Int16"},
        {"short.vti",
         replaced(replaced(ok, "WholeExtent=\"2 6 -1 2 3 5\"", "WholeExtent=\"2 6 -1 2 3 6\""),
                  "Extent=\"2 6 -1 2 3 5\"", "Extent=\"2 6 -1 2 3 6\""),
         "the header says 120 bytes, expected 160"},
        {"noarray.vti",
         "<VTKFile type=\"ImageData\"><ImageData WholeExtent=\"0 1 0 1 0 1\"><Piece Extent=\"0 1 0 "
         "1 0 1\"><PointData/></Piece></ImageData></VTKFile>",
         "holds no point data array"},
        {"nopiece.vti",
         "<VTKFile type=\"ImageData\"><ImageData WholeExtent=\"0 1 0 1 0 "
         "1\"></ImageData></VTKFile>",
         "has no <Piece>"},
        {"noimage.vti", "<VTKFile type=\"ImageData\"></VTKFile>", "has no <ImageData>"},
        {"notxml.vti", "hello", "not well-formed XML"},
        {"root.vti", "<Other/>", "the root element is <Other>: expected <VTKFile>"},
        {"pieces.vti",
         "<VTKFile type=\"ImageData\"><ImageData WholeExtent=\"0 1 0 1 0 1\"><Piece Extent=\"0 1 0 "
         "1 0 0\"/><Piece Extent=\"0 1 0 1 1 1\"/></ImageData></VTKFile>",
         "has 2 pieces: expected one"},
        {"ascii_short.vti",
         "<VTKFile type=\"ImageData\"><ImageData WholeExtent=\"0 1 0 1 0 1\"><Piece Extent=\"0 1 0 "
         "1 0 1\"><PointData>"
         "<DataArray type=\"Float32\" Name=\"a\" format=\"ascii\">1 2 3 4 5 6 7 8 9 10 11 "
         "12</DataArray></PointData></Piece></ImageData></VTKFile>",
         "the ascii data hold more than the 8 numbers"},
        {"ascii_word.vti",
         "<VTKFile type=\"ImageData\"><ImageData WholeExtent=\"0 1 0 1 0 1\"><Piece Extent=\"0 1 0 "
         "1 0 1\"><PointData>"
         "<DataArray type=\"Float32\" Name=\"a\" format=\"ascii\">1 2 3 4 five 6 7 8 "
         "9</DataArray></PointData></Piece></ImageData></VTKFile>",
         "ascii value 4 'five"},
        {"ascii_claims_billions.vti",
         "<VTKFile type=\"ImageData\"><ImageData WholeExtent=\"0 999 0 999 0 99\"><Piece "
         "Extent=\"0 999 0 999 0 99\"><PointData>"
         "<DataArray type=\"Float32\" Name=\"a\" format=\"ascii\">1 2 "
         "3</DataArray></PointData></Piece></ImageData></VTKFile>",
         "cannot hold"},
        {"appended_missing.vti",
         "<VTKFile type=\"ImageData\"><ImageData WholeExtent=\"0 1 0 1 0 1\"><Piece Extent=\"0 1 0 "
         "1 0 1\"><PointData>"
         "<DataArray type=\"Float32\" Name=\"a\" format=\"appended\" "
         "offset=\"0\"/></PointData></Piece></ImageData></VTKFile>",
         "has no <AppendedData>"},
    };
    for (const Case& c : cases) {
        const std::string path = put(c.name, c.bytes);
        const std::string e = errorOf([&] { readVti(path); });
        EXPECT_TRUE(contains(e, path + ": ")) << c.name << ": " << e;
        EXPECT_TRUE(contains(e, c.message)) << c.name << ": " << e;
    }
}

TEST(VtkImageReader, AppendedAndCompressedSizesAreBoundedByTheFile)
{
    const std::string dir = testsupport::tempDir("vti_bounds");
    const std::string raw = testsupport::readFile(fixture("raw_i32_zlib.vti"));
    const std::size_t us = raw.find('_', raw.find("<AppendedData"));
    ASSERT_NE(us, std::string::npos);
    auto write = [&](const std::string& name, const std::string& bytes) {
        std::ofstream(dir + "/" + name, std::ios::binary) << bytes;
        return dir + "/" + name;
    };
    auto word = [](std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
    // A compression header claiming 2^31 blocks: refused before the block size list is allocated.
    std::string s =
        raw.substr(0, us + 1) + word(0x7fffffff) + word(96) + word(16) + raw.substr(us + 13);
    std::string e = errorOf([&] { readVti(write("blocks.vti", s)); });
    EXPECT_TRUE(contains(e, "does not add up")) << e;
    // Consistent with a 4 GB extent but its few bytes of deflate data cannot hold that.
    std::string big = raw;
    for (const char* key : {"WholeExtent=\"2 6 -1 2 3 5\"", "Extent=\"2 6 -1 2 3 5\""}) {
        const std::size_t at = big.find(key);
        ASSERT_NE(at, std::string::npos);
        big.replace(at, std::strlen(key),
                    std::string(key).replace(std::string(key).find("2 6 -1 2 3 5"), 12,
                                             "0 1023 0 1023 0 1023"));
    }
    const std::size_t bus = big.find('_', big.find("<AppendedData"));
    s = big.substr(0, bus + 1) + word(4096) + word(1 << 20) + word(0);
    for (int b = 0; b < 4096; ++b) s += word(8);
    s += std::string(64, 'x');
    e = errorOf([&] { readVti(write("deflate.vti", s)); });
    EXPECT_TRUE(contains(e, "more than the")) << e;
    s = big.substr(0, bus + 1) + word(4096) + word(1 << 20) + word(0);
    for (int b = 0; b < 4096; ++b) s += word(1);
    s += std::string(4096, 'x');
    e = errorOf([&] { readVti(write("deflate2.vti", s)); });
    EXPECT_TRUE(contains(e, "expand to at most")) << e;
    // An offset past the end of the appended data.
    s = raw;
    const std::size_t off = s.find("offset=\"0\"");
    ASSERT_NE(off, std::string::npos);
    s.replace(off, 10, "offset=\"99999999999\"");
    e = errorOf([&] { readVti(write("offset.vti", s)); });
    EXPECT_TRUE(contains(e, "lies beyond the end of the appended data")) << e;
    // Cut inside the blocks.
    e = errorOf([&] { readVti(write("cut.vti", raw.substr(0, us + 40))); });
    EXPECT_TRUE(contains(e, "truncated")) << e;
}
