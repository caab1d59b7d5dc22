/// @file NpyReader.h
/// @brief Reading NumPy .npy arrays (format versions 1.0, 2.0 and 3.0) into a DenseVolume.
///
/// Accepted: numeric dtypes u1 i1 u2 i2 u4 i4 f4 f8 in either byte order,
/// C or Fortran order, 3-D shapes, and 2-D shapes read as a single slice
/// (nz = 1: shape (ny, nx) for Axes::ZYX, (nx, ny) for Axes::XYZ). Refused
/// with an explanation: bool, 64-bit integers, float16, complex, structured
/// and object dtypes, and 0-, 1- or more than 3-dimensional shapes.
/// @par Example
/// @code
/// splinevdb::DenseVolume v = splinevdb::readNpy("ct.npy");            // shape (nz, ny, nx)
/// splinevdb::NpyOptions xyz;
/// xyz.axes = splinevdb::Axes::XYZ;                                     // shape (nx, ny, nz)
/// for (const std::string& name : splinevdb::listNpz("scans.npz")) std::cout << name << "\n";
/// splinevdb::DenseVolume w = splinevdb::readNpz("scans.npz", "ct", xyz);
/// @endcode
#pragma once

#include <splinevdb/grid/DenseVolume.h>
#include <splinevdb/read/ArrayLayout.h>

#include <openvdb/util/NullInterrupter.h>

#include <cstdint>
#include <string>
#include <vector>

namespace splinevdb {

/// @brief The parsed header of a .npy file.
struct NpyHeader {
    int major = 0;                     ///< format major version (1, 2 or 3)
    int minor = 0;                     ///< format minor version
    std::string descr;                 ///< dtype descriptor as written, e.g. "<f4"
    ScalarType type = ScalarType::F32; ///< element type
    Endian endian = Endian::Little;    ///< byte order
    bool fortranOrder = false;         ///< true when the first index varies fastest in memory
    std::vector<std::uint64_t> shape;  ///< array shape as written
    std::uint64_t dataOffset = 0;      ///< byte offset of the array data
};

/// @brief Parses and validates the header of @a path (magic, version, dtype).
/// @throws splinevdb::Error naming the file and what was wrong.
NpyHeader readNpyHeader(const std::string& path);

/// @brief Options of readNpy().
struct NpyOptions {
    Axes axes = Axes::ZYX; ///< how the array is indexed (default: shape (nz, ny, nx))
};

/// @brief Reads a .npy array as a dense x-fastest volume, whatever its memory order.
/// @details sourceFormat is "npy", sourceType the element type name; geometry is the default.
/// @throws splinevdb::Error naming the file, what was expected and what was found.
DenseVolume readNpy(const std::string& path, const NpyOptions& opt = {},
                    openvdb::util::NullInterrupter* interrupter = nullptr);

/// @brief Names of the arrays in a .npz archive (member names without ".npy").
/// @throws splinevdb::Error naming the file when it is not a readable zip archive.
std::vector<std::string> listNpz(const std::string& path);

/// @brief Reads array @a array (or the only one when empty) of a .npz archive (stored or deflated
/// members).
/// @throws splinevdb::Error naming the file (and the member) for missing arrays, corrupt archives
/// or .npy errors.
DenseVolume readNpz(const std::string& path, const std::string& array, const NpyOptions& opt = {},
                    openvdb::util::NullInterrupter* interrupter = nullptr);

} // namespace splinevdb
