/// @file GridFile.h
/// @brief Writing .vdb files atomically (temporary file beside the target, renamed at the end),
/// with errors that name the file. Reading is io/VdbFile.h.
/// @details
/// @code
/// #include <splinevdb/write/GridFile.h>
///
/// openvdb::GridCPtrVec grids{density, coefficients};
/// splinevdb::writeGridsAtomic("out.vdb", grids); // out.vdb is complete or untouched
/// @endcode
#pragma once

#include <openvdb/openvdb.h>
#include <openvdb/util/NullInterrupter.h>

#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

namespace splinevdb {

/// @brief Compression value of writeGridsAtomic() that measures: blosc with active-mask
/// compression where a sample of the grid's leaf buffers (up to 128, spread over the tree)
/// written with blosc takes at most 90% of their bytes without it, otherwise active-mask
/// compression alone (incompressible floats such as B-spline coefficients or noisy simulation
/// fields then cost no compression time). Grids of other than float type get OpenVDB's default.
constexpr int kCompressionAuto = -2;

/// @brief Writes @a grids to @a path through a temporary file beside it, renamed at the end.
/// @details On any failure the temporary file is removed and an existing @a path is untouched. When
/// @a interrupter reports an interrupt after the temporary file is written (it is asked just before
/// the rename), the temporary file is removed and splinevdb::Error is thrown: the rename is the
/// commit point.
/// @param compression openvdb::io::COMPRESS_* flags, -1 for OpenVDB's default (blosc when built
/// with it, else zip), or kCompressionAuto.
void writeGridsAtomic(const std::string& path, const openvdb::GridCPtrVec& grids,
                      const openvdb::MetaMap& fileMeta = openvdb::MetaMap(), int compression = -1,
                      openvdb::util::NullInterrupter* interrupter = nullptr);

/// @brief writeGridsAtomic() with a compression per grid: @a compression[i] for grid i (the last
/// entry for grids beyond it; -1 for OpenVDB's default, kCompressionAuto to measure). The file
/// format stores the flags per grid, so any OpenVDB reader reads the result.
void writeGridsAtomic(const std::string& path, const openvdb::GridCPtrVec& grids,
                      const openvdb::MetaMap& fileMeta, const std::vector<int>& compression,
                      openvdb::util::NullInterrupter* interrupter = nullptr);

/// @brief Writes the bytes that @a write puts on the stream to @a path through a temporary file
/// beside it, flushed to disk and renamed at the end, as writeGridsAtomic() does (same failure and
/// interrupt contract); an exception from @a write becomes splinevdb::Error naming @a path.
void writeFileAtomic(const std::string& path, const std::function<void(std::ostream&)>& write,
                     openvdb::util::NullInterrupter* interrupter = nullptr);

} // namespace splinevdb
