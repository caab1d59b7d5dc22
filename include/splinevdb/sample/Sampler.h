/// @file Sampler.h
/// @brief Value, gradient and Hessian reconstruction from a FloatGrid through a VDB ValueAccessor.
///
/// Index space: voxel centres at integer coordinates (voxel (i,j,k) is the
/// sample at index position (i,j,k)). World space: the grid's transform.
/// Gradients are computed in index space and mapped to world space with the
/// transform's inverse transpose Jacobian (math::MapBase::applyIJT), Hessians
/// with J^-T H J^-1 (applyIJC), so anisotropic and rotated voxels are exact.
///
/// Each call gathers the stencil once (4x4x4 for the cubic filters; 6x6x6 for
/// central differences of a cubic filter; directly from the leaf buffer when the
/// stencil lies in one leaf) and evaluates value and gradient from shared
/// separable partial sums. A Sampler owns a ValueAccessor, so it is not
/// thread-safe: give each thread (TBB task) its own copy; copies are cheap and
/// get a fresh accessor. It also caches pointers to the (up to 2x2x2) leaves
/// around the last stencil, so the grids must not change while it reads them.
#pragma once

#include <splinevdb/sample/Filter.h>

#include <openvdb/openvdb.h>

#include <utility>

namespace splinevdb {

/// @brief Floating-point type used to evaluate the stencil sums.
enum class Precision {
    Float, ///< float accumulation (default; see the README's "Numerical behaviour" for its measured
           ///< error)
    Double ///< double accumulation (reference)
};

/// @brief A reconstructed value and its gradient.
struct Sample {
    float value = 0.0f; ///< reconstructed value
    /// gradient (index or world space, as the call says)
    openvdb::Vec3f gradient{0.0f, 0.0f, 0.0f};
};

/// @brief A reconstructed value, its gradient and its Hessian.
struct SampleHessian {
    float value = 0.0f;                        ///< reconstructed value
    openvdb::Vec3f gradient{0.0f, 0.0f, 0.0f}; ///< gradient
    /// symmetric matrix of second derivatives
    openvdb::math::Mat3f hessian = openvdb::math::Mat3f::zero();
};

/// @brief Index offsets [lo, hi] relative to floor(x) of the samples one evaluation reads, per
/// axis.
std::pair<int, int> stencilSupport(Filter f, Gradient g);

/// @brief Reconstructs a FloatGrid's field at arbitrary positions.
class Sampler
{
public:
    /// @brief Samples @a data with filter @a f and gradient estimator @a g.
    /// @param coefficients the B-spline coefficient grid of @a data; required when
    ///        needsCoefficients(f), ignored otherwise. Must outlive the Sampler.
    /// @throws splinevdb::Error for an invalid pair or a missing coefficient grid.
    Sampler(const openvdb::FloatGrid& data, const openvdb::FloatGrid* coefficients, Filter f,
            Gradient g, Precision p = Precision::Float);
    /// @brief A copy with its own, fresh accessor (for another thread).
    Sampler(const Sampler& other);
    /// @brief Not assignable (it holds a reference to the grid).
    Sampler& operator=(const Sampler&) = delete;
    ~Sampler();

    /// @brief Value at index-space position @a p.
    float value(const openvdb::Vec3d& p);
    /// @brief Value and index-space gradient at index-space position @a p (gradient zero when the
    /// estimator is None).
    Sample sample(const openvdb::Vec3d& p);
    /// @brief Value and world-space gradient at world-space position @a w.
    Sample sampleWorld(const openvdb::Vec3d& w);
    /// @brief Value, gradient and Hessian in index space at @a p (analytic; requires
    /// hasHessian(filter())).
    SampleHessian sampleHessian(const openvdb::Vec3d& p);
    /// @brief Value, gradient and Hessian in world space at world position @a w.
    SampleHessian sampleHessianWorld(const openvdb::Vec3d& w);

    /// @brief True when sample(p).value is bit-for-bit value(p) (the gradient reads the value's own
    /// stencil).
    /// @details Then a caller that wants the gradient of most samples can take the value from
    /// sample() alone; false where the gradient's frame is wider than the value's (central
    /// differences; improved-central on the two-tap filters).
    bool sampleValueIsValue() const;

    /// @brief Maps an index-space gradient to world space (inverse transpose Jacobian).
    openvdb::Vec3d gradientToWorld(const openvdb::Vec3d& g) const;
    /// @brief The constant matrix gradientToWorld() applies (world gradient = @a m * index
    /// gradient) when the grid's map is linear; false (and @a m untouched) otherwise.
    bool gradientMatrix(openvdb::Mat3d& m) const;
    /// @brief Maps an index-space Hessian to world space (J^-T H J^-1).
    openvdb::Mat3d hessianToWorld(const openvdb::Mat3d& h) const;

    /// @brief The filter.
    Filter filter() const { return mFilter; }
    /// @brief The gradient estimator.
    Gradient gradient() const { return mGradient; }
    /// @brief The evaluation precision.
    Precision precision() const { return mPrecision; }
    /// @brief The grid the stencils are read from (the coefficients for BSplineInterp, the data
    /// otherwise).
    const openvdb::FloatGrid& stencilGrid() const { return *mGrid; }
    /// @brief The grid being reconstructed.
    const openvdb::FloatGrid& dataGrid() const { return *mData; }

private:
    struct Impl;
    const openvdb::FloatGrid* mData;
    const openvdb::FloatGrid* mGrid;
    Filter mFilter;
    Gradient mGradient;
    Precision mPrecision;
    Impl* mImpl;
};

} // namespace splinevdb
