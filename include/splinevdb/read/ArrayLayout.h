/// @file ArrayLayout.h
/// @brief Element types, byte orders and axis orders of dense arrays stored in files.
/// @par Example
/// @code
/// const splinevdb::ScalarType t = splinevdb::parseScalarType("i16");
/// const std::size_t bytes = splinevdb::scalarTypeSize(t);      // 2
/// const splinevdb::Axes axes = splinevdb::parseAxes("zyx");    // array[z][y][x], x fastest
/// @endcode
#pragma once

#include <cstddef>
#include <string>

namespace splinevdb {

/// @brief Element type of a dense array in a file (all are converted to float on reading).
/// @details u32/i32 values beyond 2^24 in magnitude lose precision in float; f64
/// values beyond the float range are refused (NaN and Inf pass through to the
/// grid's non-finite policy).
enum class ScalarType {
    U8,  ///< unsigned 8-bit integer
    I8,  ///< signed 8-bit integer
    U16, ///< unsigned 16-bit integer
    I16, ///< signed 16-bit integer
    U32, ///< unsigned 32-bit integer (exact in float up to 2^24)
    I32, ///< signed 32-bit integer (exact in float up to 2^24 in magnitude)
    F32, ///< IEEE single precision
    F64  ///< IEEE double precision (must lie within the float range)
};

/// @brief Byte order of multi-byte elements.
enum class Endian {
    Little, ///< least significant byte first (x86-64, ARM; numpy '<')
    Big     ///< most significant byte first (numpy '>')
};

/// @brief How a C-order array is indexed.
/// @details ZYX: shape (nz, ny, nx), element [k][j][i] is voxel (i,j,k), x fastest in
/// memory (raw files, SimpleITK/ITK arrays). XYZ: shape (nx, ny, nz), element
/// [i][j][k] is voxel (i,j,k) (nibabel, pyopenvdb copyFromArray); in C order z is fastest.
enum class Axes {
    ZYX, ///< shape (nz, ny, nx), element [k][j][i] is voxel (i,j,k)
    XYZ  ///< shape (nx, ny, nz), element [i][j][k] is voxel (i,j,k)
};

/// @brief Name of a type as used on the command line, e.g. "i16".
const char* scalarTypeName(ScalarType t);
/// @brief Size in bytes of one element.
std::size_t scalarTypeSize(ScalarType t);
/// @brief Parses "u8|i8|u16|i16|u32|i32|f32|f64"; throws splinevdb::Error listing the valid names.
ScalarType parseScalarType(const std::string& name);
/// @brief Name of a byte order, "little" or "big".
const char* endianName(Endian e);
/// @brief Parses "little|big"; throws splinevdb::Error listing the valid names.
Endian parseEndian(const std::string& name);
/// @brief Name of an axis order, "zyx" or "xyz".
const char* axesName(Axes a);
/// @brief Parses "zyx|xyz"; throws splinevdb::Error listing the valid names.
Axes parseAxes(const std::string& name);

} // namespace splinevdb
