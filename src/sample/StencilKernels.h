// Private to sample/ (included by Sampler.cpp): the separable evaluation of value, gradient and
// Hessian on an S^3 stencil of coefficients.
//
// Per axis, a sample position x = i + t (i = floor(x)) gets up to four weight
// vectors over an S-tap frame starting at i - (S/2 - 1):
//   a  value weights of the filter
//   d  derivative weights of the chosen estimator
//   p  weights of the estimator across the other axes (a for central/analytic,
//      linear [0, 1-t, t, 0] for improved-central: the bilinear blend of the
//      four grid lines through the cell's corners)
//   s  second-derivative weights (Hessian, analytic only)
// value = a(x) a(y) a(z) S;  g_x = d(x) p(y) p(z) S, and cyclically.
// The stencil is contracted along z (contiguous), then y, then x, sharing the
// partial sums between value, gradient and Hessian.
#pragma once

#include <splinevdb/sample/FilterTraits.h>
#include <splinevdb/sample/Kernels.h>

#include "Simd4.h"

#include <algorithm>
#include <type_traits>

namespace splinevdb {
namespace stencil {

constexpr int kMaxS = 6;

/// A sampler's stencil configuration: the filter, the gradient estimator and their frame.
struct Config {
    Filter filter;
    Gradient gradient;
    int S;         // frame taps
    int lead;      // origin = floor(x) - lead
    bool sharedP;  // p == a
    bool bspline4; // cubic B-spline with no gradient or the analytic one: the fast path
};

// The rest has internal linkage, as the code of one translation unit (Sampler.cpp): the compiler
// inlines and specialises it there as it sees fit.
namespace {

/// Number of taps per axis of the value weights.
int valueTaps(Filter f) { return filterTraits(f).taps; }

/// Frame size: value taps, +2 for central differences, at least 4 for improved-central.
int frameTaps(Filter f, Gradient g)
{
    const int v = valueTaps(f);
    if (g == Gradient::Central) return v + 2;
    if (g == Gradient::ImprovedCentral) return std::max(v, 4);
    return v;
}

Config makeConfig(Filter f, Gradient g)
{
    Config c{f, g, frameTaps(f, g), 0, g != Gradient::ImprovedCentral, false};
    c.lead = c.S / 2 - 1;
    c.bspline4 = isCubicBSpline(f) && (g == Gradient::None || g == Gradient::Analytic);
    return c;
}

/// Value weights of filter f over its own valueTaps(f) frame.
template <typename T> void valueWeights(Filter f, T t, T* a)
{
    switch (f) {
    case Filter::Nearest:
        a[0] = t < T(0.5) ? T(1) : T(0);
        a[1] = T(1) - a[0];
        break;
    case Filter::Trilinear:
        a[0] = T(1) - t;
        a[1] = t;
        break;
    case Filter::CatmullRom:
        kernels::catmullRomWeights(t, a);
        break;
    case Filter::Mitchell:
        kernels::bcWeights<T>(t, T(1) / T(3), T(1) / T(3), a, nullptr, nullptr);
        break;
    case Filter::BSplineApprox:
    case Filter::BSplineInterp:
        kernels::bsplineWeights(t, a);
        break;
    }
}

/// Analytic derivative (and second derivative) weights over the value frame.
template <typename T> void analyticWeights(Filter f, T t, T* d, T* s)
{
    switch (f) {
    case Filter::Nearest:
        d[0] = d[1] = T(0);
        if (s) s[0] = s[1] = T(0);
        break;
    case Filter::Trilinear:
        d[0] = T(-1);
        d[1] = T(1);
        if (s) s[0] = s[1] = T(0);
        break;
    case Filter::CatmullRom:
        kernels::bcWeights<T>(t, T(0), T(0.5), nullptr, d, s);
        break;
    case Filter::Mitchell:
        kernels::bcWeights<T>(t, T(1) / T(3), T(1) / T(3), nullptr, d, s);
        break;
    case Filter::BSplineApprox:
    case Filter::BSplineInterp:
        kernels::bsplineDerivWeights(t, d);
        if (s) kernels::bsplineSecondWeights(t, s);
        break;
    }
}

template <typename T> struct AxisWeights {
    T a[kMaxS], p[kMaxS], d[kMaxS], s[kMaxS];
};

template <typename T> void axisWeights(const Config& c, T t, bool hess, AxisWeights<T>& w)
{
    const int v = valueTaps(c.filter), pad = (c.S - v) / 2;
    for (int k = 0; k < kMaxS; ++k)
        w.a[k] = w.p[k] = w.d[k] = w.s[k] = T(0); // fixed bound: no memset call
    valueWeights(c.filter, t, w.a + pad);
    switch (c.gradient) {
    case Gradient::None:
        break;
    case Gradient::Analytic:
        analyticWeights(c.filter, t, w.d + pad, hess ? w.s + pad : nullptr);
        break;
    case Gradient::Central: // (A(x+1) - A(x-1)) / 2
        for (int k = 0; k < c.S; ++k)
            w.d[k] = ((k > 0 ? w.a[k - 1] : T(0)) - (k + 1 < c.S ? w.a[k + 1] : T(0))) * T(0.5);
        break;
    case Gradient::ImprovedCentral: // frame is 4 taps i-1..i+2
        kernels::bsplineDerivWeights(t, w.d);
        w.p[1] = T(1) - t;
        w.p[2] = t;
        break;
    }
    if (c.sharedP)
        for (int k = 0; k < kMaxS; ++k) w.p[k] = w.a[k];
}

template <typename T> struct Result {
    T v = 0, g[3] = {0, 0, 0}, h[6] = {0, 0, 0, 0, 0, 0};
}; // h: xx yy zz xy xz yz

/// Stencil layout: st[(i*S + j)*S + k], i along x, j along y, k along z (z contiguous, as in a VDB
/// leaf).
template <int S, typename T, bool grad, bool sharedP, bool hess>
void evaluate(const float* st, const AxisWeights<T> w[3], Result<T>& r)
{
    const AxisWeights<T>&X = w[0], &Y = w[1], &Z = w[2];
    T za[S][S], zp[S][S], zd[S][S], zs[S][S];
    for (int i = 0; i < S; ++i)
        for (int j = 0; j < S; ++j) {
            const float* line = st + (i * S + j) * S;
            T sa = 0, sp = 0, sd = 0, ss = 0;
            for (int k = 0; k < S; ++k) {
                const T v = T(line[k]);
                sa += Z.a[k] * v;
                if (grad) {
                    sd += Z.d[k] * v;
                    if (!sharedP) sp += Z.p[k] * v;
                }
                if (hess) ss += Z.s[k] * v;
            }
            za[i][j] = sa;
            zd[i][j] = sd;
            zp[i][j] = sharedP ? sa : sp;
            zs[i][j] = ss;
        }
    T v = 0, gx = 0, gy = 0, gz = 0, hxx = 0, hyy = 0, hzz = 0, hxy = 0, hxz = 0, hyz = 0;
    for (int i = 0; i < S; ++i) {
        T ya_za = 0, yp_zp = 0, yd_zp = 0, yp_zd = 0, ys_za = 0, ya_zs = 0, ya_zd = 0, yd_zd = 0;
        for (int j = 0; j < S; ++j) {
            ya_za += Y.a[j] * za[i][j];
            if (grad) {
                yd_zp += Y.d[j] * zp[i][j];
                if (sharedP) {
                    yp_zd += Y.a[j] * zd[i][j];
                } else {
                    yp_zp += Y.p[j] * zp[i][j];
                    yp_zd += Y.p[j] * zd[i][j];
                }
            }
            if (hess) {
                ys_za += Y.s[j] * za[i][j];
                ya_zs += Y.a[j] * zs[i][j];
                yd_zd += Y.d[j] * zd[i][j];
            }
        }
        if (sharedP) yp_zp = ya_za;
        ya_zd = yp_zd; // equal when sharedP (the only case with hess)
        (void)ya_zd;
        (void)ys_za;
        (void)ya_zs;
        (void)yd_zd;
        v += X.a[i] * ya_za;
        if (grad) {
            gx += X.d[i] * yp_zp;
            gy += X.p[i] * yd_zp;
            gz += X.p[i] * yp_zd;
        }
        if (hess) {
            hxx += X.s[i] * ya_za;
            hyy += X.a[i] * ys_za;
            hzz += X.a[i] * ya_zs;
            hxy += X.d[i] * yd_zp;
            hxz += X.d[i] * ya_zd;
            hyz += X.a[i] * yd_zd;
        }
    }
    r.v = v;
    r.g[0] = gx;
    r.g[1] = gy;
    r.g[2] = gz;
    r.h[0] = hxx;
    r.h[1] = hyy;
    r.h[2] = hzz;
    r.h[3] = hxy;
    r.h[4] = hxz;
    r.h[5] = hyz;
}

/// The hot case, S = 4 in float without Hessian, written with 4-wide vectors
/// (GCC/Clang vector extensions: SSE on x86-64, NEON on arm64) over the x taps.
using detail::hsum;
using detail::load4;
using detail::v4sf;

template <bool grad, bool sharedP>
void evaluate4f(const float* st, const AxisWeights<float> w[3], Result<float>& r)
{
    // Contract x first, with vectors over the 4 contiguous z taps of each (i, j) row.
    const AxisWeights<float>&X = w[0], &Y = w[1], &Z = w[2];
    v4sf xa[4], xd[4], xp[4];
    for (int j = 0; j < 4; ++j) {
        const v4sf s0 = load4(st + (0 * 4 + j) * 4), s1 = load4(st + (1 * 4 + j) * 4),
                   s2 = load4(st + (2 * 4 + j) * 4), s3 = load4(st + (3 * 4 + j) * 4);
        xa[j] = X.a[0] * s0 + X.a[1] * s1 + X.a[2] * s2 + X.a[3] * s3;
        if (grad) {
            xd[j] = X.d[0] * s0 + X.d[1] * s1 + X.d[2] * s2 + X.d[3] * s3;
            if (!sharedP) xp[j] = X.p[0] * s0 + X.p[1] * s1 + X.p[2] * s2 + X.p[3] * s3;
        }
    }
    const v4sf aa = Y.a[0] * xa[0] + Y.a[1] * xa[1] + Y.a[2] * xa[2] + Y.a[3] * xa[3];
    const v4sf za = load4(Z.a);
    r.v = hsum(za * aa);
    if (!grad) return;
    const v4sf* XP = sharedP ? xa : xp;
    const float* YP = sharedP ? Y.a : Y.p;
    const v4sf dp = YP[0] * xd[0] + YP[1] * xd[1] + YP[2] * xd[2] + YP[3] * xd[3];     // d_x p_y
    const v4sf pd = Y.d[0] * XP[0] + Y.d[1] * XP[1] + Y.d[2] * XP[2] + Y.d[3] * XP[3]; // p_x d_y
    const v4sf pp = sharedP ? aa : YP[0] * XP[0] + YP[1] * XP[1] + YP[2] * XP[2] + YP[3] * XP[3];
    const v4sf zp = sharedP ? za : load4(Z.p);
    r.g[0] = hsum(zp * dp);
    r.g[1] = hsum(zp * pd);
    r.g[2] = hsum(load4(Z.d) * pp);
}

/// evaluate4f<grad, true> with plain weight arrays (the B-spline fast path: value weights a,
/// derivative weights d per axis) on the stencil's 16 z rows row[i*4 + j], read where they lie;
/// the same operations in the same order as evaluate4f on a gathered stencil, so the same bits.
template <bool grad>
void evaluate4fBSpline(const float* const* row, const float a[3][4], const float d[3][4],
                       Result<float>& r)
{
    v4sf xa[4], xd[4];
    for (int j = 0; j < 4; ++j) {
        const v4sf s0 = load4(row[0 * 4 + j]), s1 = load4(row[1 * 4 + j]),
                   s2 = load4(row[2 * 4 + j]), s3 = load4(row[3 * 4 + j]);
        xa[j] = a[0][0] * s0 + a[0][1] * s1 + a[0][2] * s2 + a[0][3] * s3;
        if (grad) xd[j] = d[0][0] * s0 + d[0][1] * s1 + d[0][2] * s2 + d[0][3] * s3;
    }
    const v4sf aa = a[1][0] * xa[0] + a[1][1] * xa[1] + a[1][2] * xa[2] + a[1][3] * xa[3];
    const v4sf za = load4(a[2]);
    r.v = hsum(za * aa);
    if (!grad) return;
    const v4sf dp = a[1][0] * xd[0] + a[1][1] * xd[1] + a[1][2] * xd[2] + a[1][3] * xd[3];
    const v4sf pd = d[1][0] * xa[0] + d[1][1] * xa[1] + d[1][2] * xa[2] + d[1][3] * xa[3];
    r.g[0] = hsum(za * dp);
    r.g[1] = hsum(za * pd);
    r.g[2] = hsum(load4(d[2]) * aa);
}

/// S = 6 (central differences of a cubic filter) in float: each row of 6 z taps
/// is read as two 4-wide vectors; lanes 6 and 7 hold the next row's values (or
/// the stencil's zero padding) and meet zero z weights, so they never contribute.
struct V8 {
    v4sf lo, hi;
};
inline V8 load8(const float* p) { return {load4(p), load4(p + 4)}; }
inline V8 fma8(V8 acc, float w, V8 v) { return {acc.lo + w * v.lo, acc.hi + w * v.hi}; }
inline float dot8(const V8& a, const V8& b) { return hsum(a.lo * b.lo) + hsum(a.hi * b.hi); }

template <bool grad>
void evaluate6f(const float* st, const AxisWeights<float> w[3], Result<float>& r)
{
    const AxisWeights<float>&X = w[0], &Y = w[1], &Z = w[2];
    const v4sf zero = {0, 0, 0, 0};
    V8 xa[6], xd[6];
    for (int j = 0; j < 6; ++j) {
        V8 a{zero, zero}, d{zero, zero};
        for (int i = 0; i < 6; ++i) {
            const V8 row = load8(st + (i * 6 + j) * 6);
            a = fma8(a, X.a[i], row);
            if (grad) d = fma8(d, X.d[i], row);
        }
        xa[j] = a;
        xd[j] = d;
    }
    V8 aa{zero, zero}, dp{zero, zero}, pd{zero, zero};
    for (int j = 0; j < 6; ++j) {
        aa = fma8(aa, Y.a[j], xa[j]);
        if (grad) {
            dp = fma8(dp, Y.a[j], xd[j]);
            pd = fma8(pd, Y.d[j], xa[j]);
        }
    }
    float za[8] = {0, 0, 0, 0, 0, 0, 0, 0}, zd[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (int k = 0; k < 6; ++k) {
        za[k] = Z.a[k];
        zd[k] = Z.d[k];
    }
    const V8 vza = load8(za);
    r.v = dot8(vza, aa);
    if (!grad) return;
    r.g[0] = dot8(vza, dp);
    r.g[1] = dot8(vza, pd);
    r.g[2] = dot8(load8(zd), aa);
}

} // namespace

} // namespace stencil
} // namespace splinevdb
