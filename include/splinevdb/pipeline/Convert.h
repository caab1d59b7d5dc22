/// @file Convert.h
/// @brief The read -> grid -> (coefficients) -> write pipeline behind `splinevdb convert`.
/// @details
/// @code
/// #include <splinevdb/pipeline/Convert.h>
///
/// splinevdb::ConvertOptions opt;
/// opt.coefficients = true; // also store the interpolating B-spline coefficients
/// splinevdb::ConvertResult r = splinevdb::convertToVdb("ct.nii.gz", "ct.vdb", opt);
/// @endcode
#pragma once

#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/grid/GridFromDense.h>
#include <splinevdb/grid/ValueTransform.h>
#include <splinevdb/read/VolumeReader.h>
#include <splinevdb/util/Phases.h>
#include <splinevdb/write/NanoVdbWriter.h>

#include <openvdb/openvdb.h>
#include <openvdb/util/NullInterrupter.h>

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <utility>

namespace splinevdb {

/// @brief File-level metadata keys written by convertToVdb().
namespace filemeta {
/// splinevdb version that wrote the file (string)
constexpr const char* kVersion = "splinevdb_version";
/// input's name (sourceFileName()), or its path as given with ConvertOptions::keepSourcePath
/// (string)
constexpr const char* kSourceFile = "splinevdb_source_file";
/// "raw", "npy", "npz", "nrrd", "nifti1", "nifti2", "analyze", "metaimage", "tiff", "dicom"
/// (string)
constexpr const char* kSourceFormat = "splinevdb_source_format";
/// element type in the input, e.g. "i16" (string)
constexpr const char* kSourceType = "splinevdb_source_type";
/// input dims x,y,z (vec3i)
constexpr const char* kSourceDims = "splinevdb_source_dims";
/// axis order of the input array, "zyx" or "xyz" (string)
constexpr const char* kSourceAxes = "splinevdb_source_axes";
/// smallest value the data grid holds: its active values and background, after every value
/// transform (double)
constexpr const char* kValueMin = "splinevdb_value_min";
/// largest value the data grid holds (double)
constexpr const char* kValueMax = "splinevdb_value_max";
/// smallest finite input value, after the file's own scaling (double)
constexpr const char* kSourceValueMin = "splinevdb_source_value_min";
/// largest finite input value (double)
constexpr const char* kSourceValueMax = "splinevdb_source_value_max";
/// background of the data grid (double)
constexpr const char* kBackground = "splinevdb_background";
/// how it was chosen: "given", "zero", "boundary" or "minimum", see defaultBackground() (string)
constexpr const char* kBackgroundRule = "splinevdb_background_rule";
/// world convention of the transform: "RAS", "LPS" or "file" (string)
constexpr const char* kWorld = "splinevdb_world";
/// convention stated by the input file, "" if none (string)
constexpr const char* kSourceSpace = "splinevdb_source_space";
/// world units, e.g. "mm" (string, when known)
constexpr const char* kUnits = "splinevdb_units";
/// value = stored * slope + intercept was applied (double)
constexpr const char* kRescaleSlope = "splinevdb_rescale_slope";
/// intercept of the rescale applied (double)
constexpr const char* kRescaleIntercept = "splinevdb_rescale_intercept";
/// transforms applied to the values in order, e.g. "threshold 10,inf; normalize 0,255; non-finite
/// 0; levelset 0.5,3" (string)
constexpr const char* kValueTransform = "splinevdb_value_transform";
/// isovalue the level set was built from (double)
constexpr const char* kIso = "splinevdb_levelset_iso";
/// level set half width in voxels (double)
constexpr const char* kBand = "splinevdb_levelset_band";
/// non-finite samples replaced (int64, only when > 0)
constexpr const char* kNonFinite = "splinevdb_nonfinite_replaced";
} // namespace filemeta

/// @brief Output encoding of the grid values.
struct OutputOptions {
    bool half = false;                ///< save float values as 16-bit half floats
    std::string compression = "auto"; ///< "auto" (kCompressionAuto: blosc where it pays), "blosc",
                                      ///< "zip", "none", or "" for OpenVDB's default
    /// @brief Compression of the coefficient grid, by the same names. Coefficients are
    /// incompressible floats (blosc saves about 5% of their size at several times the write
    /// and read cost), so they are stored raw by default.
    std::string coefficientCompression = "none";
    /// @brief Write a NanoVDB file instead of a .vdb (also chosen by an output name ending in
    /// .nvdb). It holds the data grid and, with ConvertOptions::coefficients, the coefficient grid;
    /// no file metadata.
    bool nanovdb = false;
    NanoVdbOptions nano; ///< precision of the NanoVDB grids
};

/// @brief Everything `convert` needs besides the two paths.
struct ConvertOptions {
    ReadOptions read; ///< input format, raw layout, axes, geometry
    GridOptions grid; ///< grid name, tolerance, class, non-finite policy (its background must stay
                      ///< 0: see background)
    std::optional<float> background; ///< background of the grid; unset: defaultBackground() of the
                                     ///< values as stored (0 when none is below 0)
    bool coefficients = false;   ///< also store the sparse interpolating B-spline coefficient grid
    CoefficientOptions coeff;    ///< options of the coefficient grid
    ValueOptions values;         ///< rescale, threshold, normalize, invert
    std::optional<double> iso;   ///< with grid.gridClass == GRID_LEVEL_SET: the isovalue whose
                                 ///< surface becomes the level set (inside: values above it)
    std::optional<double> band;  ///< level set half width in voxels (default: 2 for the cubic
                                 ///< stencil + the coefficient halo)
    OutputOptions output;        ///< half floats, compression
    bool keepSourcePath = false; ///< store the input path as given in the metadata, not only its
                                 ///< name (which may reveal directories)
};

/// @brief What convertToVdb() produced.
struct ConvertResult {
    std::array<std::size_t, 3> dims{{0, 0, 0}}; ///< input dims x, y, z
    std::string sourceFormat;                   ///< "raw" or "npy"
    std::string sourceType;                     ///< element type of the input
    std::string world;     ///< world convention of the output: "RAS", "LPS" or "file"
    double minValue = 0.0; ///< smallest finite input value
    double maxValue = 0.0; ///< largest finite input value
    /// smallest value the written grid holds (active values and background)
    double storedMin = 0.0;
    double storedMax = 0.0;  ///< largest value the written grid holds
    float background = 0.0f; ///< background of the written data grid (before a level set rebuild)
    /// "given", "zero", "boundary" or "minimum" (see defaultBackground())
    std::string backgroundRule;
    std::size_t nonFinite = 0;              ///< non-finite samples in the input
    openvdb::Index64 activeVoxels = 0;      ///< active voxels of the data grid
    openvdb::Index64 coefficientVoxels = 0; ///< active voxels of the coefficient grid (0 if none)
    PhaseTimes phases; ///< wall time of each phase (read + grid, level set, coefficients, write)
};

/// @brief What the metadata records of input @a input by default: its last path component
/// ("scans/ct.nii.gz" gives "ct.nii.gz", "dicom/series/" gives "series"); for a glob of TIFF slices
/// the directory's name and the pattern ("ct/slices/z*.tif" gives "slices/z*.tif").
std::string sourceFileName(const std::string& input);

/// @brief Checks an output path before any work: it must end in .vdb or .nvdb (with @a nanovdb: any
/// name but .vdb), its directory must exist, and it must not be the input file. Throws
/// splinevdb::Error naming the offending file.
void checkOutputPath(const std::string& input, const std::string& output, bool nanovdb = false);

/// @brief Default level set half width: 2 voxels for a cubic stencil plus the B-spline coefficient
/// halo of @a relTolerance.
double defaultLevelSetBand(double relTolerance);

/// @brief Reads @a input, builds the grid (and coefficients), writes @a output atomically with file
/// metadata (a .vdb), or as NanoVDB grids (OutputOptions::nanovdb or a name ending in .nvdb).
/// @details On any error nothing is written and an existing @a output is left untouched.
/// @throws splinevdb::Error naming the file concerned.
ConvertResult convertToVdb(const std::string& input, const std::string& output,
                           const ConvertOptions& opt,
                           openvdb::util::NullInterrupter* interrupter = nullptr);

} // namespace splinevdb
