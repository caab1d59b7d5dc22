// Private: float grids whose leaf buffers are read and written on every thread, with the bytes
// and the trees of OpenVDB's serial io (see ParallelGridIo.cpp for the contract).
#pragma once

#include <openvdb/openvdb.h>

#include <cstddef>
#include <cstdint>

namespace splinevdb {
namespace detail {

/// @brief Makes OpenVDB create float grids read from files as grids that decode their leaf
/// buffers in parallel (the same tree as OpenVDB's own reader). Called once by initialize().
void registerParallelFloatGridIo();

/// @brief File bytes framed and decoded at a time when reading by default: enough leaves to keep
/// every thread busy, small enough that the buffer's fresh pages cost little.
constexpr std::size_t kParallelReadChunkBytes = std::size_t(8) << 20;

/// @brief Bytes of the file framed and decoded at a time when reading (a leaf record longer
/// than the chunk grows it). For tests of the chunk boundaries.
void setParallelReadChunkBytes(std::size_t bytes);

/// @brief A view of @a grid (sharing its tree, metadata and transform) that an io::Archive
/// writes with its leaf buffers serialized in parallel, byte for byte as OpenVDB would.
openvdb::GridBase::ConstPtr parallelWriteView(const openvdb::FloatGrid& grid);

/// @brief The compression flags kCompressionAuto picks for @a grid: blosc + active mask when a
/// sample of its leaf buffers shrinks to at most 90% with it, else active mask alone.
std::uint32_t measuredCompression(const openvdb::FloatGrid& grid);

} // namespace detail
} // namespace splinevdb
