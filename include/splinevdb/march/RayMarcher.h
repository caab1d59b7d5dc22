/// @file RayMarcher.h
/// @brief Ray marching of a reconstructed field (iso, DVR, MIP) with value-range empty-space
/// skipping.
///
/// Samples lie on one lattice per ray, t_k = t0 + k * step (t0 = entry into the lattice box: the
/// field's bounds(), or a RaySegment's latticeBox), the lattice contract of docs/bspline.md §9.
/// With skipping, the marcher evaluates only the lattice points whose samples can change the
/// result: those in the spans of the ray through the skip mask's interesting blocks (SkipMask.h)
/// plus one on either side, less the quiet points inside those blocks (iso: a quiet point's sign
/// is its bound's side). The images are bit-identical to plain stepping.
///
/// Distributed (sort-last) rendering marches a ray in parts on the same global lattice: each part
/// owns the lattice points in its box (RaySegment) and the parts' results composite into the
/// whole ray's result: iso, the nearest depth; MIP, the maximum (RayResult::value); DVR, 'over'
/// in ray order.
/// @code
/// #include <splinevdb/march/RayMarcher.h>
///
/// splinevdb::MarchOptions opt;
/// opt.mode = splinevdb::RenderMode::Iso;
/// splinevdb::RayMarcher marcher(sampler, opt);  // one per thread: copy it
/// splinevdb::RayStats stats;
/// const splinevdb::RayResult r = marcher.trace(eye, dir, &stats);
/// if (std::isfinite(r.depth)) { /* r.rgba is the shaded surface */ }
/// @endcode
#pragma once

#include <splinevdb/march/SkipMask.h>
#include <splinevdb/march/ValueBounds.h>
#include <splinevdb/sample/Filter.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/shade/Shading.h>
#include <splinevdb/shade/TransferFunction.h>

#include <openvdb/openvdb.h>

#include <cstdint>
#include <limits>
#include <memory>

namespace splinevdb {

/// @brief Options of a RayMarcher.
struct MarchOptions {
    RenderMode mode = RenderMode::Iso; ///< what to compute
    float iso = 0.0f;                  ///< iso value (Iso)
    double stepVoxels = 0.5;           ///< lattice step in voxels (of the smallest voxel side)
    bool skip = true;           ///< empty-space skipping (false: plain stepping over bounds())
    double refineVoxels = 1e-4; ///< iso refinement tolerance in voxels
    double earlyAlpha = 0.995;  ///< DVR early termination threshold
    NormalConvention normals = NormalConvention::Gradient; ///< gradient -> outward normal
    bool twoSided = false;                                 ///< flip normals toward the viewer
    ShadingOptions shading;                                ///< lighting
    TransferFunction tf;               ///< absolute-valued transfer function (Dvr)
    float gradientShadingScale = 0.0f; ///< DVR: |grad| (per voxel) at which shading is fully
                                       ///< applied; 0 = 5% of the TF's value span
    float mipLo = 0.0f;                ///< MIP window low (maps to black)
    float mipHi = 1.0f;                ///< MIP window high (maps to white)
};

/// @brief What one ray produced.
struct RayResult {
    openvdb::Vec4f rgba{0.0f, 0.0f, 0.0f, 0.0f}; ///< premultiplied colour and alpha
    /// world unit normal at the first hit (DVR: where alpha passes 0.5), 0 if none
    openvdb::Vec3f normal{0.0f, 0.0f, 0.0f};
    /// world distance to that hit, +inf if none
    float depth = std::numeric_limits<float>::infinity();
    float value = -std::numeric_limits<float>::infinity(); ///< MIP: the maximum value over the
                                                           ///< points marched (-inf if none)
};

/// @brief One part of a ray for distributed (sort-last) rendering.
/// @details The ray's lattice is anchored by latticeBox alone, so parts marched by different
/// marchers (each over its own piece of the field, with a halo wide enough for the filter) share
/// it. Tiling the lattice box with owned boxes assigns every lattice point to one part; the outer
/// faces of the tiling should lie beyond the lattice box (e.g. at +-infinity), as the entry point
/// lies on its face and rounding may put a point a hair outside it.
struct RaySegment {
    /// index box whose continuous box [min,max] anchors the lattice: t0 = the ray's entry (t >= 0)
    /// into it and the last lattice index K = floor((t1 - t0)/dt), exactly as trace() computes them
    /// from bounds(). Empty: bounds().
    openvdb::CoordBBox latticeBox;
    /// continuous index box, half-open per axis [min, max): this part evaluates exactly the lattice
    /// points whose index-space position lies in it (a contiguous range of k).
    openvdb::Vec3d ownedMin, ownedMax;
};

/// @brief Counters accumulated over rays.
struct RayStats {
    std::uint64_t rays = 0;          ///< rays traced
    std::uint64_t samples = 0;       ///< lattice samples evaluated
    std::uint64_t refineSamples = 0; ///< extra samples of iso refinement
    std::uint64_t visible = 0; ///< lattice samples that added colour: DVR non-zero opacity, iso
                               ///< hits (refined), MIP none
    std::uint64_t spans = 0;   ///< spans returned by the hierarchical DDA
    /// lattice samples in quiet cells or positions (SkipMask.h), not evaluated
    std::uint64_t quiet = 0;
    double lengthInBounds = 0.0; ///< world ray length inside bounds()
    /// world ray length inside spans (equal to lengthInBounds without skipping)
    double lengthMarched = 0.0;
    /// @brief Adds @a o to this.
    void add(const RayStats& o);
};

/// @brief Traces rays through one field; copy it per thread (copies share the skip mask).
class RayMarcher
{
public:
    /// @brief Prepares marching of @a sampler's field (builds the skip mask when opt.skip).
    /// @throws splinevdb::Error for a non-positive step or a Dvr mode with an empty transfer
    /// function.
    RayMarcher(const Sampler& sampler, const MarchOptions& opt);
    /// @brief A copy with its own Sampler and intersector (for another thread).
    RayMarcher(const RayMarcher& other);
    /// @brief Not assignable.
    RayMarcher& operator=(const RayMarcher&) = delete;
    ~RayMarcher();

    /// @brief Traces the world ray origin + t dir, t >= 0 (@a dir need not be unit); counters go to
    /// @a stats if given.
    RayResult trace(const openvdb::Vec3d& origin, const openvdb::Vec3d& dir,
                    RayStats* stats = nullptr);
    /// @brief Traces the part @a segment of the ray: the lattice points it owns (iso: the intervals
    /// [k, k + 1] of its own k, so it may evaluate the point after its last, from the halo).
    /// @details DVR accumulates its points front to back (its own early termination) and returns
    /// premultiplied rgba; MIP returns the maximum over its points in RayResult::value (and its
    /// rgba mapping); iso returns its first hit. A part that owns no point returns the empty
    /// result. Compositing the parts (iso: nearest depth; MIP: max; DVR: 'over' in ray order) gives
    /// trace(origin, dir): iso and MIP bit-identical, DVR to float rounding without early
    /// termination.
    RayResult trace(const openvdb::Vec3d& origin, const openvdb::Vec3d& dir,
                    const RaySegment& segment, RayStats* stats = nullptr);

    /// @brief The skip mask (null when skipping is off).
    const SkipMask* skipMask() const;
    /// @brief Index box of the marched region (bounds of the field).
    const openvdb::CoordBBox& bounds() const;
    /// @brief The options.
    const MarchOptions& options() const;

private:
    struct Impl;
    RayResult traceLattice(const openvdb::Vec3d& origin, const openvdb::Vec3d& dir,
                           const RaySegment* segment, RayStats* stats);
    std::unique_ptr<Impl> mImpl;
};

} // namespace splinevdb
