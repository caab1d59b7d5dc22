// The bad-input catalogue: malformed inputs of every format, generated here, each run
// through the CLI. Each must give a non-zero exit (not a signal, not the 20 s `timeout`), a single
// "splinevdb: ..." line on stderr naming the file, no output file, and an existing output
// untouched.
//
// Cases already covered elsewhere are not repeated here:
//   tests/cli/test_cli.cpp            Cli.BadInputsFailCleanly (truncated raw, raw dims
//                                     overflowing, missing file, unknown --type, info of a non-VDB,
//                                     write failures)
//   tests/cli/test_convert_formats.cpp ConvertFormats.BadInputsFailCleanly (truncated NRRD, MHA
//                                     lying about its size, MHA garbage line, huge NRRD, 4-D MHA,
//                                     zeroed NIfTI)
//   tests/read/test_npy.cpp           NpyReader.RejectsWithClearMessages (library-level .npy
//                                     errors)
//   tests/read/test_medical.cpp       Nrrd.BadInputsNameTheFile,
//                                     Tiff.SlicesOfDifferentSizesAreRefused
//   tests/write/test_grid_file.cpp    GridFile.ReadErrorsNameTheFile
//   tests/march/test_render_cli.cpp   RenderCli.BadInputsFailWithOneLineAndNoOutput (junk .vdb, bad
//                                     options)
//   tests/read/test_medical.cpp       Dicom.SeriesSortedAlongTheNormalWithRescale (a DICOM slice of
//                                     another size, missing slices, gantry tilt; written with
//                                     pydicom),
//                                     Dicom.InconsistentSeriesNameTheSlices (another PixelSpacing,
//                                     a duplicate slice, series only in subdirectories)
// The points grid is written with OpenVDB's C++ points API (python3-openvdb cannot write point
// data).
#include "TestSupport.h"

#include <openvdb/openvdb.h>
#include <openvdb/io/Stream.h>
#include <openvdb/points/PointConversion.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/pipeline/GridInfo.h>
#include <splinevdb/pipeline/Convert.h>
#include <splinevdb/write/ImageWriter.h>

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <tuple>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <fstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using testsupport::contains;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }
std::string cli() { return "timeout 20 '" + testsupport::cliPath() + "'"; }

void put(const std::string& path, const std::string& bytes)
{
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::string floats(std::size_t n)
{
    std::string s(n * 4, '\0');
    for (std::size_t i = 0; i < n; ++i) {
        const float v = float(i);
        std::memcpy(&s[i * 4], &v, 4);
    }
    return s;
}

/// zlib (gzip = true: gzip wrapper) compression of @a data.
std::string deflate(const std::string& data, bool gzip)
{
    z_stream z{};
    EXPECT_EQ(deflateInit2(&z, 6, Z_DEFLATED, gzip ? 31 : 15, 8, Z_DEFAULT_STRATEGY), Z_OK);
    std::string out(deflateBound(&z, data.size()) + 64, '\0');
    z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
    z.avail_in = static_cast<uInt>(data.size());
    z.next_out = reinterpret_cast<Bytef*>(&out[0]);
    z.avail_out = static_cast<uInt>(out.size());
    EXPECT_EQ(deflate(&z, Z_FINISH), Z_STREAM_END);
    out.resize(z.total_out);
    deflateEnd(&z);
    return out;
}

std::string npy(const std::string& dict, const std::string& data,
                const std::string& magic = "\x93NUMPY\x01\x00")
{
    std::string h = dict;
    while ((magic.size() + 2 + h.size() + 1) % 64) h += ' ';
    h += '\n';
    std::string s = magic;
    s += char(h.size() & 0xff);
    s += char(h.size() >> 8);
    return s + h + data;
}

/// A NIfTI-1 single file (.nii): float32 volume nx*ny*nz, vox_offset 352, @a data after the header.
std::string nifti1(int nx, int ny, int nz, const std::string& data, float voxOffset = 352.0f,
                   std::int16_t datatype = 16, std::int16_t bitpix = 32)
{
    std::string h(352, '\0');
    auto i32 = [&](int off, std::int32_t v) { std::memcpy(&h[off], &v, 4); };
    auto i16 = [&](int off, std::int16_t v) { std::memcpy(&h[off], &v, 2); };
    auto f32 = [&](int off, float v) { std::memcpy(&h[off], &v, 4); };
    i32(0, 348);
    const std::int16_t dim[8] = {3, std::int16_t(nx), std::int16_t(ny), std::int16_t(nz), 1, 1, 1,
                                 1};
    for (int k = 0; k < 8; ++k) i16(40 + 2 * k, dim[k]);
    i16(70, datatype);
    i16(72, bitpix);
    for (int k = 0; k < 8; ++k) f32(76 + 4 * k, 1.0f);
    f32(108, voxOffset);
    f32(112, 1.0f);
    std::memcpy(&h[344], "n+1\0", 4);
    return h + data;
}

std::string mha(const std::string& dims, const std::string& extra, const std::string& data,
                const std::string& type = "MET_FLOAT", const std::string& dataFile = "LOCAL")
{
    return "ObjectType = Image\nNDims = 3\nDimSize = " + dims + "\n" + extra
           + "ElementType = " + type + "\nElementDataFile = " + dataFile + "\n" + data;
}

std::string nrrd(const std::string& sizes, const std::string& extra, const std::string& data,
                 const std::string& type = "float", const std::string& encoding = "raw")
{
    return "NRRD0004\ntype: " + type + "\ndimension: 3\nsizes: " + sizes + "\n" + extra
           + "endian: little\nencoding: " + encoding + "\n\n" + data;
}

/// @a s with the first @a from replaced by @a to.
std::string replaceOnce(std::string s, const std::string& from, const std::string& to)
{
    const std::size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return at == std::string::npos ? s : s.replace(at, from.size(), to);
}

/// A little-endian 32-bit word as bytes.
std::string u32(std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); }

/// A VTK ImageData file (.vti): one point data array "a" of @a type over @a extent, its data in
/// <AppendedData> (@a encoding) after the '_' marker; @a fileAttrs extend <VTKFile>, @a arrayAttrs
/// the <DataArray>.
std::string vti(const std::string& extent, const std::string& appended,
                const std::string& fileAttrs = "", const std::string& arrayAttrs = "",
                const std::string& type = "Float32", const std::string& encoding = "raw")
{
    return "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" "
           "byte_order=\"LittleEndian\" header_type=\"UInt32\""
           + fileAttrs + ">\n<ImageData WholeExtent=\"" + extent
           + "\" Origin=\"0 0 0\" Spacing=\"1 1 1\">\n<Piece Extent=\"" + extent
           + "\">\n<PointData>\n<DataArray type=\"" + type
           + "\" Name=\"a\" format=\"appended\" offset=\"0\"" + arrayAttrs
           + "/>\n</PointData>\n</Piece>\n</ImageData>\n<AppendedData encoding=\"" + encoding
           + "\">\n_" + appended + "\n</AppendedData>\n</VTKFile>\n";
}

/// Runs @a command (whose input is @a file) and checks the failure contract; @a out is the output
/// it would write ("" for commands that write none).
void expectCleanFailure(const std::string& command, const std::string& file, const std::string& out)
{
    SCOPED_TRACE(command);
    const auto r = testsupport::run(command);
    EXPECT_NE(r.exitCode, 0) << r.err;
    EXPECT_NE(r.exitCode, 124) << "took more than 20 s";
    EXPECT_LT(r.exitCode, 124) << "killed by a signal or crashed: " << r.err;
    EXPECT_EQ(r.err.rfind("splinevdb: ", 0), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_TRUE(contains(r.err, fs::path(file).filename().string()))
        << "error does not name the file: " << r.err;
    if (!out.empty()) {
        EXPECT_FALSE(testsupport::exists(out)) << "an output was written";
    }
}

/// A small valid .vdb made by the CLI from a raw ramp (float grid "density").
std::string validVdb(const std::string& dir)
{
    put(dir + "/ramp.raw", floats(8 * 8 * 8));
    const auto r = testsupport::run(cli() + " convert -q " + q(dir + "/ramp.raw") + " "
                                    + q(dir + "/valid.vdb") + " --dims 8,8,8 --type f32");
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return dir + "/valid.vdb";
}

/// Decodes standard base64 (no line breaks).
std::string base64(const std::string& text)
{
    static const std::string abc =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    unsigned bits = 0;
    int have = 0;
    for (char c : text) {
        if (c == '=') break;
        bits = (bits << 6) | unsigned(abc.find(c));
        have += 6;
        if (have >= 8) {
            have -= 8;
            out += char((bits >> have) & 0xFF);
        }
    }
    return out;
}

} // namespace

TEST(BadInputs, HeadersCannotAllocateMoreThanTheirCompressedDataHolds)
{
    // Each header claims gigabytes that its few bytes of deflate data cannot hold (deflate expands
    // at most 1032:1): refused before anything of that size is allocated. Peak memory is measured.
    const std::string dir = testsupport::tempDir("bad_inputs_deflate_bound");
    const std::vector<std::pair<std::string, std::string>> cases = {
        // 212 bytes found by fuzz_metaimage: DimSize 947217720 x 3 x 2 of MET_SHORT, zlib, 11.4 GB
        {"mha_zlib_claims_11GB.mha", base64("T2JqZWN0VHlwZSA9IEltYWdlCk5EaW1zID0gMwpEaW1TaXplID0gMD"
                                            "AwMDAwMDAwMDAwMDA5NDcyMTc3MjAgMyAyCkNvbXByZXNz"
                                            "ZWREYXRhID0gVHJ1ZQpFbGVtZW50VHlwZSA9IE1FVF9TSE9SVApNU0"
                                            "IgPSBGYWxzZQpFbGVtZW50RGF0YUZpbGUgPSBMT0NBTAp4"
                                            "nD0gRmFsc2UKRWxlbWVudAp4nAXBhQGAIAADsFkYgAEi/3/"
                                            "qxmA0O5ktgtVmd4iS7HSpPYrq1Xy6HxIoARU=")},
        {"mha_zlib_claims_4GB.mha",
         mha("1024 1024 1024", "CompressedData = True\n", deflate(floats(64), false))},
        {"nii_gz_claims_4GB.nii.gz", deflate(nifti1(1024, 1024, 1024, floats(64)), true)},
        // a consistent vtkZLibDataCompressor header (4096 blocks of 1 MiB) over 8 KB of blocks
        {"vti_zlib_claims_4GB.vti",
         [] {
             std::string h = u32(4096) + u32(1 << 20) + u32(0);
             for (int b = 0; b < 4096; ++b) h += u32(2);
             return vti("0 1023 0 1023 0 1023", h + std::string(8192, 'x'),
                        " compressor=\"vtkZLibDataCompressor\"");
         }()},
    };
    for (const auto& [name, bytes] : cases) {
        put(dir + "/" + name, bytes);
        const std::string out = dir + "/new.vdb";
        expectCleanFailure(cli() + " convert -q " + q(dir + "/" + name) + " " + q(out), name, out);
        const auto r = testsupport::run("/usr/bin/time -f 'peak %M KB' " + cli() + " convert -q "
                                        + q(dir + "/" + name) + " " + q(out));
        EXPECT_TRUE(contains(r.err, "expand to at most")) << name << ": " << r.err;
        const std::size_t at = r.err.rfind("peak ");
        ASSERT_NE(at, std::string::npos) << r.err;
        EXPECT_LT(std::stol(r.err.substr(at + 5)), 300000L)
            << name << " used more than 300 MB: " << r.err;
    }
}

TEST(BadInputs, VolumeFilesFailCleanlyThroughConvert)
{
    const std::string dir = testsupport::tempDir("bad_inputs_volumes");
    const std::string d24 = floats(24);
    const std::string u64max = "18446744073709551615";
    // each fits, the product overflows 64 bits
    const std::string big = "4294967296 4294967296 4294967296";
    struct Case {
        std::string name, bytes;
    };
    const std::string validNii = nifti1(4, 3, 2, d24);
    const std::vector<Case> cases = {
        // .npy
        {"npy_bad_magic.npy",
         "\x93NUMPX\x01\x00"
             + npy("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3, 4), }", d24)
                   .substr(8)},
        {"npy_header_cut.npy",
         npy("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3, 4), }", "").substr(0, 30)},
        {"npy_header_len_lies.npy",
         std::string("\x93NUMPY\x01\x00\xff\xff", 10) + "{'descr': '<f4'}"},
        {"npy_not_a_dict.npy", npy("garbage garbage", d24)},
        {"npy_unknown_dtype.npy",
         npy("{'descr': '<q7', 'fortran_order': False, 'shape': (2, 3, 4), }", d24)},
        {"npy_negative_shape.npy",
         npy("{'descr': '<f4', 'fortran_order': False, 'shape': (-2, 3, 4), }", d24)},
        {"npy_zero_shape.npy",
         npy("{'descr': '<f4', 'fortran_order': False, 'shape': (0, 3, 4), }", "")},
        {"npy_overflow_shape.npy", npy("{'descr': '<f4', 'fortran_order': False, 'shape': "
                                       "(4294967296, 4294967296, 4294967296), }",
                                       d24)},
        {"npy_huge_dim.npy",
         npy("{'descr': '<f4', 'fortran_order': False, 'shape': (" + u64max + "9, 3, 4), }", d24)},
        {"npy_data_cut.npy",
         npy("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3, 4), }", d24.substr(0, 10))},
        {"npy_version9.npy", npy("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3, 4), }",
                                 d24, std::string("\x93NUMPY\x09\x00", 8))},
        {"npy_empty.npy", ""},
        // .npz
        {"npz_not_zip.npz", "this is not a zip archive at all\n"},
        {"npz_local_header_only.npz",
         std::string("PK\x03\x04\x14\x00\x00\x00\x00\x00", 10) + std::string(40, '\x7f')},
        // NRRD
        {"nrrd_gzip_cut.nrrd",
         nrrd("4 3 2", "", deflate(d24, true).substr(0, 20), "float", "gzip")},
        {"nrrd_gzip_garbage.nrrd",
         nrrd("4 3 2", "", "\x1f\x8b\x08\x00garbage-not-deflate", "float", "gzip")},
        {"nrrd_garbage_line.nrrd", "NRRD0004\n@@@@ garbage line\x01\x02\ntype: float\ndimension: "
                                   "3\nsizes: 4 3 2\nencoding: raw\n\n"
                                       + d24},
        {"nrrd_unknown_type.nrrd", nrrd("4 3 2", "", d24, "quaternion")},
        {"nrrd_negative_size.nrrd", nrrd("-4 3 2", "", d24)},
        {"nrrd_zero_size.nrrd", nrrd("4 0 2", "", "")},
        {"nrrd_overflow.nrrd", nrrd(big, "", d24)},
        // found by fuzz_nrrd: teem allocated the voxels (13 GB) before noticing 8 bytes of data
        {"nrrd_ascii_claims_billions.nrrd",
         "NRRD0004\ntype: float\ndimension: 3\nsizes: 4 811884612 1\nencoding: ascii\n\n1 2 3 4\n"},
        {"nrrd_gzip_claims_gigabytes.nrrd",
         nrrd("1024 1024 1024", "", deflate(d24, true), "float", "gzip")},
        {"nrrd_missing_data_file.nhdr", "NRRD0004\ntype: float\ndimension: 3\nsizes: 4 3 "
                                        "2\nencoding: raw\ndata file: nothere.raw\n"},
        // MetaImage
        {"mha_zlib_cut.mha",
         mha("4 3 2", "CompressedData = True\n", deflate(d24, false).substr(0, 12))},
        {"mha_zlib_garbage.mha", mha("4 3 2", "CompressedData = True\n", "xx not zlib at all xx")},
        {"mha_compressed_size_lies.mha",
         mha("4 3 2", "CompressedData = True\nCompressedDataSize = 999999999\n",
             deflate(d24, false))},
        {"mha_unknown_type.mha", mha("4 3 2", "", d24, "MET_QUATERNION")},
        {"mha_negative_dims.mha", mha("-4 3 2", "", d24)},
        {"mha_zero_dims.mha", mha("4 0 2", "", "")},
        {"mha_overflow.mha", mha(big, "", d24)},
        {"mha_missing_data_file.mhd", mha("4 3 2", "", "", "MET_FLOAT", "nothere.raw")},
        {"mha_ndims_lies.mha",
         "NDims = 3\nDimSize = 4 3\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n" + d24},
        // a count far outside int is rejected before any cast to int
        {"mha_ndims_huge.mha",
         "NDims = 2.22222e+108\nDimSize = 4 3 2\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n"
             + d24},
        {"mha_channels_nan.mha", mha("4 3 2", "ElementNumberOfChannels = nan\n", d24)},
        {"mha_header_size_huge.mha", mha("4 3 2", "HeaderSize = 1e300\n", d24)},
        // NIfTI
        {"nii_vox_offset_huge.nii", nifti1(4, 3, 2, d24, 1.0e9f)},
        {"nii_vox_offset_negative.nii", nifti1(4, 3, 2, d24, -352.0f)},
        {"nii_vox_offset_nan.nii", nifti1(4, 3, 2, d24, std::numeric_limits<float>::quiet_NaN())},
        {"nii_data_cut.nii", nifti1(40, 30, 20, d24)},
        {"nii_negative_dim.nii", nifti1(-4, 3, 2, d24)},
        {"nii_zero_dim.nii", nifti1(4, 0, 2, d24)},
        {"nii_unknown_datatype.nii", nifti1(4, 3, 2, d24, 352.0f, 12345, 32)},
        {"nii_header_cut.nii", validNii.substr(0, 200)},
        {"nii_gz_cut.nii.gz", deflate(validNii, true).substr(0, 60)},
        // VTK ImageData
        {"vti_not_xml.vti", "<VTKFile this is not XML <<<"},
        {"vti_cut_in_header.vti", vti("0 3 0 2 0 1", u32(96) + d24).substr(0, 120)},
        {"vti_polydata.vti", "<VTKFile type=\"PolyData\"><PolyData/></VTKFile>"},
        {"vti_extent_inverted.vti", vti("3 0 0 2 0 1", u32(96) + d24)},
        {"vti_extent_overflow.vti", vti("0 2147483646 0 2147483646 0 2147483646", u32(96) + d24)},
        {"vti_extent_nan.vti", vti("0 nan 0 2 0 1", u32(96) + d24)},
        {"vti_raw_cut.vti", vti("0 3 0 2 0 1", u32(96) + d24.substr(0, 10))},
        {"vti_raw_count_lies.vti", vti("0 3 0 2 0 1", u32(1000000000) + d24)},
        {"vti_zlib_blocks_lie.vti", vti("0 3 0 2 0 1", u32(0x7fffffff) + u32(32) + u32(0) + d24,
                                        " compressor=\"vtkZLibDataCompressor\"")},
        {"vti_zlib_garbage.vti",
         vti("0 3 0 2 0 1", u32(1) + u32(96) + u32(0) + u32(20) + std::string(20, 'z'),
             " compressor=\"vtkZLibDataCompressor\"")},
        {"vti_zlib_cut.vti",
         vti("0 3 0 2 0 1", u32(1) + u32(96) + u32(0) + u32(40) + deflate(d24, false).substr(0, 10),
             " compressor=\"vtkZLibDataCompressor\"")},
        {"vti_zlib_sizes_cut.vti", vti("0 3 0 2 0 1", u32(3) + u32(32) + u32(0) + u32(9),
                                       " compressor=\"vtkZLibDataCompressor\"")},
        {"vti_lz4.vti", vti("0 3 0 2 0 1", u32(96) + d24, " compressor=\"vtkLZ4DataCompressor\"")},
        {"vti_base64_garbage.vti",
         vti("0 3 0 2 0 1", "@@@@ not base64 @@@@", "", "", "Float32", "base64")},
        {"vti_base64_cut.vti", vti("0 3 0 2 0 1", "YAAAAAAAgD8AAA", "", "", "Float32", "base64")},
        {"vti_offset_beyond.vti", replaceOnce(vti("0 3 0 2 0 1", u32(96) + d24), "offset=\"0\"",
                                              "offset=\"18446744073709551615\"")},
        {"vti_unknown_type.vti", vti("0 3 0 2 0 1", u32(96) + d24, "", "", "Float16")},
        {"vti_components_huge.vti",
         vti("0 3 0 2 0 1", u32(96) + d24, "", " NumberOfComponents=\"99999999999\"")},
        {"vti_components_no_channel.vti",
         vti("0 1 0 2 0 1", u32(96) + d24, "", " NumberOfComponents=\"2\"")},
        {"vti_cell_data_only.vti",
         "<VTKFile type=\"ImageData\"><ImageData WholeExtent=\"0 1 0 1 0 1\"><Piece Extent=\"0 1 0 "
         "1 0 1\"><CellData>"
         "<DataArray type=\"Float32\" Name=\"p\" "
         "format=\"ascii\">1</DataArray></CellData></Piece></ImageData></VTKFile>"},
        {"vti_two_pieces.vti",
         "<VTKFile type=\"ImageData\"><ImageData WholeExtent=\"0 1 0 1 0 1\"><Piece Extent=\"0 1 0 "
         "1 0 0\"/><Piece Extent=\"0 1 0 1 1 1\"/></ImageData></VTKFile>"},
        {"vti_no_underscore.vti", replaceOnce(vti("0 3 0 2 0 1", u32(96) + d24), "\n_", "\nx")},
    };
    put(dir + "/keep.vdb", "existing");
    for (const Case& c : cases) {
        SCOPED_TRACE(c.name);
        std::remove((dir + "/new.vdb").c_str());
        put(dir + "/" + c.name, c.bytes);
        const std::string in = q(dir + "/" + c.name);
        expectCleanFailure(cli() + " convert -q " + in + " " + q(dir + "/new.vdb"), c.name,
                           dir + "/new.vdb");
        const auto r = testsupport::run(cli() + " convert -q " + in + " " + q(dir + "/keep.vdb"));
        EXPECT_NE(r.exitCode, 0);
        EXPECT_EQ(testsupport::readFile(dir + "/keep.vdb"), "existing")
            << "an existing output was changed";
    }
    for (const auto& e : fs::directory_iterator(dir))
        EXPECT_FALSE(contains(e.path().filename().string(), ".tmp-"))
            << "temporary file left: " << e.path();
}

TEST(BadInputs, NpzCutShort)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy");
    const std::string dir = testsupport::tempDir("bad_inputs_npz");
    const auto r =
        testsupport::run(py + " -c \"import numpy as np; np.savez_compressed('" + dir
                         + "/ok.npz', vol=np.arange(4096, dtype='<f4').reshape(16,16,16))\"");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const std::string ok = testsupport::readFile(dir + "/ok.npz");
    ASSERT_GT(ok.size(), 200u);
    // cut in the deflate stream (central directory gone) and just before the end record
    std::string bad = ok;
    bad[60] ^= 0x55;
    bad[61] ^= 0x55;
    bad[62] ^= 0x55; // a corrupted deflate stream, directory intact
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"npz_cut_in_data.npz", ok.substr(0, ok.size() / 2)},
        {"npz_cut_in_directory.npz", ok.substr(0, ok.size() - 10)},
        {"npz_corrupt_deflate.npz", bad},
    };
    for (const auto& [name, bytes] : cases) {
        put(dir + "/" + name, bytes);
        expectCleanFailure(cli() + " convert -q " + q(dir + "/" + name) + " " + q(dir + "/new.vdb"),
                           name, dir + "/new.vdb");
    }
}

TEST(BadInputs, VdbFilesFailCleanlyThroughInfoAndRender)
{
    const std::string dir = testsupport::tempDir("bad_inputs_vdb");
    const std::string ok = testsupport::readFile(validVdb(dir));
    ASSERT_GT(ok.size(), 100u);
    std::vector<std::pair<std::string, std::string>> cases = {
        {"vdb_cut_half.vdb", ok.substr(0, ok.size() / 2)},
        {"vdb_cut_header.vdb", ok.substr(0, 20)},
        {"vdb_cut_last_bytes.vdb", ok.substr(0, ok.size() - 8)},
        {"vdb_empty.vdb", ""},
    };
    std::string flipped = ok;
    for (std::size_t i = ok.size() / 3; i < ok.size() / 3 + 16; ++i) flipped[i] = char(0xff);
    cases.push_back({"vdb_corrupt_middle.vdb", flipped});
    // Found by fuzz_vdb: file version 0 sent OpenVDB through legacy layouts (20 GB, 80 s); a
    // version from the future; a grid metadata string claiming 4 GiB.
    auto withVersion = [&](std::uint32_t v) {
        std::string b = ok;
        std::memcpy(&b[8], &v, 4);
        return b;
    };
    cases.push_back({"vdb_version_0.vdb", withVersion(0)});
    cases.push_back({"vdb_version_future.vdb", withVersion(4233511936u)});
    {
        // The first grid's metadata starts at its gridPos: count (int32), then the first name's
        // length.
        std::string b = ok;
        // first grid metadata name, preceded by its uint32 length
        const std::size_t name = b.find("class");
        ASSERT_NE(name, std::string::npos);
        const std::uint32_t huge = 0xfffffff0u;
        std::memcpy(&b[name - 4], &huge, 4);
        cases.push_back({"vdb_grid_meta_string_huge.vdb", b});
    }
    {
        // Found by fuzz_vdb: a vec3i retyped vec2i; OpenVDB reads 8 of the 12 declared bytes and
        // the rest of the stream misaligned (1.7 GB strings, 5 GB and 19 s for a 19 KB file).
        std::string b = ok;
        const std::size_t t = b.find("vec3i");
        ASSERT_NE(t, std::string::npos);
        b[t + 3] = '2';
        cases.push_back({"vdb_meta_type_confused.vdb", b});
    }
    {
        // Found by fuzz_vdb: a voxel block that claims to be stored uncompressed (negative size)
        // with more bytes than its node holds; OpenVDB 10's bloscFromStream copied them past the
        // node's buffer (a heap overflow that aborted the CLI). A blosc block: int64 size n, then
        // blosc's header, whose cbytes (at +12 of the header) equals n.
        std::string b = ok;
        std::size_t at = std::string::npos;
        for (std::size_t p = 0; p + 24 <= b.size() && at == std::string::npos; ++p) {
            std::int64_t n;
            std::uint32_t cbytes;
            std::memcpy(&n, &b[p], 8);
            std::memcpy(&cbytes, &b[p + 20], 4);
            if (n >= 16 && n < 100000 && b[p + 8] == 2 && cbytes == n) at = p;
        }
        ASSERT_NE(at, std::string::npos) << "no blosc block in the valid file";
        const std::int64_t lie = -(std::int64_t(1) << 20);
        std::memcpy(&b[at], &lie, 8);
        cases.push_back({"vdb_block_size_lie.vdb", b});
    }
    for (const auto& [name, bytes] : cases) {
        put(dir + "/" + name, bytes);
        const std::string in = q(dir + "/" + name);
        if (name != "vdb_corrupt_middle.vdb") // a corrupt voxel buffer may still be a loadable file
                                              // for info
            expectCleanFailure(cli() + " info " + in, name, "");
        expectCleanFailure(cli() + " render -q " + in + " " + q(dir + "/out.png") + " --res 16x16",
                           name, dir + "/out.png");
        expectCleanFailure(cli() + " sample " + in + " < /dev/null", name, "");
    }
}

TEST(BadInputs, VdbOfAnotherGridType)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "pyopenvdb");
    const std::string dir = testsupport::tempDir("bad_inputs_vdbtype");
    const std::string script =
        "import pyopenvdb as vdb\n"
        "v = vdb.Vec3SGrid(); v.name = 'vel'; v.getAccessor().setValueOn((1, 2, 3), (1, 2, 3))\n"
        "vdb.write('"
        + dir
        + "/vec3.vdb', grids=[v])\n"
          "b = vdb.BoolGrid(); b.name = 'mask'; b.getAccessor().setValueOn((1, 2, 3), True)\n"
          "vdb.write('"
        + dir + "/bool.vdb', grids=[b])\n";
    put(dir + "/make.py", script);
    const auto r = testsupport::run(py + " " + q(dir + "/make.py"));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    for (const std::string name : {"vec3.vdb", "bool.vdb"}) {
        const std::string in = q(dir + "/" + name);
        expectCleanFailure(cli() + " render -q " + in + " " + q(dir + "/out.png") + " --res 16x16",
                           name, dir + "/out.png");
        expectCleanFailure(cli() + " sample " + in + " < /dev/null", name, "");
    }
}

TEST(BadInputs, PointsGridIsRefused)
{
    openvdb::initialize();
    const std::string dir = testsupport::tempDir("bad_inputs_points");
    const std::vector<openvdb::Vec3R> pos = {{0, 0, 0}, {1, 2, 3}, {-4.5, 0.25, 7}};
    const openvdb::points::PointAttributeVector<openvdb::Vec3R> wrapper(pos);
    auto xf = openvdb::math::Transform::createLinearTransform(0.5);
    auto index = openvdb::tools::createPointIndexGrid<openvdb::tools::PointIndexGrid>(wrapper, *xf);
    auto points =
        openvdb::points::createPointDataGrid<openvdb::points::NullCodec,
                                             openvdb::points::PointDataGrid>(*index, wrapper, *xf);
    points->setName("points");
    openvdb::io::File(dir + "/points.vdb").write({points});
    const std::string in = q(dir + "/points.vdb");
    expectCleanFailure(cli() + " render -q " + in + " " + q(dir + "/out.png") + " --res 16x16",
                       "points.vdb", dir + "/out.png");
    expectCleanFailure(cli() + " sample " + in + " < /dev/null", "points.vdb", "");
    // info describes any grid: it must not crash on point data either.
    const auto r = testsupport::run(cli() + " info " + in);
    EXPECT_EQ(r.exitCode, 0) << r.err;
    EXPECT_TRUE(contains(r.out, "points")) << r.out;
}

/// The library side of the points grid (readVdbFile, summarizeFile): point trees are not checked
/// by the structure walk, so they are not read; the grid keeps its metadata and the file's
/// statistics, and the float grid beside it loads. (Here rather than in tests/write, which the
/// sanitizer build compiles: the points headers are heavy.)
TEST(BadInputs, PointGridsKeepTheirMetadataAndTheirTreesAreNotRead)
{
    splinevdb::initialize();
    const std::string dir = testsupport::tempDir("bad_inputs_points_lib");
    const std::vector<openvdb::Vec3R> pos = {
        {0, 0, 0}, {1, 2, 3}, {-4.5, 0.25, 7}, {1.1, 2.1, 3.1}};
    const openvdb::points::PointAttributeVector<openvdb::Vec3R> wrapper(pos);
    auto xf = openvdb::math::Transform::createLinearTransform(0.5);
    auto index = openvdb::tools::createPointIndexGrid<openvdb::tools::PointIndexGrid>(wrapper, *xf);
    auto points =
        openvdb::points::createPointDataGrid<openvdb::points::NullCodec,
                                             openvdb::points::PointDataGrid>(*index, wrapper, *xf);
    points->setName("points");
    auto f = openvdb::FloatGrid::create(0.0f);
    f->setName("density");
    f->tree().setValue(openvdb::Coord(3, -4, 5), 2.5f);
    f->tree().setValue(openvdb::Coord(300, 4, 5), -1.0f);
    openvdb::io::File(dir + "/p.vdb").write({points, f});
    const splinevdb::VdbFileContents got = splinevdb::readVdbFile(dir + "/p.vdb");
    ASSERT_EQ(got.grids.size(), 2u);
    EXPECT_TRUE(got.grids[0]->getMetadata<openvdb::StringMetadata>(splinevdb::kMetaTreeNotLoaded));
    EXPECT_EQ(got.grids[0]->getName(), "points");
    EXPECT_EQ(got.grids[0]->transform(), *xf);
    EXPECT_EQ(got.grids[0]->activeVoxelCount(), 0u);
    auto back = openvdb::gridPtrCast<openvdb::FloatGrid>(got.grids[1]);
    ASSERT_TRUE(back);
    EXPECT_EQ(back->activeVoxelCount(), 2u);
    EXPECT_EQ(back->tree().getValue(openvdb::Coord(3, -4, 5)), 2.5f);
    const splinevdb::FileSummary s = splinevdb::summarizeFile(dir + "/p.vdb");
    ASSERT_EQ(s.grids.size(), 2u);
    EXPECT_FALSE(s.grids[0].treeLoaded);
    EXPECT_EQ(s.grids[0].activeVoxels, points->activeVoxelCount());
    EXPECT_EQ(s.grids[0].bbox, points->evalActiveVoxelBoundingBox());
    EXPECT_TRUE(s.grids[1].treeLoaded);
    EXPECT_TRUE(s.grids[1].activeVoxels == 2u);
    const std::string text = splinevdb::formatSummary(s);
    EXPECT_NE(text.find("not read"), std::string::npos) << text;
    // A stream archive cannot be read grid by grid: such a file is refused, not read blindly.
    {
        std::ofstream os(dir + "/ps.vdb", std::ios::binary);
        openvdb::io::Stream(os).write({points, f});
    }
    std::string m;
    try {
        splinevdb::readVdbFile(dir + "/ps.vdb");
    } catch (const std::exception& e) {
        m = e.what();
    }
    EXPECT_TRUE(m.find("ps.vdb") != std::string::npos && m.find("ptdataidx") != std::string::npos)
        << m;
}

TEST(BadInputs, TransferFunctionFilesWithNonsense)
{
    const std::string dir = testsupport::tempDir("bad_inputs_tf");
    const std::string vdb = validVdb(dir);
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"tf_words.csv", "hello,world\nfoo,bar\n"},
        {"tf_out_of_range.csv", "0,2,0,0,0.5\n1,1,1,1,1\n"},
        {"tf_negative_alpha.csv", "0,0,0,0,-0.5\n1,1,1,1,1\n"},
        {"tf_nan.csv", "nan,0,0,0,1\n1,1,1,1,1\n"},
        {"tf_inf.csv", "0,0,0,0,0\ninf,1,1,1,1\n"},
        {"tf_short_line.csv", "0,0,0,0,0\n1,1,1\n"},
        {"tf_empty.csv", ""},
        {"tf_binary.csv", std::string("\x00\x01\x02\xff\xfe,\x00\n", 8)},
        {"tf_broken.json", "{ \"RGBPoints\": [0, 0, 0"},
        {"tf_odd_count.json", "[{\"RGBPoints\": [0, 0, 0, 0, 1]}]"},
        {"tf_strings.json", "[{\"RGBPoints\": [\"a\", \"b\", \"c\", \"d\"]}]"},
        {"tf_not_a_colormap.json", "[1, 2, 3]"},
    };
    for (const auto& [name, bytes] : cases) {
        put(dir + "/" + name, bytes);
        expectCleanFailure(cli() + " render -q " + q(vdb) + " " + q(dir + "/out.png")
                               + " --res 16x16 --mode dvr --tf " + q(dir + "/" + name),
                           name, dir + "/out.png");
    }
}

// Found by this catalogue: 100000 nested '[' overflowed the stack of the recursive ParaView JSON
// parser (src/shade/TransferFunction.cpp) and the CLI died with SIGSEGV; it now has a nesting
// limit.
TEST(BadInputs, DeeplyNestedJsonIsRefused)
{
    const std::string dir = testsupport::tempDir("bad_inputs_tf_deep");
    const std::string vdb = validVdb(dir);
    put(dir + "/tf_deep.json", std::string(100000, '['));
    expectCleanFailure(cli() + " render -q " + q(vdb) + " " + q(dir + "/out.png")
                           + " --res 16x16 --mode dvr --tf " + q(dir + "/tf_deep.json"),
                       "tf_deep.json", dir + "/out.png");
}

// ---- Cases found on real files (nibabel's test data, CT volumes) ------------------------------

namespace {

/// The first float grid of a .vdb file and the file's metadata.
struct Converted {
    openvdb::FloatGrid::Ptr grid;
    openvdb::MetaMap::Ptr meta;
};

Converted readConverted(const std::string& path)
{
    splinevdb::VdbFileContents c = splinevdb::readVdbFile(path);
    Converted out;
    out.grid = openvdb::gridPtrCast<openvdb::FloatGrid>(c.grids.at(0));
    out.meta = c.metadata;
    return out;
}

/// Float32 little-endian bytes of @a v.
std::string floatBytes(const std::vector<float>& v)
{
    std::string s(v.size() * 4, '\0');
    std::memcpy(&s[0], v.data(), s.size());
    return s;
}

/// Number of "splinevdb: warning" lines in @a err.
int warnings(const std::string& err)
{
    int n = 0;
    for (std::size_t p = err.find("splinevdb: warning"); p != std::string::npos;
         p = err.find("splinevdb: warning", p + 1))
        ++n;
    return n;
}

/// pydicom's test_files directory, or "" when python3-pydicom is not installed.
std::string pydicomTestFiles()
{
    const std::string d = "/usr/lib/python3/dist-packages/pydicom/data/test_files";
    return fs::is_directory(d) ? d : "";
}

} // namespace

// libnifti's nifti_image_load replaces NaN and Inf floats by 0: the reader reads the data itself so
// that the --nan policy sees them.
TEST(BadInputs, NiftiNonFiniteValuesReachTheNanPolicy)
{
    const std::string dir = testsupport::tempDir("bad_inputs_nifti_nan");
    std::vector<float> v(24);
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = float(i) + 1.0f;
    v[5] = std::numeric_limits<float>::quiet_NaN();
    v[7] = std::numeric_limits<float>::infinity();
    const std::string nii = nifti1(4, 3, 2, floatBytes(v));
    put(dir + "/nan.nii", nii);
    put(dir + "/nan.nii.gz", deflate(nii, true));
    for (const std::string name : {"nan.nii", "nan.nii.gz"}) {
        SCOPED_TRACE(name);
        std::remove((dir + "/out.vdb").c_str());
        const std::string in = q(dir + "/" + name);
        expectCleanFailure(cli() + " convert -q " + in + " " + q(dir + "/out.vdb"), name,
                           dir + "/out.vdb");
        auto r = testsupport::run(cli() + " convert -q " + in + " " + q(dir + "/out.vdb"));
        EXPECT_TRUE(contains(r.err, "2 non-finite samples")) << r.err;
        EXPECT_TRUE(contains(r.err, "(1,1,0)")) << r.err; // index 5 of a 4 x 3 x 2 volume
        for (const std::string policy : {"zero", "background"}) {
            r = testsupport::run(cli() + " convert -q " + in + " " + q(dir + "/out.vdb") + " --nan "
                                 + policy + " --background 100");
            ASSERT_EQ(r.exitCode, 0) << r.err;
            const Converted c = readConverted(dir + "/out.vdb");
            EXPECT_EQ(c.meta->metaValue<openvdb::Int64>(splinevdb::filemeta::kNonFinite), 2);
            auto acc = c.grid->getConstAccessor();
            const float want = policy == "zero" ? 0.0f : 100.0f;
            EXPECT_EQ(acc.getValue(openvdb::Coord(1, 1, 0)), want);
            EXPECT_EQ(acc.getValue(openvdb::Coord(3, 1, 0)), want);
            EXPECT_EQ(acc.isValueOn(openvdb::Coord(1, 1, 0)), policy == "zero");
            // the finite neighbours are read as they are
            EXPECT_EQ(acc.getValue(openvdb::Coord(2, 1, 0)), 7.0f);
        }
    }
    // nibabel's test file with 153 NaN
    const std::string real =
        "/usr/lib/python3/dist-packages/nibabel/tests/data/resampled_anat_moved.nii";
    if (!fs::exists(real))
        GTEST_SKIP() << real << " is absent (Debian package python3-nibabel): skipped";
    auto r = testsupport::run(cli() + " convert -q " + q(real) + " " + q(dir + "/real.vdb"));
    EXPECT_NE(r.exitCode, 0);
    EXPECT_TRUE(contains(r.err, "153 non-finite samples")) << r.err;
    EXPECT_FALSE(testsupport::exists(dir + "/real.vdb"));
    r = testsupport::run(cli() + " convert -q " + q(real) + " " + q(dir + "/real.vdb")
                         + " --nan background");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(readConverted(dir + "/real.vdb")
                  .meta->metaValue<openvdb::Int64>(splinevdb::filemeta::kNonFinite),
              153);
}

// Analyze 7.5 (.hdr/.img without the NIfTI magic): labelled "analyze" and placed as nibabel places
// it (x flipped, pixdim, the SPM originator or else the centre).
TEST(BadInputs, AnalyzePairsArePlacedAsNibabelPlacesThem)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,nibabel");
    const std::string dir = testsupport::tempDir("bad_inputs_analyze");
    const std::string debian = "/usr/lib/python3/dist-packages/nibabel/tests/data/analyze.hdr";
    std::ofstream(dir + "/make.py")
        << "import nibabel as nib, numpy as np, shutil, os, sys\n"
           "d = sys.argv[1]\n"
           "rng = np.random.default_rng(3)\n"
           "a = rng.integers(-300, 300, size=(7, 6, 5)).astype(np.int16)\n"
           "img = nib.AnalyzeImage(a, np.diag([1.5, 2.0, 3.0, 1.0]))\n"
           "nib.save(img, d + '/plain.hdr')\n"
           "s = nib.Spm99AnalyzeImage(a, None)\n"
           "s.header.set_zooms((1.5, 2.0, 3.0))\n"
           "s.header['origin'][:3] = [2, 5, 4]\n"
           "nib.save(s, d + '/spm.img')\n"
           "names = ['plain', 'spm']\n"
           "if os.path.exists('"
               + debian
               + "'):\n"
                 "    shutil.copy('"
               + debian
               + "', d + '/debian.hdr')\n"
                 "    h = nib.load(d + '/debian.hdr').header\n"
                 "    n = int(np.prod(h.get_data_shape())) * h.get_data_dtype().itemsize\n"
                 "    open(d + '/debian.img', 'wb').write(rng.integers(0, 255, n, "
                 "dtype=np.uint8).tobytes())\n"
                 "    names.append('debian')\n"
                 "for n in names:\n"
                 "    im = nib.load(d + '/' + n + '.hdr')\n"
                 // nibabel's proxy scales the Debian header's uint8 data by 1715.04 although the
                 // header's get_slope_inter() reports none (scl_slope NaN, no gl/cal range):
                 // compare its stored values.
                 "    v = (im.dataobj.get_unscaled() if n == 'debian' else "
                 "np.asanyarray(im.dataobj)).reshape(im.shape[:3])\n"
                 "    A = im.affine\n"
                 "    print(n, ' '.join('%.9g' % x for x in A[:3, :].ravel()), '%.9g' % v[1, 2, "
                 "3], '%.9g' % v[-1, -1, -1])\n";
    const auto made = testsupport::run(py + " " + q(dir + "/make.py") + " " + q(dir));
    ASSERT_EQ(made.exitCode, 0) << made.err;
    std::istringstream lines(made.out);
    std::string name;
    int files = 0;
    while (lines >> name) {
        SCOPED_TRACE(name);
        double A[12], v123, vlast;
        for (double& x : A) lines >> x;
        lines >> v123 >> vlast;
        ++files;
        const auto r = testsupport::run(cli() + " convert -q " + q(dir + "/" + name + ".hdr") + " "
                                        + q(dir + "/" + name + ".vdb"));
        ASSERT_EQ(r.exitCode, 0) << r.err;
        const Converted c = readConverted(dir + "/" + name + ".vdb");
        EXPECT_EQ(c.meta->metaValue<std::string>(splinevdb::filemeta::kSourceFormat), "analyze");
        EXPECT_EQ(c.meta->metaValue<std::string>(splinevdb::filemeta::kWorld), "RAS");
        const openvdb::Vec3i dims =
            c.meta->metaValue<openvdb::Vec3i>(splinevdb::filemeta::kSourceDims);
        for (int corner = 0; corner < 8; ++corner) {
            const openvdb::Vec3d ijk((corner & 1) ? dims[0] - 1 : 0, (corner & 2) ? dims[1] - 1 : 0,
                                     (corner & 4) ? dims[2] - 1 : 0);
            const openvdb::Vec3d w = c.grid->indexToWorld(ijk);
            for (int row = 0; row < 3; ++row) {
                const double nib = A[4 * row] * ijk[0] + A[4 * row + 1] * ijk[1]
                                   + A[4 * row + 2] * ijk[2] + A[4 * row + 3];
                EXPECT_NEAR(w[row], nib, 1e-4) << "voxel " << ijk << " axis " << row;
            }
        }
        auto acc = c.grid->getConstAccessor();
        EXPECT_EQ(acc.getValue(openvdb::Coord(1, 2, 3)), float(v123));
        EXPECT_EQ(acc.getValue(openvdb::Coord(dims[0] - 1, dims[1] - 1, dims[2] - 1)),
                  float(vlast));
    }
    EXPECT_GE(files, 2);
    if (!fs::exists(debian))
        GTEST_SKIP()
            << debian
            << " is absent (Debian package python3-nibabel): checked the generated pairs only";
}

// The message for a name of no known format lists the formats, DICOM directories, .npz and TIFF
// included.
TEST(BadInputs, UnknownFormatListsTheKnownOnes)
{
    const std::string dir = testsupport::tempDir("bad_inputs_format");
    put(dir + "/volume.xyz", floats(24));
    expectCleanFailure(cli() + " convert -q " + q(dir + "/volume.xyz") + " " + q(dir + "/out.vdb"),
                       "volume.xyz", dir + "/out.vdb");
    const auto r = testsupport::run(cli() + " convert -q " + q(dir + "/volume.xyz") + " "
                                    + q(dir + "/out.vdb"));
    for (const char* part :
         {".npy", ".npz", ".nrrd", ".nii", "Analyze", ".mha", ".tif", "DICOM", "raw", "--format"})
        EXPECT_TRUE(contains(r.err, part)) << part << ": " << r.err;
}

// `sample`: a point outside the VDB index range is reported with its source and line, as a
// malformed line is.
TEST(BadInputs, SamplePointOutOfRangeNamesTheLine)
{
    const std::string dir = testsupport::tempDir("bad_inputs_sample_range");
    const std::string vdb = validVdb(dir);
    auto r = testsupport::run(cli() + " sample " + q(vdb) + " --filter trilinear",
                              "1 2 3\n# a comment\n\n4e12 0 0\n");
    EXPECT_NE(r.exitCode, 0);
    EXPECT_EQ(r.err.rfind("splinevdb: <stdin>: line 4: ", 0), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    put(dir + "/points.txt", "0 0 0\n1 1 1\n0 -3e15 0\n");
    r = testsupport::run(cli() + " sample " + q(vdb) + " --space world --points "
                         + q(dir + "/points.txt"));
    EXPECT_NE(r.exitCode, 0);
    EXPECT_EQ(r.err.rfind("splinevdb: " + dir + "/points.txt: line 3: ", 0), 0u) << r.err;
}

// The metadata's value range is the range of the grid as stored (after --rescale, --threshold,
// --normalize, --invert, and of a level set), the input's range is kept beside it, and the
// transform chain names every step.
TEST(BadInputs, MetadataValueRangeIsTheStoredGrids)
{
    const std::string dir = testsupport::tempDir("bad_inputs_meta_range");
    std::vector<float> v(16 * 16 * 16);
    for (int k = 0; k < 16; ++k)
        for (int j = 0; j < 16; ++j)
            for (int i = 0; i < 16; ++i) {
                const double r =
                    std::sqrt(double((i - 8) * (i - 8) + (j - 8) * (j - 8) + (k - 8) * (k - 8)));
                // 0 .. 200
                v[std::size_t(i + 16 * (j + 16 * k))] = float(std::max(0.0, 200.0 - 25.0 * r));
            }
    put(dir + "/ball.raw", floatBytes(v));
    struct Case {
        std::string options;
        double lo, hi;
        std::string chain;
    };
    const std::vector<Case> cases = {
        {"", 0, 200, ""},
        // 10 .. 410 and the background 0
        {"--rescale 2,10", 0, 410, "rescale 2,10"},
        // outside: the background 0
        {"--threshold 50,150", 0, 150, "threshold 50,150"},
        {"--normalize", 0, 1, "normalize 0,200"},
        {"--invert", 0, 200, "invert 200-v"},
        {"--rescale -1,0", -200, 0, "rescale -1,0"},
        {"--class levelset --iso 100 --band 3", -3, 3, "levelset 100,3"},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.options);
        const auto r =
            testsupport::run(cli() + " convert -q " + q(dir + "/ball.raw") + " "
                             + q(dir + "/out.vdb") + " --dims 16,16,16 --type f32 " + c.options);
        ASSERT_EQ(r.exitCode, 0) << r.err;
        const Converted got = readConverted(dir + "/out.vdb");
        const double lo = got.meta->metaValue<double>(splinevdb::filemeta::kValueMin);
        const double hi = got.meta->metaValue<double>(splinevdb::filemeta::kValueMax);
        EXPECT_NEAR(lo, c.lo, 1e-6);
        EXPECT_NEAR(hi, c.hi, 1e-6);
        // Against the grid itself: its active values and its background (level sets: +-background).
        double glo = got.grid->background(), ghi = glo;
        if (got.grid->getGridClass() == openvdb::GRID_LEVEL_SET) glo = -ghi;
        for (auto it = got.grid->cbeginValueOn(); it; ++it)
            glo = std::min(glo, double(*it)), ghi = std::max(ghi, double(*it));
        EXPECT_EQ(lo, glo);
        EXPECT_EQ(hi, ghi);
        EXPECT_EQ(got.meta->metaValue<double>(splinevdb::filemeta::kSourceValueMin), 0.0);
        EXPECT_EQ(got.meta->metaValue<double>(splinevdb::filemeta::kSourceValueMax), 200.0);
        const auto chain =
            got.meta->getMetadata<openvdb::StringMetadata>(splinevdb::filemeta::kValueTransform);
        EXPECT_EQ(chain ? chain->value() : std::string(), c.chain);
        EXPECT_EQ(got.meta->metaValue<double>(splinevdb::filemeta::kBackground),
                  double(got.grid->background()));
    }
}

// CT in Hounsfield units: the default background is the air/padding value of the volume's faces,
// not 0 (water, inside CT's range), so MIP, DVR and an iso surface between air and tissue need no
// option; a background inside the data's range makes render warn, once.
TEST(BadInputs, CtInHounsfieldUnitsGetsItsAirAsBackground)
{
    const std::string dir = testsupport::tempDir("bad_inputs_ct_background");
    const int n = 48;
    std::vector<std::int16_t> ct(std::size_t(n) * n * n);
    std::uint32_t seed = 1;
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                seed = seed * 1664525u + 1013904223u;
                const int noise = int(seed >> 28) - 8;
                const double r = std::sqrt(double((i - 24) * (i - 24) + (j - 24) * (j - 24)));
                const double b = std::sqrt(
                    double((i - 24) * (i - 24) + (j - 24) * (j - 24) + (k - 24) * (k - 24)));
                std::int16_t hu = -1024;                      // outside the scanned field
                if (r < 22) hu = std::int16_t(-1000 + noise); // air
                if (r < 16 && k > 4 && k < n - 5) hu = std::int16_t(40 + noise); // soft tissue
                if (b < 6) hu = 1000;                                            // bone
                ct[std::size_t(i + n * (j + n * k))] = hu;
            }
    std::string bytes(ct.size() * 2, '\0');
    std::memcpy(&bytes[0], ct.data(), bytes.size());
    put(dir + "/ct.raw", bytes);
    const std::string conv =
        cli() + " convert " + q(dir + "/ct.raw") + " --dims 48,48,48 --type i16 ";
    auto r = testsupport::run(conv + q(dir + "/ct.vdb"));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_TRUE(contains(r.err, "background -1024"))
        << "convert reports the background it chose: " << r.err;
    Converted c = readConverted(dir + "/ct.vdb");
    EXPECT_EQ(c.grid->background(), -1024.0f);
    EXPECT_EQ(c.meta->metaValue<double>(splinevdb::filemeta::kBackground), -1024.0);
    EXPECT_EQ(c.meta->metaValue<std::string>(splinevdb::filemeta::kBackgroundRule), "boundary");
    r = testsupport::run(conv + "-q " + q(dir + "/ct0.vdb") + " --background 0");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(r.err, "");
    EXPECT_EQ(readConverted(dir + "/ct0.vdb")
                  .meta->metaValue<std::string>(splinevdb::filemeta::kBackgroundRule),
              "given");

    const std::string render = cli() + " render -q --aov alpha --res 48x48 ";
    auto cover = [](const std::string& png) {
        const splinevdb::RenderImage img = splinevdb::readImageRGBA(png);
        std::size_t on = 0;
        for (std::size_t i = 3; i < img.rgba.size(); i += 4) on += img.rgba[i] > 0.5f;
        return double(on) / double(img.rgba.size() / 4);
    };
    for (const std::string mode : {"mip", "dvr", "iso --iso -500"}) {
        SCOPED_TRACE(mode);
        r = testsupport::run(render + q(dir + "/ct.vdb") + " " + q(dir + "/ct.png") + " --mode "
                             + mode);
        ASSERT_EQ(r.exitCode, 0) << r.err;
        EXPECT_EQ(warnings(r.err), 0) << r.err;
        r = testsupport::run(render + q(dir + "/ct0.vdb") + " " + q(dir + "/ct0.png") + " --mode "
                             + mode);
        ASSERT_EQ(r.exitCode, 0) << r.err;
        EXPECT_EQ(warnings(r.err), 1) << r.err;
        EXPECT_TRUE(contains(r.err, "background 0 lies inside")) << r.err;
    }
    // The iso surface between air and tissue, seen along z in a 60-unit orthographic view: with the
    // air background it is the body, a disc of radius 16 (pi 16^2 / 60^2 = 0.223 of the image);
    // with 0 outside the volume it is the volume's 48 x 48 face (0.64).
    const std::string view = " --mode iso --iso -500 --camera ortho --eye 23.5,23.5,300 --lookat "
                             "23.5,23.5,23.5 --frame 60";
    r = testsupport::run(render + q(dir + "/ct.vdb") + " " + q(dir + "/ct.png") + view);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    r = testsupport::run(render + q(dir + "/ct0.vdb") + " " + q(dir + "/ct0.png") + view);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const double body = cover(dir + "/ct.png"), box = cover(dir + "/ct0.png");
    EXPECT_NEAR(body, 0.223, 0.03) << "the iso surface at -500 shows the body";
    EXPECT_NEAR(box, 0.64, 0.05) << "with the background 0 it is the volume's box";
}

// Data that do not go below 0 keep the background 0; data that do, without a dominant face value,
// get their minimum.
TEST(BadInputs, DefaultBackgroundRule)
{
    const std::string dir = testsupport::tempDir("bad_inputs_background_rule");
    std::vector<float> pos(8 * 8 * 8), ramp(8 * 8 * 8);
    for (std::size_t i = 0; i < pos.size(); ++i) pos[i] = float(i % 7), ramp[i] = float(i) - 100.0f;
    put(dir + "/pos.raw", floatBytes(pos));
    put(dir + "/ramp.raw", floatBytes(ramp));
    for (const auto& [name, bg, rule] :
         {std::make_tuple(std::string("pos"), 0.0f, std::string("zero")),
          std::make_tuple(std::string("ramp"), -100.0f, std::string("minimum"))}) {
        SCOPED_TRACE(name);
        const auto r =
            testsupport::run(cli() + " convert -q " + q(dir + "/" + name + ".raw") + " "
                             + q(dir + "/" + name + ".vdb") + " --dims 8,8,8 --type f32");
        ASSERT_EQ(r.exitCode, 0) << r.err;
        EXPECT_EQ(r.err, "") << "-q";
        const Converted c = readConverted(dir + "/" + name + ".vdb");
        EXPECT_EQ(c.grid->background(), bg);
        EXPECT_EQ(c.meta->metaValue<std::string>(splinevdb::filemeta::kBackgroundRule), rule);
        EXPECT_EQ(c.grid->activeVoxelCount(),
                  openvdb::Index64(std::count_if((name == "pos" ? pos : ramp).begin(),
                                                 (name == "pos" ? pos : ramp).end(),
                                                 [&](float x) { return x != bg; })));
    }
}

// iso, dvr and mip frame the same box, so a small volume appears at the same size in every mode; an
// iso value outside the data and a grid without active voxels warn instead of rendering a blank
// image silently.
TEST(BadInputs, SmallVolumesFrameTheSameBoxInEveryMode)
{
    const std::string dir = testsupport::tempDir("bad_inputs_small_frame");
    std::vector<float> v(5 * 5 * 5);
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = 10.0f + float(i % 5); // 10 .. 14 along x
    put(dir + "/small.raw", floatBytes(v));
    auto r = testsupport::run(cli() + " convert -q " + q(dir + "/small.raw") + " "
                              + q(dir + "/small.vdb") + " --dims 5,5,5 --type f32");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    /// Width in pixels of the rows/columns holding pixels of alpha > 0.05.
    auto extent = [](const std::string& png) {
        const splinevdb::RenderImage img = splinevdb::readImageRGBA(png);
        int x0 = img.width, x1 = -1;
        for (int y = 0; y < img.height; ++y)
            for (int x = 0; x < img.width; ++x)
                if (img.rgba[4 * img.pixel(x, y) + 3] > 0.05f)
                    x0 = std::min(x0, x), x1 = std::max(x1, x);
        return x1 - x0 + 1;
    };
    std::vector<int> widths;
    for (const std::string mode : {"mip", "dvr", "iso --iso 5"}) {
        SCOPED_TRACE(mode);
        r = testsupport::run(cli() + " render -q --aov alpha --res 64x64 " + q(dir + "/small.vdb")
                             + " " + q(dir + "/s.png") + " --mode " + mode);
        ASSERT_EQ(r.exitCode, 0) << r.err;
        EXPECT_EQ(warnings(r.err), 0) << r.err;
        widths.push_back(extent(dir + "/s.png"));
    }
    // The box of 5 voxels fills about half of the view in every mode (dvr and iso framed the
    // 24-voxel box of the dilated 8^3 blocks instead, a volume a fifth as wide); the iso surface
    // of the interpolating spline lies a little outside the voxels' box.
    EXPECT_GT(widths[0], 25);
    EXPECT_NEAR(widths[1], widths[0], 2) << "dvr against mip";
    EXPECT_NEAR(widths[2], widths[0], 0.25 * widths[0]) << "iso against mip";

    r = testsupport::run(cli() + " render -q --aov alpha --res 32x32 " + q(dir + "/small.vdb") + " "
                         + q(dir + "/s.png") + " --mode iso --iso 50");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(warnings(r.err), 1) << r.err;
    EXPECT_TRUE(contains(r.err, "iso value 50 lies outside")) << r.err;
    r = testsupport::run(cli() + " render -q --aov alpha --res 32x32 " + q(dir + "/small.vdb") + " "
                         + q(dir + "/s.png") + " --mode iso --iso -1");
    EXPECT_EQ(warnings(r.err), 1) << "below the values, the background included: " << r.err;

    put(dir + "/one.raw", floatBytes({10.0f}));
    r = testsupport::run(cli() + " convert -q " + q(dir + "/one.raw") + " " + q(dir + "/one.vdb")
                         + " --dims 1,1,1 --type f32");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    for (const std::string mode : {"mip", "dvr", "iso"}) {
        SCOPED_TRACE(mode);
        r = testsupport::run(cli() + " render -q --aov alpha --res 32x32 " + q(dir + "/one.vdb")
                             + " " + q(dir + "/one.png") + " --mode " + mode);
        ASSERT_EQ(r.exitCode, 0) << r.err;
        EXPECT_EQ(warnings(r.err), 1)
            << "a single value renders (nearly) blank, with a warning: " << r.err;
    }
}

// DICOM headers that lie about their pixels (written with pydicom from its CT_small.dcm and
// MR_small_RLE.dcm), and pydicom's files on which GDCM's asserts aborted the CLI. Each is given as
// a series directory (dcm_NAME/NAME.dcm) and as a file.
TEST(BadInputs, DicomFilesFailCleanly)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,pydicom");
    const std::string dir = testsupport::tempDir("bad_inputs_dicom");
    const std::string script =
        "import pydicom, os, sys\n"
        "from pydicom.data import get_testdata_file as g\n"
        "d=sys.argv[1]\n"
        "def save(ds, name):\n"
        "  os.makedirs(os.path.join(d, name), exist_ok=True); ds.save_as(os.path.join(d, name, "
        "name + '.dcm'))\n"
        "ds=pydicom.dcmread(g('CT_small.dcm')); ds.PixelData=ds.PixelData[:100]; save(ds, "
        "'dcm_pixels_cut_100')\n"
        "ds=pydicom.dcmread(g('CT_small.dcm')); ds.Rows=4000; ds.Columns=4000; "
        "ds.PixelData=bytes(8192); save(ds, 'dcm_4000_square_8k')\n"
        "ds=pydicom.dcmread(g('CT_small.dcm')); ds.Rows=65535; ds.Columns=65535; save(ds, "
        "'dcm_65535_square')\n"
        "ds=pydicom.dcmread(g('MR_small_RLE.dcm')); ds.Rows=65535; ds.Columns=65535; save(ds, "
        "'dcm_rle_65535_square')\n"
        "ds=pydicom.dcmread(g('CT_small.dcm')); ds.BitsAllocated=12; save(ds, "
        "'dcm_bits_allocated_12')\n"
        // Found by fuzz_dicom: a defined-length sequence whose item has an undefined length and no
        // item delimiter; GDCM's parser asserted (a 2-frame RT Dose, so the file reaches GDCM).
        "from pydicom.dataset import Dataset\n"
        "ds=pydicom.dcmread(g('rtdose.dcm')); ds.NumberOfFrames=2; ds.GridFrameOffsetVector=[0, "
        "5]\n"
        "ds.PixelData=ds.PixelData[:2*10*10*4]; s=Dataset(); s.ReferencedSOPInstanceUID='1.2.3'\n"
        "ds.ReferencedRTPlanSequence=[s]; "
        "ds.file_meta.TransferSyntaxUID=pydicom.uid.ExplicitVRLittleEndian\n"
        "ds.is_implicit_VR=False; ds.is_little_endian=True; save(ds, "
        "'dcm_item_without_delimiter')\n"
        "f=os.path.join(d, 'dcm_item_without_delimiter', 'dcm_item_without_delimiter.dcm'); "
        "b=bytearray(open(f,'rb').read())\n"
        "i=b.find(b'\\x0c\\x30\\x02\\x00SQ'); assert i > 0; "
        "n=int.from_bytes(b[i+8:i+12],'little')\n"
        "if n == 0xffffffff:\n"
        "  j=b.find(b'\\xfe\\xff\\xdd\\xe0', i); k=b.find(b'\\xfe\\xff\\x0d\\xe0', i); del "
        "b[j:j+8]; del b[k:k+8]\n"
        "  b[i+8:i+12]=(j-i-12-8).to_bytes(4,'little')\n"
        "j=b.find(b'\\xfe\\xff\\x00\\xe0', i); b[j+4:j+8]=b'\\xff\\xff\\xff\\xff'; "
        "open(f,'wb').write(bytes(b))\n";
    put(dir + "/make.py", script);
    const auto r = testsupport::run(py + " " + q(dir + "/make.py") + " " + q(dir));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    std::vector<std::pair<std::string, std::string>> cases; // (directory, file)
    for (const std::string name :
         {"dcm_pixels_cut_100", "dcm_4000_square_8k", "dcm_65535_square", "dcm_rle_65535_square",
          "dcm_bits_allocated_12", "dcm_item_without_delimiter"})
        cases.emplace_back(dir + "/" + name, dir + "/" + name + "/" + name + ".dcm");
    const std::string files = pydicomTestFiles();
    if (!files.empty())
        // JPEG2000-embedded-sequence-delimiter.dcm: GDCM's decoder fails and logs; its log is
        // folded into the one error line.
        for (const std::string f :
             {"MR_truncated.dcm", "rtdose_1frame.dcm", "rtdose_expb_1frame.dcm",
              "rtdose_rle_1frame.dcm", "JPEG2000-embedded-sequence-delimiter.dcm"}) {
            const std::string sub = dir + "/pydicom_" + fs::path(f).stem().string();
            fs::create_directories(sub);
            fs::copy_file(files + "/" + f, sub + "/" + f, fs::copy_options::overwrite_existing);
            cases.emplace_back(sub, sub + "/" + f);
        }
    for (const auto& [d, file] : cases) {
        const std::string name = fs::path(file).filename().string();
        for (const std::string& in : {d, file}) {
            const auto start = std::chrono::steady_clock::now();
            expectCleanFailure(cli() + " convert -q " + q(in) + " " + q(dir + "/new.vdb"), name,
                               dir + "/new.vdb");
            const double secs =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            EXPECT_LT(secs, 5.0) << in << ": a header is refused before the pixels are read";
        }
    }
    if (files.empty())
        GTEST_SKIP() << "python3-pydicom's test_files are not installed: its files skipped";
}

// A CD layout: a good series beside a DICOMDIR GDCM cannot parse and RT Dose files it asserted on.
// --list-series lists the series and reports the others; the series converts.
TEST(BadInputs, DicomDirectoryWithBadFilesKeepsTheGoodSeries)
{
    const std::string files = pydicomTestFiles();
    if (files.empty()) GTEST_SKIP() << "python3-pydicom's test_files are not installed: skipped";
    const std::string dir = testsupport::tempDir("bad_inputs_dicom_cd");
    fs::copy_file(files + "/CT_small.dcm", dir + "/ct.dcm", fs::copy_options::overwrite_existing);
    fs::copy_file(files + "/dicomdirtests/DICOMDIR-nooffset", dir + "/DICOMDIR",
                  fs::copy_options::overwrite_existing);
    for (const std::string f :
         {"rtdose_1frame.dcm", "rtdose_expb_1frame.dcm", "rtdose_rle_1frame.dcm"})
        fs::copy_file(files + "/" + f, dir + "/" + f, fs::copy_options::overwrite_existing);
    auto r = testsupport::run(cli() + " convert --list-series " + q(dir));
    EXPECT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out; // CT_small's series only
    for (const std::string f :
         {"DICOMDIR", "rtdose_1frame.dcm", "rtdose_expb_1frame.dcm", "rtdose_rle_1frame.dcm"})
        EXPECT_TRUE(contains(r.err, f + ": skipped: ")) << r.err;
    r = testsupport::run(cli() + " convert -q " + q(dir) + " " + q(dir + "/out.vdb"));
    EXPECT_EQ(r.exitCode, 0) << r.err;
    EXPECT_TRUE(testsupport::exists(dir + "/out.vdb"));
    EXPECT_TRUE(r.err.empty() || r.err.rfind("splinevdb: ", 0) == 0) << r.err;
}

// Every file of pydicom's test_files converted alone, the directory as a whole, and each directory
// of its dicomdirtests: an error or a volume, never a signal (GDCM's asserts aborted on four).
TEST(BadInputs, PydicomTestFilesNeverAbort)
{
    const std::string files = pydicomTestFiles();
    if (files.empty()) GTEST_SKIP() << "python3-pydicom's test_files are not installed: skipped";
    const std::string dir = testsupport::tempDir("bad_inputs_pydicom_all");
    auto check = [&](const std::string& command) {
        SCOPED_TRACE(command);
        const auto r = testsupport::run(command);
        EXPECT_LT(r.exitCode, 124) << "killed by a signal or crashed: " << r.err;
        if (r.exitCode != 0) {
            EXPECT_TRUE(contains(r.err, "splinevdb: ")) << r.err;
        }
        return r.exitCode;
    };
    std::size_t converted = 0, refused = 0;
    for (const auto& e : fs::directory_iterator(files))
        if (e.is_regular_file())
            (check(cli() + " convert -q " + q(e.path().string()) + " " + q(dir + "/one.vdb")) == 0
                 ? converted
                 : refused)++;
    for (const auto& e : fs::recursive_directory_iterator(files + "/dicomdirtests"))
        if (e.is_directory())
            check(cli() + " convert -q " + q(e.path().string()) + " " + q(dir + "/sub.vdb"));
    check(cli() + " convert -q " + q(files) + " " + q(dir + "/all.vdb"));
    check(cli() + " convert --list-series " + q(files));
    check(cli() + " convert -q " + q(files + "/dicomdirtests") + " " + q(dir + "/all.vdb"));
    // the multi-frame RT Dose files (single slices are read from directories)
    EXPECT_GE(converted, 3u);
    EXPECT_GT(refused, 20u); // single slices, colour, no pixel data, malformed, not DICOM
}
