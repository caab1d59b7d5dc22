/// @file SkipMask.h
/// @brief The blocks of a field whose samples can change a render, as a mask grid for OpenVDB's
/// hierarchical DDA, with finer bounds inside them.
///
/// Interesting. A value bound [lo, hi] (of a block, a sub-cell or a floor position: every value a
/// sample there can reconstruct lies in it) is *interesting* for a render mode when a sample with a
/// value in it may change the ray's result: iso, the bound holds the iso value; DVR, some value in
/// it has non-zero opacity (TransferFunction::mayBeVisible); MIP, it can exceed the window's low
/// end. The opposite is *quiet*: a quiet sample adds nothing (DVR, MIP) or has a known side of the
/// iso value (the side of its bound), so the marcher need not evaluate it. interestingValues() is
/// that predicate; every skip structure is built from it.
///
/// The field is split into 8^3 blocks of sample positions (the VDB leaf blocks: positions whose
/// floor lies in the block). A block's bound is the reconstruction bound of ValueBounds.h; blocks
/// with an interesting bound form a BoolGrid mask, built top-down (4096^3 and 128^3 regions become
/// tiles or are pruned whole), and OpenVDB's VolumeRayIntersector returns the spans of each ray
/// through it. Inside a marked block, 2^3 sub-cells and single floor positions carry their own
/// bounds (for the cubic B-splines the hull of each position's Bezier control points), so that the
/// quiet samples there are not evaluated either; their layout is private to the marcher
/// (src/march/SkipMaskLayout.h).
/// @code
/// #include <splinevdb/march/SkipMask.h>
///
/// const splinevdb::SkipMask mask(
///     sampler.stencilGrid(), sampler.filter(),
///     splinevdb::interestingValues(splinevdb::RenderMode::Iso, iso, tf, 0.0f));
/// std::printf("%zu blocks of 8^3 to march\n", mask.leafCount());
/// @endcode
#pragma once

#include <splinevdb/sample/Filter.h>
#include <splinevdb/shade/TransferFunction.h>

#include <openvdb/openvdb.h>

#include <cstddef>
#include <functional>
#include <memory>
#include <string>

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

namespace skipmask {
struct Cells; // sub-cell and position bounds of the marked blocks (src/march/SkipMaskLayout.h)
}

/// @brief The blocks a ray must visit for a mode, as a mask grid in the stencil grid's index space.
class SkipMask
{
public:
    /// @brief Decides from a value bound [lo, hi] whether it is interesting (see the file comment).
    using Predicate = std::function<bool(float lo, float hi)>;
    /// @brief Builds the mask of the blocks of @a stencilGrid (read by filter @a f) that satisfy @a
    /// interesting (TBB-parallel).
    SkipMask(const openvdb::FloatGrid& stencilGrid, Filter f, const Predicate& interesting);
    /// @brief Like the other constructor; also bounds the 2^3-voxel sub-cells of every marked
    /// block, recording for the quiet ones whether their bound lies below @a reference, and with
    /// @a withVoxels bounds each floor position of the interesting sub-cells alone (cells()).
    SkipMask(const openvdb::FloatGrid& stencilGrid, Filter f, const Predicate& interesting,
             float reference, bool withVoxels = false);

    /// @brief Index box (min, min + dim) of sample positions whose value can differ from the
    /// background; empty if none.
    const openvdb::CoordBBox& bounds() const { return mBounds; }
    /// @brief Mask of interesting blocks (leaves fully on, tiles for whole interesting nodes);
    /// identity transform.
    openvdb::BoolGrid::ConstPtr mask() const { return mMask; }
    /// @brief Index box (inclusive) of the blocks and tiles whose own bound is interesting,
    /// including marked-looking blocks left out of mask() because all their sub-cells are quiet on
    /// one side.
    /// @details It does not depend on whether sub-cells were bounded: the box to frame a view on.
    const openvdb::CoordBBox& candidateBox() const { return mCandidateBox; }
    /// @brief True when the background value itself is interesting (then all of bounds() is
    /// marched).
    bool backgroundInteresting() const { return mBackgroundInteresting; }
    /// @brief Number of 8^3 blocks marked.
    std::size_t leafCount() const { return mLeafCount; }
    /// @brief Number of internal-node tiles marked (128^3 or 4096^3 regions).
    std::size_t tileCount() const { return mTileCount; }
    /// @brief Number of value bounds evaluated while building.
    std::size_t boundsEvaluated() const { return mBoundsEvaluated; }
    /// @brief Wall time of the build in seconds.
    double buildSeconds() const { return mBuildSeconds; }
    /// @brief Number of marked blocks' sub-cells whose bound is quiet.
    std::size_t quietSubCells() const { return mQuietSubCells; }
    /// @brief Number of floor positions of interesting sub-cells whose own bound is quiet.
    std::size_t quietVoxels() const { return mQuietVoxels; }
    /// @brief The bounds inside the blocks (layout: src/march/SkipMaskLayout.h); null unless built
    /// with a reference.
    const skipmask::Cells* cells() const { return mCells.get(); }

private:
    void build(const openvdb::FloatGrid& stencilGrid, Filter f, const Predicate& interesting,
               const float* reference, bool withVoxels);
    openvdb::CoordBBox mBounds, mCandidateBox;
    openvdb::BoolGrid::Ptr mMask;
    std::shared_ptr<skipmask::Cells> mCells;
    std::size_t mQuietSubCells = 0, mQuietVoxels = 0;
    bool mBackgroundInteresting = false;
    std::size_t mLeafCount = 0, mTileCount = 0, mBoundsEvaluated = 0;
    double mBuildSeconds = 0.0;
};

/// @brief The predicate "interesting" of a mode (see the file comment): [lo, hi] holds @a iso
/// (Iso), maps to non-zero opacity under @a tf somewhere (Dvr), or reaches above @a mipLo (Mip).
/// @details The predicate refers to @a tf, which must outlive it.
SkipMask::Predicate interestingValues(RenderMode mode, float iso, const TransferFunction& tf,
                                      float mipLo);

} // namespace splinevdb
