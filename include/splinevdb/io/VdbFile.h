/// @file VdbFile.h
/// @brief Reading .vdb files after a check of their structure, with errors that name the file;
/// initialize() for OpenVDB. Writing is write/GridFile.h.
/// @details
/// @code
/// #include <splinevdb/io/VdbFile.h>
///
/// // throws Error naming the file
/// splinevdb::VdbFileContents file = splinevdb::readVdbFile("in.vdb");
/// openvdb::FloatGrid::Ptr density = splinevdb::selectFloatGrid(file.grids, "density", "in.vdb");
/// // a part only: the grids' metadata, then one grid clipped to an index box
/// splinevdb::VdbFileContents meta = splinevdb::readVdbMetadata("in.vdb");
/// openvdb::FloatGrid::Ptr part = splinevdb::readFloatGridClipped(
///     "in.vdb", "density", openvdb::CoordBBox({0, 0, 0}, {63, 63, 63}));
/// @endcode
#pragma once

#include <openvdb/openvdb.h>

#include <string>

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
    /// every grid in file order, fully loaded (except those marked kMetaTreeNotLoaded)
    openvdb::GridPtrVec grids;
    openvdb::MetaMap::Ptr metadata; ///< file-level metadata (never null)
};

/// @brief Reads every grid and the file-level metadata of a .vdb file.
/// @details The file's layout is walked first (header, metadata, transforms, every tree node and
/// voxel block's size), so a truncated or corrupt file is an error, never an overrun in OpenVDB.
/// @throws splinevdb::Error naming the file when it is missing, not a VDB, truncated or corrupt.
VdbFileContents readVdbFile(const std::string& path);

/// @brief The grids' metadata and transforms (empty trees) and the file-level metadata, after the
/// structure check of readVdbFile; the file's statistics (file_bbox_min/max, file_voxel_count) are
/// in each grid's metadata when the writer stored them.
/// @throws splinevdb::Error naming the file when it is missing, not a VDB, truncated or corrupt.
VdbFileContents readVdbMetadata(const std::string& path);

/// @brief Reads the float grid @a name clipped to the inclusive index box @a box: voxels and tiles
/// outside it are the background (inactive), those inside are as stored.
/// @details OpenVDB reads the tree's buffers with a bounding box (io::File::readGrid), keeping only
/// the nodes that touch it, so the memory is that of the part; the structure check runs first.
/// @throws splinevdb::Error naming the file when it cannot be read or @a name is not a float grid
/// of it.
openvdb::FloatGrid::Ptr readFloatGridClipped(const std::string& path, const std::string& name,
                                             const openvdb::CoordBBox& box);

/// @brief Returns grid @a name of @a grids as a FloatGrid, or the first FloatGrid when @a name is
/// empty.
/// @throws splinevdb::Error (mentioning @a path) when there is no such grid or it is not float.
openvdb::FloatGrid::Ptr selectFloatGrid(const openvdb::GridPtrVec& grids, const std::string& name,
                                        const std::string& path);

} // namespace splinevdb
