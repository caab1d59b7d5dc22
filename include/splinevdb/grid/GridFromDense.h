/// @file GridFromDense.h
/// @brief Turns a DenseVolume into a sparse OpenVDB FloatGrid (tools::copyFromDense).
/// @par Example
/// @code
/// splinevdb::GridOptions opt;
/// opt.background = -1024.0f;   // air in a CT
/// opt.tolerance = 0.5f;        // samples within 0.5 of it stay inactive background
/// openvdb::FloatGrid::Ptr grid = splinevdb::gridFromDense(volume, opt);
/// @endcode
#pragma once

#include <splinevdb/grid/DenseVolume.h>

#include <openvdb/openvdb.h>
#include <openvdb/util/NullInterrupter.h>

#include <array>
#include <string>
#include <vector>

namespace splinevdb {

/// @brief What to do with NaN or Inf samples.
enum class NonFinitePolicy {
    Error,     ///< refuse, naming the count and the first voxel (default)
    Zero,      ///< replace with 0
    Background ///< replace with the background value
};

/// @brief Options of gridFromDense().
struct GridOptions {
    std::string name = "density"; ///< grid name
    float background = 0.0f;      ///< value of the grid outside its active voxels
    float tolerance = 0.0f; ///< samples within this of the background become inactive background
    openvdb::GridClass gridClass = openvdb::GRID_FOG_VOLUME; ///< grid class written to the file
    NonFinitePolicy nonFinite = NonFinitePolicy::Error;      ///< NaN/Inf handling
};

/// @brief Counts of non-finite samples found in a volume.
struct NonFiniteReport {
    std::size_t count = 0;                       ///< number of NaN or Inf samples
    std::array<std::size_t, 3> first{{0, 0, 0}}; ///< index of the first one (x fastest order)
};

/// @brief The background a converted grid gets, and the rule that gave it.
struct BackgroundChoice {
    float value = 0.0f; ///< the background value
    /// "given" (asked for), "zero", "boundary" or "minimum" (see defaultBackground())
    std::string rule;
};

/// @brief The background of a volume when none is asked for.
/// @details @a lo is the smallest value the grid will store and @a faces the values on the volume's
/// six boundary faces (non-finite entries are ignored). The rule, in order:
/// - "zero": 0 when no value is below 0 (or there is none), as for densities, intensities and
///   masks;
/// - "boundary": else the most common value on the boundary faces, when it covers at least a
///   quarter of them (CT's air or the padding outside the scanned field, the 0 around a signed
///   field);
/// - "minimum": else @a lo, the smallest value, so that the background lies below all the data.
BackgroundChoice defaultBackground(double lo, std::vector<float> faces);

/// @brief Calls @a f(i, j, k) for every voxel on the six boundary faces of a box of @a dims voxels,
/// each once.
template <typename F> void forEachFaceVoxel(const std::array<std::size_t, 3>& dims, F&& f)
{
    const std::size_t nx = dims[0], ny = dims[1], nz = dims[2];
    if (nx == 0 || ny == 0 || nz == 0) return;
    for (std::size_t k = 0; k < nz; ++k) {
        const bool kFace = k == 0 || k + 1 == nz;
        for (std::size_t j = 0; j < ny; ++j) {
            if (kFace || j == 0 || j + 1 == ny) {
                for (std::size_t i = 0; i < nx; ++i) f(i, j, k);
            } else {
                f(std::size_t(0), j, k);
                if (nx > 1) f(nx - 1, j, k);
            }
        }
    }
}

/// @brief A read-only view of a dense float volume held elsewhere (x fastest), e.g. a numpy array's
/// buffer.
/// @details Element (i,j,k) is values[i + dims[0]*(j + dims[1]*k)]; the buffer must hold
/// dims[0]*dims[1]*dims[2] floats and outlive the call it is given to.
struct DenseVolumeView {
    const float* values = nullptr;              ///< first element
    std::array<std::size_t, 3> dims{{0, 0, 0}}; ///< number of samples along x, y, z
    VolumeGeometry geometry;                    ///< index-to-world geometry
    std::string sourceFile; ///< named in error messages ("" when the values come from no file)
};

/// @brief Scans @a vol for NaN/Inf.
NonFiniteReport findNonFinite(const DenseVolume& vol);
/// @brief Scans @a view for NaN/Inf.
NonFiniteReport findNonFinite(const DenseVolumeView& view);

/// @brief Builds a FloatGrid whose voxel (i,j,k) holds element (i,j,k) of @a vol, with @a vol's
/// geometry as transform.
/// @throws splinevdb::Error on empty volumes, or non-finite samples under NonFinitePolicy::Error.
openvdb::FloatGrid::Ptr gridFromDense(const DenseVolume& vol, const GridOptions& opt = {},
                                      openvdb::util::NullInterrupter* interrupter = nullptr);
/// @brief gridFromDense() reading the values in place from @a view (no copy unless non-finite
/// samples are replaced).
openvdb::FloatGrid::Ptr gridFromDense(const DenseVolumeView& view, const GridOptions& opt = {},
                                      openvdb::util::NullInterrupter* interrupter = nullptr);

/// @brief Copies the values of @a grid over the index box [min, min+dims) into a dense x-fastest
/// array.
std::vector<float> denseFromGrid(const openvdb::FloatGrid& grid, const openvdb::Coord& min,
                                 const openvdb::Coord& dims);

} // namespace splinevdb
