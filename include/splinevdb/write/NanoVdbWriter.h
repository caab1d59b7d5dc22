/// @file NanoVdbWriter.h
/// @brief Writing float grids as a NanoVDB file (.nvdb): full floats, 16-bit or variable-bit
/// quantised.
/// @details The grids are converted by NanoVDB's own nanovdb::openToNanoVDB (name, class,
/// transform, statistics and checksum included) and written uncompressed with
/// nanovdb::io::writeGrids through a temporary file renamed into place (writeFileAtomic()).
/// Precision: Float keeps the values exactly; Fp16 stores each leaf's values as 16-bit steps
/// between the leaf's minimum and maximum (error at most half a step, (max - min) / 131070); FpN
/// picks per leaf the fewest bits (1 to 16) that keep every value within an absolute tolerance. For
/// both, a leaf whose voxels all hold one value with one activity is written as a tile (a full
/// float), exactly; a leaf of one value but mixed activity goes through NanoVDB's quantiser, whose
/// scale is then 1/0 (its values still decode exactly: the step is 0). NanoVDB grids carry no file
/// metadata: what a grid holds is in its name (the coefficient grid is "<name>_bspline_coeff", see
/// coefficientGridName()).
/// @code
/// splinevdb::NanoVdbOptions o;
/// o.precision = splinevdb::NanoVdbPrecision::Fp16;
/// splinevdb::writeNanoVdbAtomic("ct.nvdb", {grid}, o);
/// @endcode
#pragma once

#include <openvdb/openvdb.h>
#include <openvdb/util/NullInterrupter.h>

#include <string>
#include <vector>

namespace splinevdb {

/// @brief Value encoding of a NanoVDB float grid.
enum class NanoVdbPrecision {
    Float, ///< 32-bit floats, exact
    Fp16,  ///< 16-bit quantisation per leaf
    FpN    ///< variable bit width per leaf within NanoVdbOptions::tolerance
};

/// @brief Parses "float|fp16|fpn"; throws splinevdb::Error listing the valid names.
NanoVdbPrecision parseNanoVdbPrecision(const std::string& name);
/// @brief Name of a precision: "float", "fp16" or "fpn".
const char* nanoVdbPrecisionName(NanoVdbPrecision p);

/// @brief Options of writeNanoVdbAtomic().
struct NanoVdbOptions {
    NanoVdbPrecision precision = NanoVdbPrecision::Float; ///< value encoding of every grid
    /// @brief FpN: largest absolute error, relative to each grid's value range (max - min of its
    /// active values and background); 1e-3 by default.
    double tolerance = 1e-3;
};

/// @brief Writes @a grids (in order) to the NanoVDB file @a path atomically.
/// @throws splinevdb::Error naming @a path: invalid tolerance, a null grid, a failed write (nothing
/// is then left behind and an existing @a path is untouched).
void writeNanoVdbAtomic(const std::string& path,
                        const std::vector<openvdb::FloatGrid::ConstPtr>& grids,
                        const NanoVdbOptions& opt = {},
                        openvdb::util::NullInterrupter* interrupter = nullptr);

} // namespace splinevdb
