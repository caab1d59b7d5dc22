/// @file Bricks.h
/// @brief Decomposition of a field into bricks for distributed (sort-last) rendering: the k-d split
/// of the active box balanced by active voxels, the region each brick owns, the halo a brick's
/// process reads so that its coefficients and samples equal the single process's within the
/// coefficient tolerance, and the per-brick parts of the marcher's lattice box.
/// @details Bricks are inclusive index boxes aligned to the VDB leaf blocks (8^3), partitioning the
/// block-aligned active box; the bricks on its faces own the space beyond them too (ownedRegion),
/// so that every lattice point of a ray belongs to exactly one brick (docs/distributed.md).
/// @code
/// #include <splinevdb/distrib/Bricks.h>
///
/// std::vector<splinevdb::BlockCount> blocks =
///     splinevdb::activeBlockCounts(grid, grid.evalActiveVoxelBoundingBox());
/// std::vector<openvdb::CoordBBox> bricks =
///     splinevdb::splitBricks(blocks, grid.evalActiveVoxelBoundingBox(), 4);
/// const int halo =
///     splinevdb::brickHalo(1e-4, splinevdb::Filter::BSplineInterp, splinevdb::Gradient::Analytic);
/// openvdb::FloatGrid::Ptr coeff = splinevdb::buildBrickCoefficients(grid, bricks[0], halo, {});
/// @endcode
#pragma once

#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/march/RayMarcher.h>
#include <splinevdb/sample/Filter.h>

#include <openvdb/openvdb.h>

#include <cstdint>
#include <vector>

namespace splinevdb {

/// @brief Active voxels of one 8^3 block (origin a multiple of 8).
struct BlockCount {
    openvdb::Coord origin;    ///< block origin
    std::uint64_t voxels = 0; ///< active voxels in it (active tiles count every voxel)
};

/// @brief Active voxels per 8^3 block of @a grid, for the blocks that touch @a within (inclusive;
/// the blocks of blockAligned(within)), sorted by origin; blocks without active voxels are left
/// out.
std::vector<BlockCount> activeBlockCounts(const openvdb::FloatGrid& grid,
                                          const openvdb::CoordBBox& within);

/// @brief @a box grown to whole 8^3 blocks (empty stays empty).
openvdb::CoordBBox blockAligned(const openvdb::CoordBBox& box);

/// @brief Splits blockAligned(@a activeBox) into @a n bricks by a k-d tree: each node halves its
/// ranks (n/2 below, the rest above) and cuts its box on a block plane across its longest axis
/// where the active voxels of @a blocks below come closest to that share. Boxes too small to
/// cut leave the remaining ranks an empty box. Deterministic: every process computes the same.
/// @throws splinevdb::Error if @a n < 1.
std::vector<openvdb::CoordBBox> splitBricks(const std::vector<BlockCount>& blocks,
                                            const openvdb::CoordBBox& activeBox, int n);

/// @brief The region a brick owns: its voxels, extended to infinity across the faces it shares with
/// the aligned active box's.
struct OwnedRegion {
    openvdb::CoordBBox voxels; ///< inclusive index box (faces on the active box's at +-2^30); empty
                               ///< for an empty brick
    openvdb::Vec3d min{0.0}, max{0.0}; ///< continuous index box, half-open [min, max): positions
                                       ///< whose floor lies in voxels (+-inf on the outer faces)
};

/// @brief The region owned by @a brick of a split of @a activeBox (see splitBricks).
OwnedRegion ownedRegion(const openvdb::CoordBBox& brick, const openvdb::CoordBBox& activeBox);

/// @brief Halo in voxels a brick's process reads around its brick: the coefficient halo of the
/// tolerance (bspline-interp; 0 for the other filters), the stencil of filter @a f with gradient
/// @a g, and one lattice step; at least one block more than the stencil, so that the region of
/// interest decided for the blocks next to the brick sees the same data as the single process's.
int brickHalo(double relTolerance, Filter f, Gradient g);

/// @brief @a brick grown by @a halo voxels on every side (empty stays empty).
openvdb::CoordBBox haloBox(const openvdb::CoordBBox& brick, int halo);

/// @brief The B-spline coefficients a brick's process builds: those of @a data clipped to
/// haloBox(@a brick, @a halo) (as a process reading only that box holds it), by buildCoefficients.
/// @details On the brick grown by the stencil and a lattice step they equal buildCoefficients(@a
/// data) within 2 * relTolerance * dataRange when @a halo >= brickHalo(opt.relTolerance, ...) (both
/// are within the tolerance of the exact transform); a smaller halo truncates the prefilter's
/// support.
openvdb::FloatGrid::Ptr buildBrickCoefficients(const openvdb::FloatGrid& data,
                                               const openvdb::CoordBBox& brick, int halo,
                                               const CoefficientOptions& opt);

/// @brief Index box of the leaf nodes and non-background tiles of @a stencilGrid that lie in @a
/// owned (tiles clipped to it): this brick's part of the nodes from which the marcher's bounds()
/// are made.
openvdb::CoordBBox stencilNodeBox(const openvdb::FloatGrid& stencilGrid,
                                  const openvdb::CoordBBox& owned);

/// @brief Index box of the blocks and tiles of @a plainMask's mask() that lie in @a owned (tiles
/// clipped to it). For a mask built without sub-cell bounds, mask() holds every candidate block, so
/// the union over the bricks is the single process's SkipMask::candidateBox() (the default
/// framing).
openvdb::CoordBBox candidateBoxWithin(const SkipMask& plainMask, const openvdb::CoordBBox& owned);

/// @brief The marcher's lattice box (RayMarcher::bounds(), as its skip mask computes it) from the
/// union of the bricks' stencilNodeBox() and the filter @a f.
openvdb::CoordBBox latticeBoxFromNodes(const openvdb::CoordBBox& nodes, Filter f);

} // namespace splinevdb
