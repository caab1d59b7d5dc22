/// @file LevelSet.h
/// @brief Narrow-band level sets: built from a scalar field's isosurface, and widened.
/// @details
/// @code
/// #include <splinevdb/grid/LevelSet.h>
///
/// // the surface where the density equals 0.5, as a level set 3 voxels wide on either side
/// openvdb::FloatGrid::Ptr ls = splinevdb::levelSetFromIsovalue(*density, 0.5, 3.0);
/// // wider for a cubic stencil: 6 voxels on either side
/// openvdb::FloatGrid::Ptr wide = splinevdb::widenLevelSet(*ls, 6);
/// @endcode
#pragma once

#include <openvdb/openvdb.h>

namespace splinevdb {

/// @brief The signed distance level set of the isosurface @a iso of @a grid's field, @a band voxels
/// wide on either side (tools::levelSetRebuild), in @a grid's transform.
/// @details Negative inside, where the field exceeds @a iso. The result is unnamed and of class
/// GRID_UNKNOWN as levelSetRebuild returns it; it is empty when the field does not cross @a iso.
/// @throws std::exception from OpenVDB when the rebuild fails.
openvdb::FloatGrid::Ptr levelSetFromIsovalue(const openvdb::FloatGrid& grid, double iso,
                                             double band);

/// @brief A copy of the level set @a ls dilated to @a halfWidth voxels on either side and
/// renormalised (tools::LevelSetTracker::resize): the zero crossing is kept as stored, the new
/// layers solve |grad| = 1.
openvdb::FloatGrid::Ptr widenLevelSet(const openvdb::FloatGrid& ls, openvdb::Index halfWidth);

} // namespace splinevdb
