/// @file VdbStructure.h
/// @brief Internal: a byte-level check of a .vdb file's layout before OpenVDB reads it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace splinevdb {
namespace detail {

/// @brief What the structure check learnt about one grid of a .vdb file.
struct VdbGridLayout {
    /// the grid's unique name as stored (duplicates carry a "\x1e" N suffix)
    std::string storedName;
    std::string gridType;     ///< the tree type, without a "_HalfFloat" suffix
    bool treeChecked = false; ///< true when every node and voxel buffer of the tree was checked (or
                              ///< it is an instance)
    bool instance = false;    ///< true for an instance (the grid shares another grid's tree)
};

/// @brief What the structure check learnt about a .vdb file.
struct VdbFileLayout {
    /// the seekable layout io::File writes (grids can be read one by one)
    bool hasGridOffsets = false;
    std::vector<VdbGridLayout> grids; ///< in file order
};

/// @brief Walks a .vdb file's header, metadata, transforms, tree topology and voxel-buffer
/// framing without allocating from the sizes it reads, and throws splinevdb::Error naming
/// @a path at the first thing OpenVDB 10 would read out of bounds, allocate absurdly for, or
/// read misaligned.
/// @details Trees of the standard types (float, double, int32, int64, vec3s, vec3d, vec3i,
/// bool, mask; 5-4-3 configuration; full or half precision) are walked node by node: root
/// tiles and children (origins aligned and unique), internal-node masks and values, leaf
/// masks, and every compressed block's header (its declared size must match what the node
/// holds, since OpenVDB 10's bloscFromStream copies a negative "uncompressed" size without a
/// check). Other tree types are reported with treeChecked = false and must not be loaded.
VdbFileLayout checkVdbStructure(const std::string& path);

} // namespace detail
} // namespace splinevdb
