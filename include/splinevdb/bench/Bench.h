/// @file Bench.h
/// @brief The speed/accuracy measurements behind `splinevdb bench`: test fields with analytic
/// value and gradient, errors and timings per filter x gradient pair, convergence orders,
/// the coefficient tolerance sweep, float vs double, and Fig. 5 of the paper (central, improved
/// central and analytic gradients side by side) on real data.
///
/// Every measurement is a library call so the tests check the very numbers the
/// command prints (tests/bench_checks). Accuracy uses Precision::Float (what
/// users get) unless stated; timings are single-threaded wall clock.
/// @par Example
/// @code
/// splinevdb::BenchOptions opt;
/// opt.quick = true;
/// const splinevdb::BenchResults r = splinevdb::runBench(opt);
/// std::cout << splinevdb::markdownReport(r);
/// @endcode
#pragma once

#include <splinevdb/sample/Filter.h>

#include <openvdb/openvdb.h>
#include <openvdb/util/NullInterrupter.h>

#include <functional>
#include <string>
#include <vector>

namespace splinevdb {
namespace bench {

/// @brief A filter x gradient pair.
struct Method {
    Filter filter;     ///< value reconstruction
    Gradient gradient; ///< gradient estimator
};

/// @brief Every valid pair of allFilters() x allGradients(), filters in order of cost.
std::vector<Method> allMethods();
/// @brief "filter/gradient", e.g. "bspline-interp/analytic".
std::string methodName(const Method& m);

/// @brief A scalar field with a closed-form value, gradient and isosurface points, sampled on a
/// lattice.
struct TestField {
    std::string name;                                   ///< short name, e.g. "marschner-lobb-41"
    std::function<double(const openvdb::Vec3d&)> value; ///< f(world position)
    std::function<openvdb::Vec3d(const openvdb::Vec3d&)> gradient; ///< grad f(world position)
    double spacing = 0.05;                                         ///< voxel size h (world units)
    openvdb::Vec3d lo{-1.0}, hi{1.0}; ///< world box the samples cover (node at lo is voxel 0)
    int margin = 16;                  ///< extra samples of the field beyond the box on every side
    float background = 0.0f;          ///< grid background
    double iso = 0.0;                 ///< iso value whose surface points isoPoints() returns
    /// @brief World box where value errors are measured (default: the sampled box).
    std::function<bool(const openvdb::Vec3d&)> valueRegion;
    /// @brief @a n exact points of the iso surface (closed form or Newton-projected), deterministic
    /// in @a seed.
    std::function<std::vector<openvdb::Vec3d>(std::size_t n, unsigned seed)> isoPoints;
};

/// @brief Marschner-Lobb (docs/bspline.md §5) on [-1,1]^3 with @a nodes samples per axis (41: h =
/// 0.05); iso 0.5.
TestField marschnerLobb(int nodes = 41);
/// @brief Signed distance |x| - 0.6 sampled coarsely (h = 0.1, radius 6 voxels); iso 0, points on
/// the sphere.
TestField sphereDistance();
/// @brief Sum of 8 plane waves with at least 6 samples per wavelength (h = 0.05); iso 0
/// (Newton-projected points).
TestField bandLimited();

/// @brief Samples @a f on its lattice (box plus margin) into a FloatGrid whose transform maps voxel
/// 0 to f.lo.
openvdb::FloatGrid::Ptr sampleField(const TestField& f);

/// @brief Angle in radians between @a a and @a b, atan2(|a x b|, a . b) (docs/bspline.md §5).
double angleBetween(const openvdb::Vec3d& a, const openvdb::Vec3d& b);
/// @brief Least-squares slope of log(error) against log(h).
double fittedOrder(const std::vector<double>& h, const std::vector<double>& errors);

/// @brief Accuracy of one method on one field.
struct AccuracyRow {
    std::string field;        ///< TestField::name
    Method method;            ///< filter and gradient
    double valueRms = 0.0;    ///< RMS value error at random points of the value region
    double valueMax = 0.0;    ///< max value error there
    double gradientRms = 0.0; ///< RMS of |g - g_exact| / |g_exact| at the iso points
    double angleMean = 0.0;   ///< mean normal angular error on the iso points, degrees
    double angleP95 = 0.0;    ///< 95th percentile, degrees
    double angleMax = 0.0;    ///< maximum, degrees
};

/// @brief Timings of one method on one grid (single thread, ns per call).
struct SpeedRow {
    std::string grid; ///< field or file name
    Method method;    ///< filter and gradient
    /// Sampler::value (gradient None) at uniformly random points of the active box
    double nsValueRandom = 0.0;
    double nsSampleRandom = 0.0; ///< Sampler::sample (value + gradient) at the same points
    double nsValueRay = 0.0;     ///< value along parallel rays (0.5 voxel steps, ray-coherent)
    double nsSampleRay = 0.0;    ///< value + gradient along the same rays
    double renderMs = -1.0;      ///< iso render time for the bench camera (-1: not rendered)
};

/// @brief Float vs double evaluation of one method (Precision::Float against Precision::Double).
struct PrecisionRow {
    Method method;            ///< filter and gradient
    double valueMax = 0.0;    ///< max |value_float - value_double| relative to the data range
    double gradientMax = 0.0; ///< max |g_float - g_double| / max |g_double|
};

/// @brief A data grid and its coefficient grid: sizes and build time.
struct GridRow {
    std::string name;                 ///< field or file name
    openvdb::Coord dims;              ///< active bounding box extent
    openvdb::Index64 dataVoxels = 0;  ///< active voxels of the data
    openvdb::Index64 coeffVoxels = 0; ///< active voxels of the coefficients
    openvdb::Index64 dataBytes = 0;   ///< memUsage() of the data grid
    openvdb::Index64 coeffBytes = 0;  ///< memUsage() of the coefficient grid
    double coeffSeconds = 0.0;        ///< buildCoefficients() wall time (all threads)
};

/// @brief One convergence series: error at successively halved h and its fitted order.
struct ConvergenceRow {
    Method method;                         ///< filter and gradient
    bool ofValue = true;                   ///< value error (else gradient error)
    bool oneD = false;                     ///< measured on the field varying along x only
    std::vector<int> samplesPerWavelength; ///< 1/h
    std::vector<double> errors;            ///< RMS error per resolution
    double order = 0.0;                    ///< fitted order
    double theory = 0.0; ///< order from docs/bspline.md §6 (0 when it states none)
};

/// @brief One tolerance of the sparse coefficient sweep.
struct ToleranceRow {
    double tolerance = 0.0;            ///< CoefficientOptions::relTolerance
    int halo = 0;                      ///< halo in voxels it implies
    openvdb::Index64 activeVoxels = 0; ///< active coefficient voxels
    openvdb::Index64 bytes = 0;        ///< memUsage() of the coefficient grid
    double buildSeconds = 0.0;         ///< build time
    double maxError = 0.0; ///< max |value - value_ref| / data range, ref built with 1e-9
};

/// @brief A three-way shading comparison (Fig. 5 of the paper).
struct GradientComparison {
    std::string image;                  ///< PNG written (empty when not made)
    std::vector<std::string> gradients; ///< panel order
    std::vector<double> renderMs;       ///< render time per panel
    double meanDiffCentral = 0.0;       ///< mean |RGB(central) - RGB(analytic)| over hit pixels
    double meanDiffImproved = 0.0;      ///< mean |RGB(improved) - RGB(analytic)| over hit pixels
    std::string note;                   ///< what was rendered, or why nothing was
};

/// @brief Options of runBench().
struct BenchOptions {
    bool quick = false; ///< fewer points, smaller images, fewer series (under a minute)
    std::vector<std::string>
        dataFiles; ///< extra .vdb files measured for speed, memory and build time
    std::string outDir = "bench-out"; ///< where images go (CSV: writeCsv())
    std::string ctFile;   ///< dense CT for Fig. 5 (any format readVolume() reads: npz, npy, nrrd,
                          ///< ...); empty: none
    float ctIso = 600.0f; ///< iso value of the CT surface
    openvdb::util::NullInterrupter* progress = nullptr; ///< progress and cancel (may be null)
};

/// @brief Everything runBench() measured.
struct BenchResults {
    bool quick = false;                      ///< options used
    std::vector<GridRow> grids;              ///< memory and build time
    std::vector<AccuracyRow> accuracy;       ///< per field x method
    std::vector<SpeedRow> speed;             ///< per grid x method
    std::vector<PrecisionRow> precision;     ///< float vs double on Marschner-Lobb 41^3
    std::vector<ConvergenceRow> convergence; ///< fitted orders
    std::vector<ToleranceRow> tolerance;     ///< coefficient tolerance sweep on Marschner-Lobb 41^3
    GradientComparison figure5;              ///< the paper's Fig. 5 on the CT
    double seconds = 0.0;                    ///< total wall time
};

/// @brief Value and normal errors of every method in @a methods on @a field (Precision::Float).
std::vector<AccuracyRow> measureAccuracy(const TestField& field, const std::vector<Method>& methods,
                                         std::size_t valuePoints, std::size_t isoPoints,
                                         openvdb::util::NullInterrupter* progress = nullptr);
/// @brief Single-thread ns per call of every method on @a grid (coefficients built if null and
/// needed).
std::vector<SpeedRow> measureSpeed(const std::string& name, const openvdb::FloatGrid& grid,
                                   const openvdb::FloatGrid* coefficients,
                                   const std::vector<Method>& methods, std::size_t points,
                                   openvdb::util::NullInterrupter* progress = nullptr);
/// @brief Memory and coefficient build time of @a grid; @a coefficients receives the grid built.
GridRow measureGrid(const std::string& name, const openvdb::FloatGrid& grid,
                    openvdb::FloatGrid::Ptr* coefficients);
/// @brief Float vs double differences of every method on @a grid at @a points random points.
std::vector<PrecisionRow> measurePrecision(const openvdb::FloatGrid& grid,
                                           const openvdb::FloatGrid& coefficients,
                                           const std::vector<Method>& methods, std::size_t points);
/// @brief Convergence series on a smooth sine product (24-voxel margin, as
/// tests/sample/test_convergence.cpp): the docs/bspline.md §6 cases; with @a all also every other
/// method's value and gradient.
std::vector<ConvergenceRow> measureConvergence(bool all,
                                               openvdb::util::NullInterrupter* progress = nullptr);
/// @brief Coefficient tolerance sweep (1e-2..1e-7 against 1e-9) on @a grid (background outside its
/// data).
std::vector<ToleranceRow> measureTolerance(const openvdb::FloatGrid& grid,
                                           const std::vector<double>& tolerances,
                                           std::size_t points);
/// @brief Renders the iso surface @a iso of @a grid with bspline-interp and central,
/// improved-central, analytic gradients (same camera, @a size^2 pixels) and writes them side by
/// side plus a difference image to @a png.
GradientComparison compareGradients(const openvdb::FloatGrid& grid,
                                    const openvdb::FloatGrid* coefficients, float iso, int size,
                                    const std::string& png);
/// @brief Reads a dense volume with readVolume() (npz, npy, nrrd, nifti, metaimage; default
/// options) into a FloatGrid with gridFromDense() (samples within 1e-3 of 0 inactive).
openvdb::FloatGrid::Ptr loadVolume(const std::string& path);

/// @brief Runs every measurement; throws splinevdb::Error when interrupted.
BenchResults runBench(const BenchOptions& opt);
/// @brief The Markdown tables printed on stdout.
std::string markdownReport(const BenchResults& r);
/// @brief Writes accuracy.csv, speed.csv, precision.csv, grids.csv, convergence.csv, tolerance.csv
/// into @a dir.
void writeCsv(const BenchResults& r, const std::string& dir);

} // namespace bench
} // namespace splinevdb
