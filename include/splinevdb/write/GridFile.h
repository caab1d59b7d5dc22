/// @file GridFile.h
/// @brief Reading and atomically writing .vdb files, with errors that name the file.
#pragma once

#include <openvdb/openvdb.h>

#include <string>

namespace splinevdb {

/// @brief Initialises OpenVDB once (idempotent, thread-safe).
void initialize();

/// @brief Reads every grid of a .vdb file.
/// @throws splinevdb::Error naming the file when it is missing, not a VDB, or truncated.
openvdb::GridPtrVec readGrids(const std::string& path);

/// @brief The grids and the file-level metadata of a .vdb file.
struct VdbFileContents {
    openvdb::GridPtrVec grids;     ///< every grid, fully loaded
    openvdb::MetaMap::Ptr metadata; ///< file-level metadata (never null)
};

/// @brief Reads every grid and the file-level metadata of a .vdb file.
/// @throws splinevdb::Error naming the file when it is missing, not a VDB, or truncated.
VdbFileContents readVdbFile(const std::string& path);

/// @brief Returns grid @a name of @a grids as a FloatGrid, or the first FloatGrid when @a name is empty.
/// @throws splinevdb::Error (mentioning @a path) when there is no such grid or it is not float.
openvdb::FloatGrid::Ptr selectFloatGrid(const openvdb::GridPtrVec& grids, const std::string& name,
                                        const std::string& path);

/// @brief Writes @a grids to @a path through a temporary file beside it, renamed at the end.
/// @details On any failure the temporary file is removed and an existing @a path is untouched.
/// @param compression openvdb::io::COMPRESS_* flags, or -1 for OpenVDB's default (blosc when built with it, else zip).
void writeGridsAtomic(const std::string& path, const openvdb::GridCPtrVec& grids,
                      const openvdb::MetaMap& fileMeta = openvdb::MetaMap(), int compression = -1);

} // namespace splinevdb
