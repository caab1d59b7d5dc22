// Private to coeff/: the leaf topology of a coefficient grid, made before the line passes fill
// its values (docs/bspline.md §3, the halo).
#pragma once

#include <openvdb/openvdb.h>

#include <vector>

namespace splinevdb {
namespace detail {

/// @brief Leaves with every value @a value (all active or all inactive), made in parallel (their
/// buffers are first touched there) and linked into @a tree serially, each replacing a tile.
/// @a cells are leaf indices (leaf origin / 8).
void addLeaves(openvdb::FloatTree& tree, const std::vector<openvdb::Coord>& cells, float value,
               bool active);

/// @brief The output topology of a full build: @a data's inactive tiles, its leaves, and its active
/// voxels (active tiles voxelized) dilated by @a H in box distance, as leaves whose value masks
/// are that set. Leaf values are left at the background: the passes overwrite every one.
openvdb::FloatGrid::Ptr dilatedTopology(const openvdb::FloatGrid& data, int H);

/// @brief The output topology of a region build: @a data's tiles, and every leaf of @a region (a
/// leaf with an active voxel, or a leaf-sized piece of an active tile) that has data within @a H
/// voxels (a data leaf, or a value other than the background, within ceil(H/8) leaves), all of
/// its voxels active. Leaf values are left at the background: the passes overwrite every one.
openvdb::FloatGrid::Ptr regionTopology(const openvdb::FloatGrid& data,
                                       const openvdb::MaskGrid& region, int H);

/// @brief The leaf indices @a cells (sorted, unique) dilated by @a R leaves along z, and also
/// along y when @a alongY; sorted and unique.
std::vector<openvdb::Coord> dilatedCells(const std::vector<openvdb::Coord>& cells, int R,
                                         bool alongY);

} // namespace detail
} // namespace splinevdb
