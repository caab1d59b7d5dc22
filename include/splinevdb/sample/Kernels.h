/// @file Kernels.h
/// @brief One-dimensional reconstruction kernels and their per-tap weights.
///
/// Conventions (docs/bspline.md §1): a sample position x = i + t with
/// i = floor(x) and t in [0,1). Four-tap kernels use the taps i-1, i, i+1, i+2
/// in that order. Samples (or coefficients) sit at integer index coordinates.
/// Derivative weights are per index unit; divide by the voxel spacing h for
/// world units (the Sampler does this through the grid transform).
/// @par Example
/// @code
/// const double x = 3.25;                  // sample position along one axis
/// const int i = int(std::floor(x));       // taps i-1 .. i+2
/// double w[4], d[4];
/// splinevdb::bsplineWeights(x - i, w);      // value weights, sum to 1
/// splinevdb::bsplineDerivWeights(x - i, d); // derivative weights, per index unit
/// double value = 0, slope = 0;
/// for (int t = 0; t < 4; ++t) value += w[t] * c[i - 1 + t], slope += d[t] * c[i - 1 + t];
/// @endcode
#pragma once

#include <cmath>

namespace splinevdb {
namespace kernels {

/// @brief Cubic B-spline kernel beta3(x) (docs/bspline.md §1).
template <typename T> inline T bspline3(T x)
{
    const T a = std::abs(x);
    if (a < T(1)) return T(2) / T(3) - a * a + a * a * a / T(2);
    if (a < T(2)) {
        const T u = T(2) - a;
        return u * u * u / T(6);
    }
    return T(0);
}

/// @brief Quadratic B-spline kernel beta2(x), used by the derivative identity.
template <typename T> inline T bspline2(T x)
{
    const T a = std::abs(x);
    if (a < T(0.5)) return T(0.75) - a * a;
    if (a < T(1.5)) {
        const T u = a - T(1.5);
        return u * u / T(2);
    }
    return T(0);
}

/// @brief Derivative of beta3, beta3'(x).
template <typename T> inline T bspline3Derivative(T x)
{
    const T a = std::abs(x), s = x < T(0) ? T(-1) : T(1);
    if (a < T(1)) return s * (T(1.5) * a * a - T(2) * a);
    if (a < T(2)) {
        const T u = T(2) - a;
        return -s * u * u / T(2);
    }
    return T(0);
}

/// @brief Mitchell-Netravali BC-family kernel (B=1,C=0 B-spline; B=0,C=1/2 Catmull-Rom).
template <typename T> inline T mitchellNetravali(T x, T B, T C)
{
    const T a = std::abs(x), a2 = a * a, a3 = a2 * a;
    if (a < T(1))
        return ((T(12) - T(9) * B - T(6) * C) * a3 + (T(-18) + T(12) * B + T(6) * C) * a2
                + (T(6) - T(2) * B))
               / T(6);
    if (a < T(2))
        return ((-B - T(6) * C) * a3 + (T(6) * B + T(30) * C) * a2 + (T(-12) * B - T(48) * C) * a
                + (T(8) * B + T(24) * C))
               / T(6);
    return T(0);
}

/// @brief Derivative of the Mitchell-Netravali BC-family kernel.
template <typename T> inline T mitchellNetravaliDerivative(T x, T B, T C)
{
    const T a = std::abs(x), a2 = a * a, s = x < T(0) ? T(-1) : T(1);
    if (a < T(1))
        return s
               * (T(3) * (T(12) - T(9) * B - T(6) * C) * a2
                  + T(2) * (T(-18) + T(12) * B + T(6) * C) * a)
               / T(6);
    if (a < T(2))
        return s
               * (T(3) * (-B - T(6) * C) * a2 + T(2) * (T(6) * B + T(30) * C) * a
                  + (T(-12) * B - T(48) * C))
               / T(6);
    return T(0);
}

/// @brief Cubic B-spline weights w(t) for taps i-1..i+2 (docs/bspline.md §1).
template <typename T> inline void bsplineWeights(T t, T w[4])
{
    const T t2 = t * t, t3 = t2 * t, u = T(1) - t;
    w[0] = u * u * u / T(6);
    w[1] = (T(3) * t3 - T(6) * t2 + T(4)) / T(6);
    w[2] = (T(-3) * t3 + T(3) * t2 + T(3) * t + T(1)) / T(6);
    w[3] = t3 / T(6);
}

/// @brief Cubic B-spline first-derivative weights w'(t) for taps i-1..i+2.
template <typename T> inline void bsplineDerivWeights(T t, T d[4])
{
    const T t2 = t * t, u = T(1) - t;
    d[0] = -u * u / T(2);
    d[1] = T(1.5) * t2 - T(2) * t;
    d[2] = T(-1.5) * t2 + t + T(0.5);
    d[3] = t2 / T(2);
}

/// @brief Cubic B-spline second-derivative weights w''(t) for taps i-1..i+2.
template <typename T> inline void bsplineSecondWeights(T t, T s[4])
{
    s[0] = T(1) - t;
    s[1] = T(3) * t - T(2);
    s[2] = T(1) - T(3) * t;
    s[3] = t;
}

/// @brief BC-family weights, first and second derivative weights for taps i-1..i+2.
/// @details Polynomial pieces of mitchellNetravali() evaluated at distances
/// 1+t, t, 1-t, 2-t; any output pointer may be null.
template <typename T> inline void bcWeights(T t, T B, T C, T w[4], T d[4], T s[4])
{
    // Inner piece p(a) = (P3 a^3 + P2 a^2 + P0)/6, outer q(a) = (Q3 a^3 + Q2 a^2 + Q1 a + Q0)/6.
    const T P3 = T(12) - T(9) * B - T(6) * C, P2 = T(-18) + T(12) * B + T(6) * C,
            P0 = T(6) - T(2) * B;
    const T Q3 = -B - T(6) * C, Q2 = T(6) * B + T(30) * C, Q1 = T(-12) * B - T(48) * C,
            Q0 = T(8) * B + T(24) * C;
    const T sixth = T(1) / T(6);
    auto p = [&](T a) { return (P3 * a * a * a + P2 * a * a + P0) * sixth; };
    auto q = [&](T a) { return (Q3 * a * a * a + Q2 * a * a + Q1 * a + Q0) * sixth; };
    auto p1 = [&](T a) { return (T(3) * P3 * a * a + T(2) * P2 * a) * sixth; };
    auto q1 = [&](T a) { return (T(3) * Q3 * a * a + T(2) * Q2 * a + Q1) * sixth; };
    auto p2 = [&](T a) { return (T(6) * P3 * a + T(2) * P2) * sixth; };
    auto q2 = [&](T a) { return (T(6) * Q3 * a + T(2) * Q2) * sixth; };
    // Tap k sits at distance x - (i-1+k) = t+1, t, t-1, t-2 from the sample;
    // kernel k(x - tap); d/dx of k(x - tap) = k'(x - tap); k' is odd.
    if (w) {
        w[0] = q(T(1) + t);
        w[1] = p(t);
        w[2] = p(T(1) - t);
        w[3] = q(T(2) - t);
    }
    if (d) {
        d[0] = q1(T(1) + t);
        d[1] = p1(t);
        d[2] = -p1(T(1) - t);
        d[3] = -q1(T(2) - t);
    }
    if (s) {
        s[0] = q2(T(1) + t);
        s[1] = p2(t);
        s[2] = p2(T(1) - t);
        s[3] = q2(T(2) - t);
    }
}

/// @brief Catmull-Rom weights (B=0, C=1/2) in the closed form of docs/bspline.md §1.
template <typename T> inline void catmullRomWeights(T t, T w[4])
{
    const T t2 = t * t, t3 = t2 * t;
    w[0] = (-t3 + T(2) * t2 - t) / T(2);
    w[1] = (T(3) * t3 - T(5) * t2 + T(2)) / T(2);
    w[2] = (T(-3) * t3 + T(4) * t2 + t) / T(2);
    w[3] = (t3 - t2) / T(2);
}

} // namespace kernels
} // namespace splinevdb
