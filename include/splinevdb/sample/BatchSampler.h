/// @file BatchSampler.h
/// @brief Reconstruction at many points at once: points binned by the leaf their stencil starts in,
/// evaluated leaf by leaf on TBB with one Sampler copy per task, results in the caller's order.
///
/// A Sampler keeps the (up to 2x2x2) leaves around its last stencil, so points that fall in the
/// same leaf are read from cache; random points miss it nearly every time. BatchSampler sorts
/// the points by that leaf (a counting sort over the leaves the points touch; a parallel sort
/// when they are spread too thinly for one), then evaluates runs of the sorted order in
/// parallel. Each result is bit-for-bit what the Sampler gives at that point alone.
///
/// @code
/// splinevdb::Sampler sampler(*grid, coefficients.get(), Filter::BSplineInterp, Gradient::Analytic);
/// splinevdb::BatchSampler batch(sampler);
/// std::vector<float> values(points.size()), gradients(3 * points.size());
/// batch.evaluate(points.data(), points.size(), /*world=*/true, values.data(), gradients.data());
/// @endcode
#pragma once

#include <splinevdb/sample/Sampler.h>

#include <openvdb/openvdb.h>

#include <cstddef>

namespace splinevdb {

/// @brief Evaluates a Sampler at arrays of points in parallel, leaf by leaf.
class BatchSampler
{
public:
    /// @brief Evaluates copies of @a prototype (which must outlive the BatchSampler; it is only copied, never called).
    explicit BatchSampler(const Sampler& prototype) : mProto(&prototype) {}

    /// @brief Values (and gradients, and Hessians) at @a n points.
    /// @param points  @a n positions, index space, or world space (the data grid's transform) when @a world
    /// @param values  @a n values out
    /// @param gradients null, or 3 @a n floats out: gradient (x, y, z) of each point, in the points' space
    ///        (Sampler::sample; zero when the estimator is None)
    /// @param hessians null, or 9 @a n floats out: each point's Hessian row by row, in the points' space
    ///        (Sampler::sampleHessian: then the gradients are the analytic ones, as there)
    /// @throws splinevdb::Error naming the first point (in the caller's order) that is not finite or
    ///         lies outside the VDB index range; nothing is evaluated then.
    void evaluate(const openvdb::Vec3d* points, std::size_t n, bool world, float* values, float* gradients = nullptr,
                  float* hessians = nullptr) const;

private:
    const Sampler* mProto;
};

} // namespace splinevdb
