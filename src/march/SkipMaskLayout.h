// Private to src/march/ (and the tests that check the bounds): the layout of the bounds a SkipMask
// keeps inside its marked 8^3 blocks, which the lattice walker (LatticeWalker.h) reads per sample.
//
// Per block, a voxel of Cells::index at (origin >> 3) holds either an index into subCells (and
// voxels) or a sentinel: kQuietBlockAbove / kQuietBlockBelow for an unmarked block whose whole
// bound is quiet (on that side of the reference), -1 (the background) for no bounds (treat as
// all interesting). A block is quiet alike when all its sub-cells are quiet on one side, or when
// it lies wholly inside a quiet 128^3 region.
#pragma once

#include <splinevdb/march/SkipMask.h>

#include <openvdb/openvdb.h>

#include <cstdint>
#include <vector>

namespace splinevdb {
namespace skipmask {

/// Cells::index value of an unmarked block whose bound lies above the reference.
constexpr int kQuietBlockAbove = -2;
/// Cells::index value of an unmarked block whose bound lies below the reference.
constexpr int kQuietBlockBelow = -3;

/// The 4x4x4 sub-cells of 2^3 floor positions inside one marked 8^3 block.
/// Bit (sx << 4) | (sy << 2) | sz stands for the floor positions origin + 2 * (sx, sy, sz) +
/// {0,1}^3.
struct SubCells {
    std::uint64_t interesting = ~std::uint64_t(0); ///< the sub-cell's bound is interesting
    std::uint64_t below = 0;                       ///< quiet and its bound lies below the reference
};

/// Which floor positions of a marked 8^3 block have an interesting bound. The bound of one floor
/// position c is over the stencil the filter reads for samples whose floor is c (4^3 values for
/// the cubic filters), so it holds for those samples only, not on the closed voxel [c, c + 1].
/// Bit ((y & 7) << 3) | (z & 7) of word x & 7 stands for the position (x, y, z); positions
/// outside the interesting sub-cells are 0 (quiet as their sub-cell).
struct VoxelBits {
    /// per x row of the block: 8 y x 8 z bits
    std::uint64_t interesting[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    /// quiet and the bound lies below the reference
    std::uint64_t below[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    /// True when floor position @a ip (inside this block) has an interesting bound.
    bool at(const openvdb::Coord& ip) const
    {
        return (interesting[ip.x() & 7] >> (((ip.y() & 7) << 3) | (ip.z() & 7))) & 1;
    }
    /// True when floor position @a ip is quiet with its bound below the reference.
    bool belowAt(const openvdb::Coord& ip) const
    {
        return (below[ip.x() & 7] >> (((ip.y() & 7) << 3) | (ip.z() & 7))) & 1;
    }
};

/// The bounds inside the blocks of a SkipMask built with a reference.
struct Cells {
    /// per block (origin >> 3): index into subCells, a sentinel, or -1
    openvdb::Int32Grid::Ptr index;
    std::vector<SubCells> subCells; ///< of the blocks with a quiet sub-cell or position
    std::vector<VoxelBits> voxels;  ///< indexed like subCells; empty unless built with voxels
    bool hasVoxels = false;         ///< built with per-position bounds
};

/// Bit of SubCells for floor position @a ip (of its 8^3 block).
inline int subCellBit(const openvdb::Coord& ip)
{
    return (((ip.x() & 7) >> 1) << 4) | (((ip.y() & 7) >> 1) << 2) | ((ip.z() & 7) >> 1);
}

/// Sub-cell bits of the 4^3 quadrant q = (qx << 2) | (qy << 1) | qz of a block.
constexpr std::uint64_t quadrantMask(int q)
{
    std::uint64_t m = 0;
    for (int d = 0; d < 8; ++d) {
        const int sx = 2 * ((q >> 2) & 1) + ((d >> 2) & 1),
                  sy = 2 * ((q >> 1) & 1) + ((d >> 1) & 1), sz = 2 * (q & 1) + (d & 1);
        m |= std::uint64_t(1) << ((sx << 4) | (sy << 2) | sz);
    }
    return m;
}
/// quadrantMask of each quadrant.
constexpr std::uint64_t kQuadrant[8] = {quadrantMask(0), quadrantMask(1), quadrantMask(2),
                                        quadrantMask(3), quadrantMask(4), quadrantMask(5),
                                        quadrantMask(6), quadrantMask(7)};
/// The quadrant of the block holding sub-cell @a bit.
inline std::uint64_t quadrantOf(int bit)
{
    return kQuadrant[((bit >> 3) & 4) | ((bit >> 2) & 2) | ((bit >> 1) & 1)];
}

} // namespace skipmask
} // namespace splinevdb
