/// @file BatchSampler.h
/// @brief Reconstruction at many points at once: points binned by the leaf their stencil starts in,
/// evaluated leaf by leaf on TBB, results in the caller's order.
///
/// A Sampler keeps the (up to 2x2x2) leaves around its last stencil, so points that fall in the
/// same leaf are read from cache; random points miss it nearly every time. BatchSampler sorts
/// the points by that leaf (a stable parallel counting sort over the box of leaves the points
/// touch; a comparison sort when they are spread too thinly for one). For the cubic B-splines
/// in float with no or the analytic gradient, each leaf with enough points then has its stencil
/// data (the leaf and the 3 voxels past it along each axis) copied once into a dense block, and
/// its points are evaluated on that block; everything else (other filters and estimators,
/// Hessians, double precision, sparse leaves) is evaluated by a Sampler copy per task. Each
/// result is bit-for-bit what the Sampler gives at that point alone (the dense evaluation does
/// the Sampler's operations in its order). Points outside the active region read the tiles and
/// background there, as the Sampler does.
///
/// @code
/// splinevdb::Sampler sampler(*grid, coefficients.get(), Filter::BSplineInterp,
///                            Gradient::Analytic);
/// splinevdb::BatchSampler batch(sampler);
/// std::vector<float> values(points.size()), gradients(3 * points.size());
/// batch.evaluate(points.data(), points.size(), /*world=*/true, values.data(), gradients.data());
/// @endcode
#pragma once

#include <splinevdb/sample/Sampler.h>

#include <openvdb/openvdb.h>

#include <cstddef>

namespace splinevdb {

/// @brief Wall-clock seconds of the phases of one BatchSampler::evaluate call.
struct BatchPhases {
    double check = 0.0;    ///< every point checked, the box of leaves found
    double bin = 0.0;      ///< the points sorted by leaf
    double evaluate = 0.0; ///< leaf by leaf evaluation, results written in the caller's order
};

/// @brief Evaluates a Sampler at arrays of points in parallel, leaf by leaf.
class BatchSampler
{
public:
    /// @brief Evaluates copies of @a prototype (which must outlive the BatchSampler; it is only
    /// copied, never called).
    explicit BatchSampler(const Sampler& prototype) : mProto(&prototype) {}

    /// @brief Values (and gradients, and Hessians) at @a n points.
    /// @param points  @a n positions, index space, or world space (the data grid's transform) when
    ///                @a world
    /// @param values  @a n values out
    /// @param gradients null, or 3 @a n floats out: gradient (x, y, z) of each point, in the
    ///        points' space (Sampler::sample; zero when the estimator is None)
    /// @param hessians null, or 9 @a n floats out: each point's Hessian row by row, in the points'
    ///        space (Sampler::sampleHessian: then the gradients are the analytic ones, as there)
    /// @param phases null, or where the call's phase times are written (benchmarks)
    /// @throws splinevdb::Error naming the first point (in the caller's order) that is not finite
    ///         or lies outside the VDB index range; nothing is evaluated then.
    void evaluate(const openvdb::Vec3d* points, std::size_t n, bool world, float* values,
                  float* gradients = nullptr, float* hessians = nullptr,
                  BatchPhases* phases = nullptr) const;

private:
    const Sampler* mProto;
};

} // namespace splinevdb
