/// @file GridFile.h
/// @brief Reading and atomically writing .vdb files, with errors that name the file.
#pragma once

#include <openvdb/openvdb.h>
#include <openvdb/util/NullInterrupter.h>

#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

namespace splinevdb {

/// @brief Initialises OpenVDB once (idempotent, thread-safe).
void initialize();

/// @brief Reads every grid of a .vdb file, in file order.
/// @throws splinevdb::Error naming the file when it is missing, not a VDB, or truncated.
openvdb::GridPtrVec readGrids(const std::string& path);

/// @brief Metadata key (string: the tree type) on grids whose trees readVdbFile did not read.
/// @details Trees of types other than the standard float, double, int32, int64, vec3s, vec3d,
/// vec3i, bool and mask trees (points, custom types) are not checked before reading, so they are
/// not read: such grids hold their metadata and transform and an empty tree.
constexpr const char* kMetaTreeNotLoaded = "splinevdb:tree_not_loaded";

/// @brief The grids and the file-level metadata of a .vdb file.
struct VdbFileContents {
    openvdb::GridPtrVec grids;     ///< every grid in file order, fully loaded (except those marked kMetaTreeNotLoaded)
    openvdb::MetaMap::Ptr metadata; ///< file-level metadata (never null)
};

/// @brief Reads every grid and the file-level metadata of a .vdb file.
/// @details The file's layout is walked first (header, metadata, transforms, every tree node and
/// voxel block's size), so a truncated or corrupt file is an error, never an overrun in OpenVDB.
/// @throws splinevdb::Error naming the file when it is missing, not a VDB, truncated or corrupt.
VdbFileContents readVdbFile(const std::string& path);

/// @brief Returns grid @a name of @a grids as a FloatGrid, or the first FloatGrid when @a name is empty.
/// @throws splinevdb::Error (mentioning @a path) when there is no such grid or it is not float.
openvdb::FloatGrid::Ptr selectFloatGrid(const openvdb::GridPtrVec& grids, const std::string& name,
                                        const std::string& path);

/// @brief Writes @a grids to @a path through a temporary file beside it, renamed at the end.
/// @details On any failure the temporary file is removed and an existing @a path is untouched. When
/// @a interrupter reports an interrupt after the temporary file is written (it is asked just before the
/// rename), the temporary file is removed and splinevdb::Error is thrown: the rename is the commit point.
/// @param compression openvdb::io::COMPRESS_* flags, or -1 for OpenVDB's default (blosc when built with it, else zip).
void writeGridsAtomic(const std::string& path, const openvdb::GridCPtrVec& grids,
                      const openvdb::MetaMap& fileMeta = openvdb::MetaMap(), int compression = -1,
                      openvdb::util::NullInterrupter* interrupter = nullptr);

/// @brief writeGridsAtomic() with a compression per grid: @a compression[i] for grid i (the last
/// entry for grids beyond it; -1 for OpenVDB's default). The file format stores the flags per
/// grid, so any OpenVDB reader reads the result.
void writeGridsAtomic(const std::string& path, const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& fileMeta,
                      const std::vector<int>& compression, openvdb::util::NullInterrupter* interrupter = nullptr);

/// @brief Writes the bytes that @a write puts on the stream to @a path through a temporary file beside
/// it, flushed to disk and renamed at the end, as writeGridsAtomic() does (same failure and interrupt
/// contract); an exception from @a write becomes splinevdb::Error naming @a path.
void writeFileAtomic(const std::string& path, const std::function<void(std::ostream&)>& write,
                     openvdb::util::NullInterrupter* interrupter = nullptr);

} // namespace splinevdb
