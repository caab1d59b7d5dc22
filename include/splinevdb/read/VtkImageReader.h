/// @file VtkImageReader.h
/// @brief Reading a point data array of a VTK XML ImageData file (.vti) into a DenseVolume.
/// @details The file is parsed with expat (the XML part only: the appended binary section is read
/// directly). Every encoding VTK writes is read: ascii, base64 inline ("binary"), and appended data
/// raw or base64, each uncompressed or compressed by vtkZLibDataCompressor; header_type UInt32 or
/// UInt64; byte_order LittleEndian or BigEndian; element types Int8 .. UInt64, Float32, Float64.
/// Point data only: sample (i,j,k) of the array, x fastest, becomes voxel (i,j,k) whose centre is
/// at world Origin + Direction * (Spacing * (i + x0, j + y0, k + z0)), (x0, y0, z0) being the lower
/// corner of WholeExtent and Direction VTK's row-major 3x3 matrix (docs/formats.md). VTK states no
/// patient convention: DenseVolume::space is "". One piece per file (as vtkXMLImageDataWriter
/// writes).
/// @code
/// splinevdb::VtiOptions o;
/// o.array = "density"; // "" takes the file's only point data array
/// splinevdb::DenseVolume v = splinevdb::readVti("run.vti", o);
/// for (const auto& a : splinevdb::listVtiArrays("run.vti")) std::cout << a.name << "\n";
/// @endcode
#pragma once

#include <splinevdb/grid/DenseVolume.h>

#include <openvdb/util/NullInterrupter.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace splinevdb {

/// @brief A data array of a .vti file as listVtiArrays() reports it.
struct VtiArrayInfo {
    std::string name;             ///< the array's Name attribute
    std::string type;             ///< VTK type name: "Float32", "Int16", "UInt64", ...
    std::uint64_t components = 1; ///< NumberOfComponents
    bool pointData = true;        ///< point data (samples at the grid points) or cell data
    std::string format;           ///< "ascii", "binary" (base64 inline) or "appended"
};

/// @brief Options of readVti().
struct VtiOptions {
    std::string array; ///< point data array to read; "" = the file's only point data array
    std::optional<std::uint64_t>
        component; ///< component of a multi-component array (required for those)
};

/// @brief Every data array of the file's piece, point data then cell data, in file order.
/// @throws splinevdb::Error naming the file when it is not a readable VTK XML ImageData file.
std::vector<VtiArrayInfo> listVtiArrays(const std::string& path);

/// @brief Reads a point data array of @a path as a dense x-fastest volume with the file's geometry.
/// @details sourceFormat is "vti", sourceType the element type ("f32", "i16", "u64", ...); 64-bit
/// integers beyond 2^24 lose precision in float, Float64 values beyond the float range are refused.
/// @throws splinevdb::Error naming the file: not well-formed XML, not ImageData, several point
/// arrays and none named (the message lists them), cell data, several components without a
/// component, an unknown type, compressor or encoding, sizes that disagree with the extent,
/// truncated or corrupt data.
DenseVolume readVti(const std::string& path, const VtiOptions& opt = {},
                    openvdb::util::NullInterrupter* interrupter = nullptr);

} // namespace splinevdb
