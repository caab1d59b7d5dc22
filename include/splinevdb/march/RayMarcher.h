/// @file RayMarcher.h
/// @brief Ray marching of a reconstructed field (iso, DVR, MIP) with value-range empty-space skipping.
///
/// Skipping. The field is split into 8^3 blocks of sample positions (the VDB
/// leaf blocks: positions whose floor lies in the block). For each block the
/// reconstruction can only read the stencil grid's values in the block dilated
/// by the filter's value stencil (stencilSupport(filter, Gradient::None)), so
/// min/max of those values bounds the reconstructed value over the block: exactly
/// for the convex filters (docs/bspline.md §8), and after widening about the
/// midpoint by (max_t sum_i |w_i(t)|)^3 for Catmull-Rom and Mitchell. Blocks whose
/// bound can matter for the mode (contains the iso value; maps to non-zero
/// opacity; can exceed the MIP window) form a BoolGrid mask, built top-down
/// (4096^3 and 128^3 regions become tiles or are pruned whole), and OpenVDB's
/// VolumeRayIntersector (hierarchical DDA) returns the spans of each ray through
/// it, skipping whole internal nodes and tiles. Inside a marked block, 2^3 sub-cells and
/// single floor positions carry their own bounds (SkipMask::SubCells, SkipMask::VoxelBits), so
/// that samples there whose bound cannot matter are not evaluated (iso: their sign is the
/// bound's side). For the cubic B-splines a position's bound is the hull of its spline
/// piece's Bezier control points (per axis, on intervals), exact at the cell's corners.
///
/// Identical images. Samples lie on one lattice t_k = t_in + k * step along each
/// ray (t_in = entry into the region where the field differs from background);
/// the skipping path evaluates the lattice points inside each span plus one on
/// either side, which are exactly the points whose samples can change the result.
#pragma once

#include <splinevdb/sample/Filter.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/shade/Shading.h>
#include <splinevdb/shade/TransferFunction.h>
#include <splinevdb/util/ValueRange.h>

#include <openvdb/openvdb.h>

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace splinevdb {

/// @brief What a ray computes.
enum class RenderMode {
    Iso, ///< first crossing of the iso value, shaded surface
    Dvr, ///< direct volume rendering (emission-absorption through a transfer function)
    Mip  ///< maximum intensity projection
};

/// @brief Command-line name of a mode ("iso", "dvr", "mip").
const char* renderModeName(RenderMode m);
/// @brief Parses "iso", "dvr" or "mip"; throws splinevdb::Error otherwise.
RenderMode parseRenderMode(const std::string& name);

/// @brief Exact min/max of the values of @a grid (voxels, tiles and background) over the index box @a box (inclusive).
ValueRange storedRange(const openvdb::FloatGrid& grid, const openvdb::CoordBBox& box);

/// @brief Factor (max_t sum_i |w_i(t)|)^3 by which a stencil's coefficient half-range bounds the reconstruction's deviation (1 for convex filters).
double boundsWidening(Filter f);

/// @brief Bound of the reconstruction with filter @a f over sample positions whose floor lies in @a floorBox.
/// @details @a stencilGrid is the grid the filter reads (Sampler::stencilGrid()); the bound also
/// covers float rounding of the weighted sums.
ValueRange reconstructionBound(const openvdb::FloatGrid& stencilGrid, Filter f, const openvdb::CoordBBox& floorBox);

/// @brief The blocks a ray must visit for a mode, as a mask grid in the stencil grid's index space.
class SkipMask
{
public:
    /// @brief Decides from a block's value bound whether its samples can change the result.
    using Predicate = std::function<bool(float lo, float hi)>;
    /// @brief Builds the mask of the blocks of @a stencilGrid (read by filter @a f) that satisfy @a interesting (TBB-parallel).
    SkipMask(const openvdb::FloatGrid& stencilGrid, Filter f, const Predicate& interesting);

    /// @brief Index box (min, min + dim) of sample positions whose value can differ from the background; empty if none.
    const openvdb::CoordBBox& bounds() const { return mBounds; }
    /// @brief Mask of interesting blocks (leaves fully on, tiles for whole interesting nodes); identity transform.
    openvdb::BoolGrid::ConstPtr mask() const { return mMask; }
    /// @brief Index box (inclusive) of the blocks and tiles whose own bound satisfies the predicate,
    /// including marked-looking blocks left out of mask() because all their sub-cells are quiet on one side.
    /// @details It does not depend on whether sub-cells were bounded: the box to frame a view on.
    const openvdb::CoordBBox& candidateBox() const { return mCandidateBox; }
    /// @brief True when the background value itself is interesting (then all of bounds() is marched).
    bool backgroundInteresting() const { return mBackgroundInteresting; }
    /// @brief Number of 8^3 blocks marked.
    std::size_t leafCount() const { return mLeafCount; }
    /// @brief Number of internal-node tiles marked (128^3 or 4096^3 regions).
    std::size_t tileCount() const { return mTileCount; }
    /// @brief Number of value bounds evaluated while building.
    std::size_t boundsEvaluated() const { return mBoundsEvaluated; }
    /// @brief Wall time of the build in seconds.
    double buildSeconds() const { return mBuildSeconds; }
    /// @brief Like the other constructor; also bounds the 2^3-voxel sub-cells of every marked block
    /// (see SubCells), recording for the uninteresting ones whether their bound lies below
    /// @a reference, and with @a withVoxels bounds each floor position of the interesting
    /// sub-cells alone (VoxelBits, with the side of @a reference).
    SkipMask(const openvdb::FloatGrid& stencilGrid, Filter f, const Predicate& interesting, float reference,
             bool withVoxels = false);

    /// @brief The 4x4x4 sub-cells of 2^3 floor positions inside one marked 8^3 block.
    /// @details Bit (sx << 4) | (sy << 2) | sz stands for the floor positions origin + 2 * (sx, sy, sz) + {0,1}^3.
    struct SubCells {
        std::uint64_t interesting = ~std::uint64_t(0); ///< the sub-cell's value bound satisfies the predicate
        std::uint64_t below = 0;                       ///< not interesting and its bound lies below the reference
    };
    /// @brief Which floor positions of a marked 8^3 block have an interesting value bound.
    /// @details The bound of one floor position c is over the stencil the filter reads for samples
    /// whose floor is c (4^3 values for the cubic filters), so it holds for those samples only, not
    /// on the closed voxel [c, c + 1]. Bit ((y & 7) << 3) | (z & 7) of word x & 7 stands for the
    /// position (x, y, z); positions outside the interesting sub-cells are 0 (quiet as their sub-cell).
    struct VoxelBits {
        std::uint64_t interesting[8] = {0, 0, 0, 0, 0, 0, 0, 0}; ///< per x row of the block: 8 y x 8 z bits
        std::uint64_t below[8] = {0, 0, 0, 0, 0, 0, 0, 0}; ///< not interesting and the bound lies below the reference
        /// @brief True when floor position @a ip (inside this block) has an interesting bound.
        bool at(const openvdb::Coord& ip) const
        {
            return (interesting[ip.x() & 7] >> (((ip.y() & 7) << 3) | (ip.z() & 7))) & 1;
        }
        /// @brief True when floor position @a ip is quiet with its bound below the reference.
        bool belowAt(const openvdb::Coord& ip) const
        {
            return (below[ip.x() & 7] >> (((ip.y() & 7) << 3) | (ip.z() & 7))) & 1;
        }
    };
    /// @brief Index into subCellList() of each marked block with a quiet sub-cell (or, with voxels, a
    /// quiet position), one voxel per block at (origin >> 3);
    /// kQuietBlockAbove / kQuietBlockBelow for unmarked blocks of the evaluated regions whose whole
    /// bound is not interesting, for blocks whose sub-cells are all quiet on one side, and for the blocks wholly inside a 128^3 region whose bound is not; background -1 (no bounds: treat as all interesting). Null unless built.
    openvdb::Int32Grid::ConstPtr subCellIndex() const { return mSubIndex; }
    /// @brief subCellIndex() value of an unmarked block whose bound lies above the reference.
    static constexpr int kQuietBlockAbove = -2;
    /// @brief subCellIndex() value of an unmarked block whose bound lies below the reference.
    static constexpr int kQuietBlockBelow = -3;
    /// @brief Sub-cell bounds of the marked blocks, indexed through subCellIndex().
    const std::vector<SubCells>& subCellList() const { return mSub; }
    /// @brief Number of marked blocks' sub-cells whose bound is not interesting.
    std::size_t quietSubCells() const { return mQuietSubCells; }
    /// @brief True when the marked blocks carry per-position bounds (voxelList()).
    bool hasVoxels() const { return mHasVoxels; }
    /// @brief Per-position bounds of the marked blocks, indexed like subCellList().
    const std::vector<VoxelBits>& voxelList() const { return mVoxelBits; }
    /// @brief Number of floor positions of interesting sub-cells whose own bound is not interesting.
    std::size_t quietVoxels() const { return mQuietVoxels; }

private:
    void build(const openvdb::FloatGrid& stencilGrid, Filter f, const Predicate& interesting, const float* reference,
               bool withVoxels);
    openvdb::CoordBBox mBounds, mCandidateBox;
    openvdb::BoolGrid::Ptr mMask;
    openvdb::Int32Grid::Ptr mSubIndex;
    std::vector<SubCells> mSub;
    std::vector<VoxelBits> mVoxelBits;
    std::size_t mQuietSubCells = 0, mQuietVoxels = 0;
    bool mHasVoxels = false;
    bool mBackgroundInteresting = false;
    std::size_t mLeafCount = 0, mTileCount = 0, mBoundsEvaluated = 0;
    double mBuildSeconds = 0.0;
};

/// @brief The value bounds [lo, hi] a mode can see: holding @a iso (Iso), mapping to non-zero
/// opacity under @a tf (Dvr, TransferFunction::mayBeVisible), exceeding @a mipLo (Mip).
/// @details The predicate refers to @a tf, which must outlive it.
SkipMask::Predicate visibleValues(RenderMode mode, float iso, const TransferFunction& tf, float mipLo);

/// @brief Options of a RayMarcher.
struct MarchOptions {
    RenderMode mode = RenderMode::Iso;               ///< what to compute
    float iso = 0.0f;                                ///< iso value (Iso)
    double stepVoxels = 0.5;                         ///< lattice step in voxels (of the smallest voxel side)
    bool skip = true;                                ///< empty-space skipping (false: plain stepping over bounds())
    double refineVoxels = 1e-4;                      ///< iso refinement tolerance in voxels
    double earlyAlpha = 0.995;                       ///< DVR early termination threshold
    NormalConvention normals = NormalConvention::Gradient; ///< gradient -> outward normal
    bool twoSided = false;                           ///< flip normals toward the viewer
    ShadingOptions shading;                          ///< lighting
    TransferFunction tf;                             ///< absolute-valued transfer function (Dvr)
    float gradientShadingScale = 0.0f;               ///< DVR: |grad| (per voxel) at which shading is fully applied; 0 = 5% of the TF's value span
    float mipLo = 0.0f;                              ///< MIP window low (maps to black)
    float mipHi = 1.0f;                              ///< MIP window high (maps to white)
};

/// @brief What one ray produced.
struct RayResult {
    openvdb::Vec4f rgba{0.0f, 0.0f, 0.0f, 0.0f};     ///< premultiplied colour and alpha
    openvdb::Vec3f normal{0.0f, 0.0f, 0.0f};         ///< world unit normal at the first hit (DVR: where alpha passes 0.5), 0 if none
    float depth = std::numeric_limits<float>::infinity(); ///< world distance to that hit, +inf if none
    float value = -std::numeric_limits<float>::infinity(); ///< MIP: the raw maximum over the evaluated lattice points, -inf if none
};

/// @brief One part of a ray for distributed (sort-last) rendering.
/// @details The lattice is anchored on latticeBox exactly as trace() anchors it on bounds(), so that
/// parts traced by different processes (each on its own clipped grid) evaluate the single process's
/// lattice points; each part evaluates those whose index-space position lies in its owned box.
struct RaySegment {
    openvdb::CoordBBox latticeBox;     ///< index box whose continuous box [min,max] anchors the lattice: t0 = the ray's entry (t >= 0) into it, last lattice index K = floor((t1 - t0)/dt), as trace() computes them from bounds(). Empty: bounds().
    openvdb::Vec3d ownedMin, ownedMax; ///< continuous index box, half-open per axis [min, max): the lattice points whose index-space position lies in it (a contiguous range of k) are this part's
};

/// @brief Counters accumulated over rays.
struct RayStats {
    std::uint64_t rays = 0;          ///< rays traced
    std::uint64_t samples = 0;       ///< lattice samples evaluated
    std::uint64_t refineSamples = 0; ///< extra samples of iso refinement
    std::uint64_t visible = 0;       ///< lattice samples that added colour: DVR non-zero opacity, iso hits (refined), MIP none
    std::uint64_t spans = 0;         ///< spans returned by the hierarchical DDA
    std::uint64_t quiet = 0;         ///< lattice samples in sub-cells (DVR, MIP: or positions) whose bound is not interesting, not evaluated
    double lengthInBounds = 0.0;     ///< world ray length inside bounds()
    double lengthMarched = 0.0;      ///< world ray length inside spans (equal to lengthInBounds without skipping)
    /// @brief Adds @a o to this.
    void add(const RayStats& o);
};

/// @brief Traces rays through one field; copy it per thread (copies share the skip mask).
class RayMarcher
{
public:
    /// @brief Prepares marching of @a sampler's field (builds the skip mask when opt.skip).
    /// @throws splinevdb::Error for a non-positive step or a Dvr mode with an empty transfer function.
    RayMarcher(const Sampler& sampler, const MarchOptions& opt);
    /// @brief A copy with its own Sampler and intersector (for another thread).
    RayMarcher(const RayMarcher& other);
    /// @brief Not assignable.
    RayMarcher& operator=(const RayMarcher&) = delete;
    ~RayMarcher();

    /// @brief Traces the world ray origin + t dir, t >= 0 (@a dir need not be unit); counters go to @a stats if given.
    RayResult trace(const openvdb::Vec3d& origin, const openvdb::Vec3d& dir, RayStats* stats = nullptr);
    /// @brief Traces only the lattice points of @a segment (see RaySegment).
    /// @details DVR accumulates its own points front to back (own early termination) and returns
    /// premultiplied rgba; MIP the maximum over its own points (rgba mapped as by trace(), the raw
    /// maximum in RayResult::value); iso handles the intervals [k, k+1] of its own k (evaluating the
    /// point after its last one, which may lie outside the owned box) and returns its first hit.
    /// A part the ray misses returns the empty result. Counters: the ray length inside the owned box.
    RayResult trace(const openvdb::Vec3d& origin, const openvdb::Vec3d& dir, const RaySegment& segment,
                    RayStats* stats = nullptr);

    /// @brief The skip mask (null when skipping is off).
    const SkipMask* skipMask() const;
    /// @brief Index box of the marched region (bounds of the field).
    const openvdb::CoordBBox& bounds() const;
    /// @brief The options.
    const MarchOptions& options() const;

private:
    RayResult traceImpl(const openvdb::Vec3d& origin, const openvdb::Vec3d& dir, const RaySegment* segment,
                        RayStats* stats);
    struct Shared;
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

} // namespace splinevdb
