/// @file FilterTraits.h
/// @brief The facts of each reconstruction filter, in one constexpr table (the policies that
/// OpenVDB's tools/Interpolation.h keeps in its PointSampler / BoxSampler / QuadraticSampler
/// classes), read by the sampler, the marcher and the value bounds.
/// @details A filter reads, per axis, the taps floor(x) - (taps/2 - 1) .. floor(x) + taps/2 of
/// the samples (or of the prefiltered coefficients, needsCoefficients), docs/bspline.md §1.
/// @code
/// #include <splinevdb/sample/FilterTraits.h>
///
/// constexpr const splinevdb::FilterTraits& t =
///     splinevdb::filterTraits(splinevdb::Filter::CatmullRom);
/// static_assert(t.taps == 4 && !t.convex, "Catmull-Rom overshoots");
/// @endcode
#pragma once

#include <splinevdb/sample/Filter.h>

namespace splinevdb {

/// @brief What the code needs to know about one filter.
struct FilterTraits {
    Filter filter;         ///< the filter these facts are of
    int taps;              ///< value taps per axis (2 or 4)
    bool convex;           ///< non-negative weights summing to 1: values stay within the range read
    bool cubicBSpline;     ///< the uniform cubic B-spline kernel (4 non-negative weights per axis)
    bool continuous;       ///< the reconstruction is continuous across cell faces (Nearest is not)
    bool analyticGradient; ///< Gradient::Analytic is defined
    bool hessian;          ///< second derivatives are available
    bool needsCoefficients; ///< reads prefiltered B-spline coefficients instead of the samples
    double bcB, bcC; ///< the BC-family cubic's parameters (Catmull-Rom, Mitchell; 0 otherwise)
};

/// @brief The table, in the order of the Filter enum.
inline constexpr FilterTraits kFilterTraits[] = {
    //  filter                taps convex cubicB continuous analytic hessian coeffs  B        C
    {Filter::Nearest, 2, true, false, false, false, false, false, 0.0, 0.0},
    {Filter::Trilinear, 2, true, false, true, true, false, false, 0.0, 0.0},
    {Filter::CatmullRom, 4, false, false, true, true, true, false, 0.0, 0.5},
    {Filter::Mitchell, 4, false, false, true, true, true, false, 1.0 / 3, 1.0 / 3},
    {Filter::BSplineApprox, 4, true, true, true, true, true, false, 0.0, 0.0},
    {Filter::BSplineInterp, 4, true, true, true, true, true, true, 0.0, 0.0},
};

/// @brief The facts of filter @a f.
constexpr const FilterTraits& filterTraits(Filter f) { return kFilterTraits[int(f)]; }

static_assert(filterTraits(Filter::Nearest).filter == Filter::Nearest
                  && filterTraits(Filter::BSplineInterp).filter == Filter::BSplineInterp,
              "kFilterTraits is in the order of the Filter enum");

/// @brief True when the pair is defined (everything except Nearest + Analytic).
constexpr bool isValidPair(Filter f, Gradient g)
{
    return g != Gradient::Analytic || filterTraits(f).analyticGradient;
}
/// @brief True for the filters whose second derivatives (Hessian) are available.
constexpr bool hasHessian(Filter f) { return filterTraits(f).hessian; }
/// @brief True when the filter reads prefiltered B-spline coefficients instead of the samples.
constexpr bool needsCoefficients(Filter f) { return filterTraits(f).needsCoefficients; }
/// @brief True for filters whose weights are non-negative, so values stay within the data range.
constexpr bool isConvex(Filter f) { return filterTraits(f).convex; }
/// @brief True for the cubic B-splines (the uniform cubic B-spline kernel: 4 non-negative weights
/// per axis).
constexpr bool isCubicBSpline(Filter f) { return filterTraits(f).cubicBSpline; }

} // namespace splinevdb
