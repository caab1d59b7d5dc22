/// @file Prefilter.h
/// @brief Direct cubic B-spline transform (Unser's prefilter) on dense lines and volumes.
///
/// The prefilter turns samples f into coefficients c such that the cubic
/// B-spline sum_k c[k] beta3(x - k) passes through every sample (docs/bspline.md §2).
/// Dense arrays are x fastest: element (i,j,k) is at i + nx*(j + ny*k).
/// @par Example
/// @code
/// std::vector<float> f(nx * ny * nz);               // samples, x fastest
/// splinevdb::prefilterVolume(f.data(), nx, ny, nz); // now B-spline coefficients (mirror boundary)
/// splinevdb::PrefilterOptions line;
/// line.boundary = splinevdb::Boundary::Constant; // the VDB convention: background beyond the ends
/// splinevdb::prefilterLine(row.data(), row.size(), 1, line);
/// @endcode
#pragma once

#include <cstddef>
#include <cstdint>

namespace splinevdb {

/// @brief How a line is continued past its ends.
enum class Boundary {
    Mirror,   ///< whole-sample symmetric, d c b | a b c d | c b a (scipy 'mirror')
    Constant, ///< the samples continue as a constant background value on both sides (the VDB
              ///< meaning)
    Periodic  ///< the line repeats (scipy 'grid-wrap')
};

/// @brief The cubic B-spline pole z = sqrt(3) - 2 (docs/bspline.md §2).
constexpr double kBSplinePole = -0.267949192431122706472553658494127633;

/// @brief Horizon H = ceil(ln tol / ln |z|) of the mirror causal initialisation (docs/bspline.md
/// §2).
int causalHorizon(double tolerance);

/// @brief Halo width in voxels beyond which sparse coefficients differ from the background
/// by less than @a relTolerance times max|f - b| in 3D (docs/bspline.md §3: 21.3 |z|^d).
int coefficientHalo(double relTolerance);

/// @brief Options of the prefilter.
struct PrefilterOptions {
    Boundary boundary = Boundary::Mirror; ///< line continuation
    double background = 0.0;              ///< value outside the line, for Boundary::Constant
    double tolerance = 1e-7;              ///< truncation tolerance of the mirror initialisation sum
};

/// @brief Prefilters one strided line in place; recursions run in @a Acc (double), storage in @a T.
/// @details Implements docs/bspline.md §2 exactly: gain 6, causal pass with the
/// boundary's initial value, anticausal pass. A mirror or periodic line of length 1
/// is left unchanged. Throws splinevdb::Error when the result is not finite.
template <typename T, typename Acc = double>
void prefilterLine(T* data, std::size_t n, std::ptrdiff_t stride, const PrefilterOptions& opt = {});

/// @brief Prefilters a dense x-fastest volume in place along x, then y, then z (TBB-parallel over
/// lines).
/// @details Mirror and periodic axes of length 1 are skipped. The recursions run in
/// double; float storage rounds each stored value once, so the error stays within
/// a few float ulps of the data range whatever the line length (measured in
/// tests/coeff). Throws splinevdb::Error on non-finite input or output.
void prefilterVolume(float* data, std::size_t nx, std::size_t ny, std::size_t nz,
                     const PrefilterOptions& opt = {});
/// @brief Double-precision reference version of prefilterVolume().
void prefilterVolume(double* data, std::size_t nx, std::size_t ny, std::size_t nz,
                     const PrefilterOptions& opt = {});

} // namespace splinevdb
