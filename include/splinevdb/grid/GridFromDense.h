/// @file GridFromDense.h
/// @brief Turns a DenseVolume into a sparse OpenVDB FloatGrid (tools::copyFromDense).
#pragma once

#include <splinevdb/grid/DenseVolume.h>

#include <openvdb/openvdb.h>
#include <openvdb/util/NullInterrupter.h>

#include <string>

namespace splinevdb {

/// @brief What to do with NaN or Inf samples.
enum class NonFinitePolicy {
    Error,      ///< refuse, naming the count and the first voxel (default)
    Zero,       ///< replace with 0
    Background  ///< replace with the background value
};

/// @brief Options of gridFromDense().
struct GridOptions {
    std::string name = "density";                        ///< grid name
    float background = 0.0f;                             ///< value of the grid outside its active voxels
    float tolerance = 0.0f;                              ///< samples within this of the background become inactive background
    openvdb::GridClass gridClass = openvdb::GRID_FOG_VOLUME; ///< grid class written to the file
    NonFinitePolicy nonFinite = NonFinitePolicy::Error;  ///< NaN/Inf handling
};

/// @brief Counts of non-finite samples found in a volume.
struct NonFiniteReport {
    std::size_t count = 0;        ///< number of NaN or Inf samples
    std::array<std::size_t, 3> first{{0, 0, 0}}; ///< index of the first one (x fastest order)
};

/// @brief Scans @a vol for NaN/Inf.
NonFiniteReport findNonFinite(const DenseVolume& vol);

/// @brief Builds a FloatGrid whose voxel (i,j,k) holds element (i,j,k) of @a vol, with @a vol's geometry as transform.
/// @throws splinevdb::Error on empty volumes, or non-finite samples under NonFinitePolicy::Error.
openvdb::FloatGrid::Ptr gridFromDense(const DenseVolume& vol, const GridOptions& opt = {},
                                      openvdb::util::NullInterrupter* interrupter = nullptr);

/// @brief Copies the values of @a grid over the index box [min, min+dims) into a dense x-fastest array.
std::vector<float> denseFromGrid(const openvdb::FloatGrid& grid, const openvdb::Coord& min,
                                 const openvdb::Coord& dims);

} // namespace splinevdb
