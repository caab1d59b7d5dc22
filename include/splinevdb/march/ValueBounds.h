/// @file ValueBounds.h
/// @brief Bounds of stored values and of a filter's reconstruction over index boxes: what the skip
/// mask (SkipMask.h) decides from.
/// @details For the convex filters the reconstruction over a box of floor positions lies within the
/// stored range of the box dilated by the filter's value stencil; for Catmull-Rom and Mitchell that
/// range is widened about its midpoint by (max_t sum_i |w_i(t)|)^3 (docs/bspline.md §8). Every
/// bound also covers the float rounding of the sampler's weighted sums.
/// @code
/// #include <splinevdb/march/ValueBounds.h>
///
/// const splinevdb::ValueRange r = splinevdb::reconstructionBound(
///     sampler.stencilGrid(), sampler.filter(), openvdb::CoordBBox(o, o.offsetBy(7)));
/// if (!(r.lo <= iso && iso <= r.hi)) {
///     // no sample whose floor lies in the block crosses iso
/// }
/// @endcode
#pragma once

#include <splinevdb/sample/Filter.h>
#include <splinevdb/util/ValueRange.h>

#include <openvdb/openvdb.h>

namespace splinevdb {

/// @brief Exact min/max of the values of @a grid (voxels, tiles and background) over the index box
/// @a box (inclusive).
ValueRange storedRange(const openvdb::FloatGrid& grid, const openvdb::CoordBBox& box);

/// @brief Factor (max_t sum_i |w_i(t)|)^3 by which a stencil's coefficient half-range bounds the
/// reconstruction's deviation (1 for convex filters).
double boundsWidening(Filter f);

/// @brief Bound of the reconstruction with filter @a f over sample positions whose floor lies in @a
/// floorBox.
/// @details @a stencilGrid is the grid the filter reads (Sampler::stencilGrid()); the bound also
/// covers float rounding of the weighted sums.
ValueRange reconstructionBound(const openvdb::FloatGrid& stencilGrid, Filter f,
                               const openvdb::CoordBBox& floorBox);

} // namespace splinevdb
