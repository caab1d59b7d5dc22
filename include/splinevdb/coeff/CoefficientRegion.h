/// @file CoefficientRegion.h
/// @brief Region builds of the coefficients: the blocks a mode can see (coefficientRegion), the
/// blocks a build without region computes (fullBuildLeaves), and the data values in the blocks a
/// region build drops (fillDroppedLeaves).
/// @details
/// @code
/// #include <splinevdb/coeff/CoefficientRegion.h>
///
/// std::size_t candidates = 0;
/// auto region = splinevdb::coefficientRegion(
///     grid, [iso](float lo, float hi) { return lo <= iso && iso <= hi; }, candidates);
/// splinevdb::CoefficientOptions opt;
/// opt.region = region.get(); // null: every block
/// auto coeff = splinevdb::buildCoefficients(grid, opt);
/// if (region) splinevdb::fillDroppedLeaves(*coeff, grid);
/// @endcode
#pragma once

#include <splinevdb/util/ValueRange.h>

#include <openvdb/openvdb.h>

#include <cstddef>
#include <functional>

namespace splinevdb {

/// @brief Whether values in [lo, hi] can matter (the form of SkipMask::Predicate).
using ValuePredicate = std::function<bool(float lo, float hi)>;

/// Region of interest for the coefficients: the data leaves whose values over the leaf
/// dilated by the cubic stencil (plus one voxel), widened by half their extent, satisfy @a pred,
/// and the data tiles whose value does, dilated by 3 voxels so that every sample of a candidate
/// block reads only computed coefficients. Null when everything can matter (background
/// interesting).
/// @a candidates is set to the number of data leaves kept.
openvdb::MaskGrid::Ptr coefficientRegion(const openvdb::FloatGrid& grid, const ValuePredicate& pred,
                                         std::size_t& candidates);

/// Leaves a build without region computes: the data topology dilated by the halo @a H (box
/// distance).
std::size_t fullBuildLeaves(const openvdb::FloatGrid& grid, int H);

/// Makes the coefficient leaves that a region build dropped read as the data there (a
/// copy of the data leaf, or the data's constant tile value) instead of the background,
/// so that the skip mask and the reconstruction see no false crossings at the region's
/// edge: a convex combination of data values outside the region stays in a range
/// the mode cannot see. Returns the number of leaves so replaced.
std::size_t fillDroppedLeaves(openvdb::FloatGrid& coeff, const openvdb::FloatGrid& data);

} // namespace splinevdb
