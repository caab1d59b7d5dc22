/// @file RawReader.h
/// @brief Reading headerless ("raw") binary volumes into a DenseVolume.
/// @par Example
/// @code
/// splinevdb::RawOptions opt;
/// opt.dims = {{256, 256, 128}};
/// opt.type = splinevdb::ScalarType::I16;
/// opt.endian = splinevdb::Endian::Big;
/// splinevdb::DenseVolume v = splinevdb::readRaw("head.raw", opt);  // x fastest, as floats
/// @endcode
#pragma once

#include <splinevdb/grid/DenseVolume.h>
#include <splinevdb/read/ArrayLayout.h>

#include <openvdb/util/NullInterrupter.h>

#include <array>
#include <cstdint>
#include <string>

namespace splinevdb {

/// @brief Layout of a raw file: dims, element type, byte order and header size.
struct RawOptions {
    std::array<std::uint64_t, 3> dims{{0, 0, 0}}; ///< number of samples along x, y, z
    ScalarType type = ScalarType::U8;             ///< element type
    Endian endian = Endian::Little;               ///< byte order of multi-byte elements
    std::uint64_t offset = 0; ///< bytes to skip at the start of the file (a header)
    Axes axes = Axes::ZYX;    ///< ZYX: x fastest (the usual raw layout); XYZ: z fastest
};

/// @brief Number of samples of @a dims, checked: throws splinevdb::Error naming @a path
/// when a dimension is 0 or the product (or its size in bytes of @a elementSize) overflows 64 bits.
std::uint64_t checkedSampleCount(const std::string& path, const std::array<std::uint64_t, 3>& dims,
                                 std::size_t elementSize);

/// @brief Reads a raw file: checks dims and the file size before allocating, converts every element
/// to float.
/// @details Trailing bytes after the array are ignored. The volume's geometry is the
/// default (unit spacing, origin 0); sourceFormat is "raw", sourceType the type name.
/// @throws splinevdb::Error naming the file, what was expected and what was found.
DenseVolume readRaw(const std::string& path, const RawOptions& opt,
                    openvdb::util::NullInterrupter* interrupter = nullptr);

} // namespace splinevdb
