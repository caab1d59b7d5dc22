/// @file Filter.h
/// @brief Names of the reconstruction filters and gradient estimators (their facts:
/// FilterTraits.h).
#pragma once

#include <string>
#include <vector>

namespace splinevdb {

/// @brief Value reconstruction filter.
enum class Filter {
    Nearest,       ///< nearest sample (round to the closest voxel centre)
    Trilinear,     ///< tensor-product linear interpolation of the samples
    CatmullRom,    ///< BC-family cubic B=0, C=1/2 on the samples (interpolating, not convex)
    Mitchell,      ///< BC-family cubic B=C=1/3 on the samples
    BSplineApprox, ///< cubic B-spline using the samples as coefficients (approximating, convex)
    BSplineInterp  ///< cubic B-spline on prefiltered coefficients (interpolating)
};

/// @brief Gradient estimator.
/// @details With A(x) the filter's value reconstruction:
/// - Central: central differences at the nodes, interpolated by the filter's own
///   value weights. For every linear shift-invariant filter this equals
///   (A(x + e_a) - A(x - e_a)) / 2, the central difference of the reconstruction
///   with a one-voxel step; at a node it is the textbook (f[k+1]-f[k-1])/2 (of the
///   coefficients, for BSplineInterp). Nearest uses the nearest node's difference.
/// - ImprovedCentral (docs/bspline.md §7): component a is the 1D cubic B-spline
///   derivative (weights w', docs/bspline.md §1) taken along the grid lines parallel
///   to axis a at the fractional coordinate x_a. The lines used are the four lines
///   through the cell's corner nodes (floor and floor+1 of the two other
///   coordinates); their four 1D derivatives are blended bilinearly by the
///   fractional positions in the other two axes. Coefficients are the prefiltered
///   ones for BSplineInterp, the samples otherwise.
/// - Analytic: the exact derivative of the filter's kernel (for the B-splines the
///   tensor-product derivative, docs/bspline.md §7). Not defined for Nearest.
enum class Gradient {
    None,            ///< value only
    Central,         ///< node central differences interpolated by the filter
    ImprovedCentral, ///< 1D cubic B-spline derivatives along grid lines, bilinearly blended
    Analytic         ///< exact derivative of the filter's reconstruction
};

/// @brief Command-line name of a filter, e.g. "bspline-interp".
const char* filterName(Filter f);
/// @brief Command-line name of a gradient estimator, e.g. "improved-central".
const char* gradientName(Gradient g);
/// @brief Parses a filter name; throws splinevdb::Error listing the valid names.
Filter parseFilter(const std::string& name);
/// @brief Parses a gradient name; throws splinevdb::Error listing the valid names.
Gradient parseGradient(const std::string& name);
/// @brief All filters, in order of increasing cost.
std::vector<Filter> allFilters();
/// @brief All gradient estimators that produce a gradient (excludes None).
std::vector<Gradient> allGradients();
} // namespace splinevdb

// The facts of each filter (taps, convexity, valid gradients, ...) and the predicates on them.
#include <splinevdb/sample/FilterTraits.h>
