// Private to coeff/: the exact box-distance (Chebyshev) dilation of a tree's active voxels,
// computed on leaf value masks.
#pragma once

#include <openvdb/openvdb.h>

#include <utility>
#include <vector>

namespace splinevdb {
namespace detail {

/// A leaf-sized cell (origin divided by 8) and the active voxels it holds.
using LeafMask = std::pair<openvdb::Coord, openvdb::util::NodeMask<3>>;

/// @brief The active voxels of @a tree (active tiles included) dilated by @a H voxels in box
/// distance: a voxel is on when some active voxel lies within H of it along every axis.
/// @details The same set as @a H iterations of openvdb::tools::dilateActiveValues with
/// NN_FACE_EDGE_VERTEX and EXPAND_TILES, computed as three separable one-axis dilations on
/// the 512-bit leaf masks (each a few shifts and ORs per 64-bit word), in parallel over leaves.
/// Returns the cells whose mask is not empty, sorted by cell. @a H >= 0.
std::vector<LeafMask> boxDilatedLeafMasks(const openvdb::FloatTree& tree, int H);

} // namespace detail
} // namespace splinevdb
