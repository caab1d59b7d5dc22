/// @file PointProbe.h
/// @brief The engine behind `splinevdb sample`: read points, reconstruct value + gradient at each,
/// print them.
#pragma once

#include <splinevdb/sample/Filter.h>
#include <splinevdb/sample/Sampler.h>

#include <openvdb/openvdb.h>

#include <iosfwd>
#include <string>
#include <vector>

namespace splinevdb {

/// @brief Coordinate space of probe points (and of the gradients reported).
enum class Space {
    Index, ///< voxel centres at integer coordinates
    World  ///< the grid's transform
};

/// @brief Parses "index|world"; throws splinevdb::Error listing the valid names.
Space parseSpace(const std::string& name);

/// @brief Reads points, three numbers per line (spaces, tabs or commas between them).
/// @details Blank lines and text from '#' to the end of a line are skipped.
/// @throws splinevdb::Error naming @a sourceName and the line number of a malformed line.
std::vector<openvdb::Vec3d> readPoints(std::istream& in, const std::string& sourceName);

/// @brief Options of probeFile().
struct ProbeOptions {
    std::string grid; ///< grid name; empty: the first float grid that is not a coefficient grid
    Filter filter = Filter::BSplineInterp; ///< reconstruction filter
    /// gradient estimator (None: value only, gradient printed as 0)
    Gradient gradient = Gradient::Analytic;
    Space space = Space::Index;             ///< space of the points and of the gradients
    Precision precision = Precision::Float; ///< evaluation precision
    /// largest acceptable relative tolerance of stored coefficients (and of built ones)
    double coeffTolerance = 1e-6;
};

/// @brief What probeFile() used.
struct ProbeReport {
    std::string gridName;            ///< the data grid sampled
    bool reusedCoefficients = false; ///< a coefficient grid stored in the file was used
    bool builtCoefficients = false;  ///< a coefficient grid was built in memory
    std::size_t points = 0;          ///< number of points sampled
    double readSeconds = 0.0;   ///< wall time: the .vdb read and the coefficients found or built
    double parseSeconds = 0.0;  ///< the points read and parsed
    double sampleSeconds = 0.0; ///< the points sampled
    double printSeconds = 0.0;  ///< the lines formatted and written
};

/// @brief The data grid of @a grids to sample: @a name, or the first float grid that is not a
/// coefficient grid.
/// @throws splinevdb::Error mentioning @a path when there is none.
openvdb::FloatGrid::Ptr selectDataGrid(const openvdb::GridPtrVec& grids, const std::string& name,
                                       const std::string& path);

/// @brief Samples at @a points in @a space with a BatchSampler of @a sampler (leaf by leaf,
/// TBB-parallel); gradients in the same space.
std::vector<Sample> samplePoints(const Sampler& sampler, const std::vector<openvdb::Vec3d>& points,
                                 Space space);

/// @brief Writes one line "x y z value gx gy gz" per point, every number as "%.9g" prints it
/// (formatted in parallel).
void writeSamples(std::ostream& out, const std::vector<openvdb::Vec3d>& points,
                  const std::vector<Sample>& samples);

/// @brief Reads @a vdbPath, samples the grid at the points read from @a points and writes them to
/// @a out.
/// @details For filters that need coefficients, a coefficient grid stored in the file with a
/// tolerance <= coeffTolerance is reused (findCoefficients), otherwise one is built in memory.
/// @throws splinevdb::Error naming the file concerned.
ProbeReport probeFile(const std::string& vdbPath, std::istream& points,
                      const std::string& pointsName, std::ostream& out, const ProbeOptions& opt);

} // namespace splinevdb
