/// @file CoefficientRegion.h
/// @brief Region builds of the coefficients: the blocks a mode can see (coefficientRegion), the
/// blocks a build without region computes (fullBuildLeaves), the region's part of stored
/// coefficients (copyCoefficientRegion), and the data values in the blocks a region build drops
/// (fillDroppedLeaves).
/// @details
/// @code
/// #include <splinevdb/coeff/CoefficientRegion.h>
///
/// std::size_t candidates = 0;
/// auto region = splinevdb::coefficientRegion(grid, [iso](float lo, float hi) { return lo <= iso && iso <= hi; },
///                                            candidates);
/// splinevdb::CoefficientOptions opt;
/// opt.region = region.get(); // null: every block
/// auto coeff = splinevdb::buildCoefficients(grid, opt);
/// if (region) splinevdb::fillDroppedLeaves(*coeff, grid);
/// // or, with a full coefficient grid read from a file (delay-loaded: only the region is read)
/// auto part = splinevdb::copyCoefficientRegion(*stored, grid, *region);
/// splinevdb::fillDroppedLeaves(*part, grid);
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
/// dilated by the cubic stencil (plus one voxel), widened by half their extent, satisfy @a pred, and the data tiles whose
/// value does, dilated by 3 voxels so that every sample of a candidate block reads only
/// computed coefficients. Null when everything can matter (background interesting).
/// @a candidates is set to the number of data leaves kept.
openvdb::MaskGrid::Ptr coefficientRegion(const openvdb::FloatGrid& grid, const ValuePredicate& pred,
                                         std::size_t& candidates);

/// Leaves a build without region computes: the data topology dilated by the halo @a H (box distance).
std::size_t fullBuildLeaves(const openvdb::FloatGrid& grid, int H);

/// The coefficients a region build of @a data for @a region would compute, taken from @a stored,
/// a full build of @a data (findCoefficients): the region build's leaves (the same topology, at
/// the stored halo), each a copy of the stored leaf there, or the stored tile or background value.
/// No other leaf of @a stored is accessed, so a delay-loaded @a stored reads only these from its
/// file. The result is marked partial (CoefficientInfo::partial). Copies run in parallel.
/// @throws splinevdb::Error when @a stored is not a coefficient grid.
openvdb::FloatGrid::Ptr copyCoefficientRegion(const openvdb::FloatGrid& stored, const openvdb::FloatGrid& data,
                                              const openvdb::MaskGrid& region);

/// Makes the coefficient leaves that a region build dropped read as the data there (a
/// copy of the data leaf, or the data's constant tile value) instead of the background,
/// so that the skip mask and the reconstruction see no false crossings at the region's
/// edge: a convex combination of data values outside the region stays in a range
/// the mode cannot see. Returns the number of leaves so replaced.
std::size_t fillDroppedLeaves(openvdb::FloatGrid& coeff, const openvdb::FloatGrid& data);

} // namespace splinevdb
