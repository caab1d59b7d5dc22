/// @file SparseCoefficients.h
/// @brief Sparse interpolating cubic B-spline coefficients of a FloatGrid, stored as a VDB grid.
///
/// The field of a FloatGrid is its value at every voxel (active or not, tiles
/// included), equal to the background far away. Its coefficient grid holds the
/// direct B-spline transform of that field on the infinite lattice
/// (docs/bspline.md §2-3): only within a halo of H voxels (box distance) of the
/// active voxels; beyond it coefficients equal the background (or the grid's
/// constant tile values) to within the tolerance, and are not stored.
/// @par Example
/// @code
/// splinevdb::CoefficientOptions opt;
/// opt.relTolerance = 1e-3; // halo from the tolerance
/// openvdb::FloatGrid::Ptr c = splinevdb::buildCoefficients(*grid, opt);
/// splinevdb::Sampler s(*grid, c.get(), splinevdb::Filter::BSplineInterp,
///                      splinevdb::Gradient::Analytic);
/// // or reuse coefficients stored beside the grid in a file:
/// auto stored = splinevdb::findCoefficients(grids, grid->getName(), 1e-3);
/// @endcode
#pragma once

#include <openvdb/openvdb.h>
#include <openvdb/util/NullInterrupter.h>

#include <string>

namespace splinevdb {

/// @brief Options of buildCoefficients().
struct CoefficientOptions {
    /// @brief Tolerance relative to max|f - background| of the data: sets the halo H
    /// (docs/bspline.md §3).
    double relTolerance = 1e-6;
    /// @brief Halo in voxels; 0 derives it from relTolerance with coefficientHalo().
    int halo = 0;
    /// @brief Optional region of interest (index space of the data): only coefficient
    /// leaves that touch an active voxel or tile of it are computed and kept; the rest
    /// are dropped (they read as the background). A renderer passes the blocks a ray
    /// can see (near the iso value, or with non-zero opacity), dilated by the stencil.
    const openvdb::MaskGrid* region = nullptr;
};

/// @brief Metadata a coefficient grid carries, so readers can reuse it.
struct CoefficientInfo {
    std::string sourceGrid;    ///< name of the grid the coefficients belong to
    std::string kind;          ///< "bspline-interp"
    double relTolerance = 0.0; ///< tolerance it was built with
    int halo = 0;              ///< halo H in voxels
    double dataRange = 0.0;    ///< max|f - background| of the source when built
    bool partial = false;      ///< built for a region of interest only (not reusable elsewhere)
};

/// @brief Metadata keys on a coefficient grid.
namespace coeffmeta {
constexpr const char* kSource = "splinevdb_coefficients_of"; ///< source grid name (string)
constexpr const char* kKind = "splinevdb_coefficient_kind";  ///< "bspline-interp" (string)
/// relative tolerance (double)
constexpr const char* kTolerance = "splinevdb_coefficient_tolerance";
constexpr const char* kHalo = "splinevdb_coefficient_halo"; ///< halo in voxels (int)
/// max|f-b| of the source (double)
constexpr const char* kRange = "splinevdb_coefficient_data_range";
/// true when built for a region only (bool)
constexpr const char* kPartial = "splinevdb_coefficient_partial";
} // namespace coeffmeta

/// @brief Name given to the coefficient grid of grid @a source.
std::string coefficientGridName(const std::string& source);

/// @brief Largest |value - background| over all values of @a grid (active, inactive and tiles).
double dataRange(const openvdb::FloatGrid& grid);

/// @brief Builds the sparse interpolating B-spline coefficients of @a data (TBB-parallel over
/// leaves).
/// @details Topology: the active voxels of @a data (active tiles voxelized) dilated
/// by H (box distance); inactive tiles (e.g. a level set's interior) stay tiles
/// holding their value, which is their coefficient. Every voxel of an output leaf,
/// active or not, holds its computed coefficient. The separable transform runs
/// line by line through runs of consecutive output leaves (and the leaves within
/// H of them), each line filtered by the exact recursion through its run plus H
/// voxels of field beyond either end, so the result matches a global dense
/// transform of the field embedded in its background within relTolerance *
/// dataRange (a region of interest cuts lines short: there the halo sets the error).
/// Background and transform are those of @a data; name from coefficientGridName();
/// metadata as in CoefficientInfo. Throws splinevdb::Error on non-finite values.
openvdb::FloatGrid::Ptr buildCoefficients(const openvdb::FloatGrid& data,
                                          const CoefficientOptions& opt = {},
                                          openvdb::util::NullInterrupter* interrupter = nullptr);

/// @brief Reads the splinevdb metadata of a grid; false if it is not a coefficient grid.
bool coefficientInfo(const openvdb::GridBase& grid, CoefficientInfo& info);

/// @brief Finds, among @a grids, the complete (not partial) coefficient grid of @a sourceName built
/// with tolerance <= @a maxRelTolerance.
/// @return null when there is none.
openvdb::FloatGrid::Ptr findCoefficients(const openvdb::GridPtrVec& grids,
                                         const std::string& sourceName, double maxRelTolerance);

} // namespace splinevdb
