/// @file Render.h
/// @brief Whole-image rendering of a FloatGrid: options, statistics and the render() entry points.
///
/// Defaults (RenderOptions): mode from the grid class (level set -> iso at 0,
/// otherwise dvr), filter bspline-interp with the analytic gradient, a
/// perspective camera framing the active bounding box, 1024x1024, step 0.5 voxel,
/// transfer function "fog" rescaled to the grid's value range. Pixels are
/// rendered in 16x16 tiles in parallel with TBB, one RayMarcher (and Sampler)
/// copy per task.
#pragma once

#include <splinevdb/march/Camera.h>
#include <splinevdb/march/RayMarcher.h>
#include <splinevdb/sample/Filter.h>
#include <splinevdb/shade/Shading.h>
#include <splinevdb/march/RenderImage.h>

#include <openvdb/openvdb.h>

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace splinevdb {

/// @brief Everything a render needs besides the grid.
struct RenderOptions {
    std::string gridName;           ///< grid to render (renderGrids); empty = first float grid
    std::optional<RenderMode> mode; ///< default: Iso for level sets, Dvr otherwise
    std::optional<float> iso;       ///< default: 0 for level sets, mid value range otherwise
    Filter filter = Filter::BSplineInterp;  ///< value reconstruction
    Gradient gradient = Gradient::Analytic; ///< gradient estimator for shading
    CameraOptions camera;     ///< camera (unset fields frame the visible blocks, see frameVisible)
    bool frameVisible = true; ///< frame the blocks the mode can see (iso band, non-zero opacity),
                              ///< clipped to the active bounding box, instead of the whole active
                              ///< bounding box (MIP sees every active voxel: it frames that box)
    ShadingOptions shading;   ///< lighting
    std::string tf = "fog";   ///< transfer function preset or file (Dvr)
    double step = 0.5;        ///< march step in voxels
    int threads = 0;          ///< worker threads, 0 = all
    bool skip = true;         ///< empty-space skipping
    bool aovNormal = false;   ///< fill RenderImage::normal
    bool aovDepth = false;    ///< fill RenderImage::depth
    /// relative tolerance of coefficients built in memory (and accepted from the file); 1e-4 is far
    /// below 8-bit quantisation
    double coefficientTolerance = 1e-4;
    double levelSetHalfWidth = 0.0; ///< level sets with a narrower band are rebuilt to this
                                    ///< half-width in voxels (0 = never)
    /// also count the leaves a full build computes (RenderStats::coefficientLeavesTotal; costs a
    /// topology dilation)
    bool countFullBuild = false;
    /// build coefficients only near blocks the mode can see (iso band, non-zero opacity)
    bool coefficientRegion = true;
    int tileSize = 16;         ///< pixel tile edge of a task
    double earlyAlpha = 0.995; ///< DVR: a ray stops once its opacity reaches this (above 1: never)
    /// @brief The whole field's active value range, for a grid that holds only a part of it
    /// (default: the grid's own); it sets the default iso value, the transfer function's rescaling
    /// and the MIP window.
    std::optional<std::pair<float, float>> valueRange;
    std::function<void(double)>
        progress; ///< called with the fraction done (from one thread at a time); may be empty
};

/// @brief What a render did and how long it took.
struct RenderStats {
    std::string gridName;              ///< grid rendered
    RenderMode mode = RenderMode::Iso; ///< mode used
    float iso = 0.0f;                  ///< iso value used (Iso)
    bool coefficientsFromFile = false; ///< coefficient grid found in the file
    bool coefficientsBuilt = false;    ///< coefficient grid built in memory
    double coefficientSeconds = 0.0;   ///< time to build coefficients
    std::size_t coefficientVoxels = 0; ///< active voxels of the coefficient grid used
    std::size_t coefficientLeaves = 0; ///< coefficient leaves computed
    /// leaves a build without region of interest computes (0 = not counted)
    std::size_t coefficientLeavesTotal = 0;
    bool coefficientRegion = false; ///< built for a region of interest
    /// level set half-width before widening (voxels), 0 if not widened
    double bandWidenedFrom = 0.0;
    double bandWidenedTo = 0.0;    ///< half-width after widening (voxels)
    double bandSeconds = 0.0;      ///< time of the rebuild
    std::size_t regionBlocks = 0;  ///< data blocks the mode can see (before dilation)
    double skipBuildSeconds = 0.0; ///< time to build the skip mask
    std::size_t maskLeaves = 0;    ///< 8^3 blocks in the skip mask
    std::size_t maskTiles = 0;     ///< internal-node tiles in the skip mask
    /// 2^3 sub-cells of the skip mask's blocks whose bound is not interesting
    std::size_t maskQuietSubCells = 0;
    /// DVR/MIP: floor positions of interesting sub-cells whose own bound is not
    std::size_t maskQuietVoxels = 0;
    double renderSeconds = 0.0; ///< time tracing rays
    double totalSeconds = 0.0;  ///< whole render() call
    /// pixel channels that were not finite and were zeroed (a bug if non-zero)
    std::size_t nonFinitePixels = 0;
    RayStats rays; ///< ray counters
    /// @brief The coefficient grid render() built (null when it used the caller's or needed none).
    /// @details Built for this grid, mode, iso value and transfer function (a region build holds
    /// only what they can see): pass it back as @a coefficients to render another view of the same
    /// scene without rebuilding it. Holding it also keeps render() from freeing it on return.
    openvdb::FloatGrid::ConstPtr coefficients;
    /// @brief Why the image may not show what was expected, one sentence each: a background
    /// strictly inside the active values' range (MIP cannot show values below it; DVR and iso see
    /// the whole inactive region at that value), an iso value outside the values the grid holds, a
    /// grid too small to show.
    std::vector<std::string> warnings;
    /// @brief Multi-line human-readable summary (rays/s, samples per ray, fraction skipped, phase
    /// times).
    std::string summary() const;
};

/// @brief A prepared render of one grid: what does not depend on the view (the level-set band,
/// the B-spline coefficients, the transfer function, the skip mask and the default framing) is
/// built once by the constructor; render() then draws any number of views of it. Each frame is
/// the image render() would give for that camera.
/// @code
/// RenderOptions opt;                       // mode, iso, filter, transfer function, ...
/// RenderScene scene(grid, nullptr, opt);   // coefficients and skip mask built here
/// for (int k = 0; k < 36; ++k) {
///     CameraOptions cam = opt.camera;
///     cam.eye = orbitEye(scene.camera(opt.camera), opt.camera.up, 2.0 * M_PI * k / 36);
///     writeImage(frameName("turn.png", k, 36), scene.render(cam));
/// }
/// @endcode
/// The grids passed to the constructor must outlive the scene.
class RenderScene
{
public:
    /// @brief Prepares @a grid for rendering with @a opt (opt.camera is not used here); @a
    /// coefficients as for render(). @a stats receives the scene's statistics (band,
    /// coefficients, skip mask; no rays).
    /// @throws splinevdb::Error for invalid options.
    RenderScene(const openvdb::FloatGrid& grid, const openvdb::FloatGrid* coefficients,
                const RenderOptions& opt, RenderStats* stats = nullptr);
    ~RenderScene();
    /// @brief The scene of opt.gridName (or the first float grid that is not a coefficient grid)
    /// among @a grids, with a matching coefficient grid of theirs if there is one
    /// (findCoefficients), as renderGrids() renders it; @a path names the file in errors. @a grids
    /// must outlive it.
    static std::unique_ptr<RenderScene> fromGrids(const openvdb::GridPtrVec& grids,
                                                  const RenderOptions& opt, const std::string& path,
                                                  RenderStats* stats = nullptr);
    RenderScene(const RenderScene&) = delete;
    RenderScene& operator=(const RenderScene&) = delete;

    /// @brief Renders the view @a camera (unset eye/lookat frame frameBox()); @a stats receives
    /// the scene's statistics and this frame's rays and times.
    RenderImage render(const CameraOptions& camera, RenderStats* stats = nullptr) const;
    /// @brief Renders only the part @a segment of every ray of the view @a camera
    /// (RayMarcher::trace with a RaySegment, for sort-last rendering), with unset eye/lookat
    /// framing @a frameBox (the whole field's).
    RenderImage render(const CameraOptions& camera, const RaySegment& segment,
                       const openvdb::BBoxd& frameBox, RenderStats* stats = nullptr) const;
    /// @brief The camera render() uses for @a camera (defaults resolved against frameBox()).
    Camera camera(const CameraOptions& camera) const;
    /// @brief World box a camera without eye or lookat frames (see RenderOptions::frameVisible).
    const openvdb::BBoxd& frameBox() const;
    /// @brief Index box of the blocks the mode can see clipped to the active box, from which
    /// frameBox() was made; empty when frameBox() is the active box (MIP, frameVisible off, nothing
    /// visible).
    const openvdb::CoordBBox& visibleIndexBox() const;
    /// @brief The marcher (its bounds(), skip mask and options).
    const RayMarcher& marcher() const;

private:
    RenderImage renderPart(const CameraOptions& camera, const RaySegment* segment,
                           const openvdb::BBoxd& frameBox, RenderStats* stats) const;
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

/// @brief The eye of @a camera turned by @a radians about the axis through its look-at point
/// along @a up (right-handed: positive angles turn counter-clockwise seen from above).
openvdb::Vec3d orbitEye(const Camera& camera, const openvdb::Vec3d& up, double radians);

/// @brief Frame @a index of @a count as a file name: "turn.png" -> "turn_0007.png" (at least four
/// digits, more when @a count needs them).
std::string frameName(const std::string& path, int index, int count);

/// @brief Renders @a grid; @a coefficients is its B-spline coefficient grid (built when null and
/// the filter needs it).
/// @throws splinevdb::Error for invalid options.
RenderImage render(const openvdb::FloatGrid& grid, const openvdb::FloatGrid* coefficients,
                   const RenderOptions& opt, RenderStats* stats = nullptr);

/// @brief Selects opt.gridName (or the first float grid) among @a grids, reuses a matching
/// coefficient grid (findCoefficients) or builds one, and renders; @a path names the file in
/// errors.
RenderImage renderGrids(const openvdb::GridPtrVec& grids, const RenderOptions& opt,
                        const std::string& path, RenderStats* stats = nullptr);

} // namespace splinevdb
