/// @file VdbTree.h
/// @brief Internal to io/: the walk of one grid's tree (topology, then voxel buffers) as OpenVDB
/// 10's Tree::readTopology and readBuffers read it, for the standard 5-4-3 tree types.
#pragma once

#include "VdbScanner.h"

#include <cstddef>
#include <cstdint>
#include <string>

namespace splinevdb {
namespace detail {

/// How a tree type stores its values.
struct TreeLayout {
    enum Leaf { Values, Bool, Mask };
    std::size_t valueSize = 0; ///< bytes of one value (root background and tiles, node values)
    /// bytes of one value saved as half float; 0 when the type has no half form
    std::size_t halfSize = 0;
    Leaf leaf = Values;
};

/// The layout of the standard 5-4-3 trees; false for types not walked here (points, custom).
bool treeLayout(const std::string& gridType, TreeLayout& out);

/// Walks a tree of layout @a layout from the scanner's position: its topology within the
/// scanner's current limit, then its buffers within byte @a end (the limit is left at @a end).
/// @a compression is the grid's (io::COMPRESS_* flags), @a half true when its values are saved
/// as half floats. Throws Error, naming the file and @a what, at the first thing OpenVDB 10
/// would read out of bounds, allocate absurdly for, or read misaligned.
void checkTree(Scanner& in, const TreeLayout& layout, std::uint32_t version,
               std::uint32_t compression, bool half, const std::string& what, std::uint64_t end);

} // namespace detail
} // namespace splinevdb
