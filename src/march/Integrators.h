// Private to src/march/: the three integrators a RayMarcher chooses from once per ray (by template,
// so that no sample pays for a mode switch or an indirect call). Each has the same small interface,
// called by the LatticeWalker (LatticeWalker.h) in increasing lattice order:
//   bool done() const                         the ray's result is final (hit, opaque, saturated)
//   static constexpr bool kQuietHasSide       quiet runs need the integrator's consent (iso)
//   bool skipsQuiet(bool below) const         with kQuietHasSide: may a quiet run with that side,
//                                             contiguous with the last point, be skipped?
//   void quiet(bool below)                    a quiet run was skipped (with kQuietHasSide)
//   void evaluate(k, t, p, contiguous)        evaluate lattice point k at index position p
//   void finish()                             write the result (rgba, depth, normal, value)
#pragma once

#include <splinevdb/shade/Shading.h>

#include "MarchSetup.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

namespace splinevdb {
namespace march {

/// First crossing of the iso value between consecutive lattice points, refined and shaded.
class IsoIntegrator
{
public:
    static constexpr bool kQuietHasSide = true;
    explicit IsoIntegrator(const RayContext& c) : C(c), mFrame(lightFrame(c.ray.d, c.S.opt.shading))
    {}
    bool done() const { return mDone; }
    /// A quiet run contiguous with the last point is skipped when its side is the last point's sign
    /// (else the crossing between them needs the values).
    bool skipsQuiet(bool below) const { return below == (mPrevF < 0.0f); }
    void quiet(bool below)
    {
        mPrevF = below ? -1.0f : 1.0f;
        mPrevExact = false;
    }
    void evaluate(std::int64_t k, double t, const openvdb::Vec3d& p, bool contiguous)
    {
        const float iso = C.S.opt.iso;
        const float f = C.smp.value(p) - iso;
        if (contiguous && ((f < 0.0f) != (mPrevF < 0.0f))) {
            if (!mPrevExact) { // the bracket's start was only known by its sign
                mPrevF = C.smp.value(C.ray.posAt(C.ray.tAt(k - 1))) - iso;
                ++C.st.refineSamples;
            }
            refineAndShade(C.ray.tAt(k - 1), mPrevF, t, f);
            ++C.st.visible;
            mDone = true;
        }
        mPrevF = f;
        mPrevExact = true;
    }
    void finish() {}

private:
    void refineAndShade(double a, float fa, double b, float fb);
    const RayContext C;
    const LightFrame mFrame;
    float mPrevF = 0.0f;
    // mPrevF was evaluated (false: only its sign is known, from a quiet bound)
    bool mPrevExact = true;
    bool mDone = false;
};

/// Bracketed root of f - iso on [a, b] (signs of fa and fb differ), shaded. Newton's method on the
/// ray with the filter's own gradient (each step's sample gives value and gradient, which the
/// shading needs anyway), safeguarded by the bracket: a step that leaves it, or a derivative of the
/// wrong sign, falls back to the Illinois variant of regula falsi. Stops when a Newton step is
/// within the tolerance (the root is then far closer than that: the error squares) or the bracket
/// is; the normal is the gradient at the last sample.
inline void IsoIntegrator::refineAndShade(double a, float fa, double b, float fb)
{
    const Setup& S = C.S;
    const MarchOptions& O = S.opt;
    const openvdb::Vec3d& di = C.ray.di;
    const bool grad = S.shaded;
    double ga = fa, gb = fb; // Illinois' weighted end values
    int side = 0;
    auto falsi = [&]() {
        double m = gb != ga ? a - ga * (b - a) / (gb - ga) : 0.5 * (a + b);
        if (!(m > a && m < b)) m = 0.5 * (a + b);
        return m;
    };
    double x = falsi();
    Sample sx;
    for (int it = 0; it < 64; ++it) {
        sx = grad ? C.smp.sample(C.ray.posAt(x))
                  : Sample{C.smp.value(C.ray.posAt(x)), openvdb::Vec3f(0.0f)};
        ++C.st.refineSamples;
        const float fx = sx.value - O.iso;
        if (fx == 0.0f) break;
        if ((fx < 0.0f) == (fa < 0.0f)) {
            a = x;
            fa = fx;
            ga = fx;
            if (side == -1) gb *= 0.5;
            side = -1;
        } else {
            b = x;
            fb = fx;
            gb = fx;
            if (side == 1) ga *= 0.5;
            side = 1;
        }
        // derivative along the ray per unit t: index-space gradient . index-space direction
        const double dfdt = double(sx.gradient[0]) * di[0] + double(sx.gradient[1]) * di[1]
                            + double(sx.gradient[2]) * di[2];
        const double xn = x - double(fx) / dfdt;
        const bool newtonOk =
            grad && std::isfinite(xn) && xn >= a && xn <= b && ((fb > fa) == (dfdt > 0.0));
        if (newtonOk && std::abs(xn - x) <= S.refineTol) {
            x = xn;
            break;
        }
        if ((b - a) <= S.refineTol) {
            x = std::min(std::max(xn, a), b);
            if (!newtonOk) x = falsi();
            break;
        }
        x = newtonOk ? xn : falsi();
    }
    const openvdb::Vec3d gw = C.smp.gradientToWorld(openvdb::Vec3d(sx.gradient));
    const openvdb::Vec3d n = surfaceNormal(gw, O.normals, C.ray.d, O.twoSided);
    const openvdb::Vec3f c = blinnPhong(O.shading.surfaceColor, n, mFrame, O.shading);
    C.res.rgba = openvdb::Vec4f(c[0], c[1], c[2], 1.0f);
    C.res.normal = openvdb::Vec3f(n);
    C.res.depth = float(x);
}

/// Emission-absorption front to back through the transfer function, shaded by the gradient.
class DvrIntegrator
{
public:
    static constexpr bool kQuietHasSide = false;
    explicit DvrIntegrator(const RayContext& c)
        : C(c), mFrame(lightFrame(c.ray.d, c.S.opt.shading)),
          mFastShade(c.S.shaded && c.S.gradientLinear)
    {
        if (mFastShade)
            mShader.emplace(c.ray.d, mFrame, c.S.opt.normals, c.S.gradientMatrix, c.S.opt.shading);
    }
    bool done() const { return mDone; }
    bool skipsQuiet(bool) const { return true; }
    void quiet(bool) {}
    void evaluate(std::int64_t, double t, const openvdb::Vec3d& p, bool)
    {
        const Setup& S = C.S;
        // After a visible sample the next is likely visible too: then the value comes with
        // the gradient from one evaluation (where that value is exactly value(p)).
        Sample s;
        bool haveSample = false;
        float v;
        if (S.valueFromSample && mPrevVisible) {
            s = C.smp.sample(p);
            v = s.value;
            haveSample = true;
        } else {
            v = C.smp.value(p);
        }
        const openvdb::Vec4f e = S.opt.tf(v);
        mPrevVisible = e[3] > 0.0f;
        if (!(e[3] > 0.0f)) return;
        ++C.st.visible;
        accumulate(e, t, p, s, haveSample);
    }
    void finish() { C.res.rgba = openvdb::Vec4f(mC[0], mC[1], mC[2], 1.0f - mT); }

private:
    SPLINEVDB_MARCH_INLINE void accumulate(const openvdb::Vec4f& e, double t,
                                           const openvdb::Vec3d& p, Sample& s, bool haveSample)
    {
        const Setup& S = C.S;
        const MarchOptions& O = S.opt;
        // Opacity for the step: 1 - (1 - a)^step (the default half-voxel step is a square root).
        const float keep = 1.0f - std::min(e[3], 0.999999f);
        const float a = 1.0f
                        - (S.stepVoxels == 0.5f   ? std::sqrt(keep)
                           : S.stepVoxels == 1.0f ? keep
                                                  : std::pow(keep, S.stepVoxels));
        openvdb::Vec3f c(e[0], e[1], e[2]);
        if (S.shaded) {
            if (!haveSample) s = C.smp.sample(p);
            const openvdb::Vec3f lit =
                mFastShade
                    ? (*mShader)(c, s.gradient)
                    : blinnPhong(c,
                                 surfaceNormal(C.smp.gradientToWorld(openvdb::Vec3d(s.gradient)),
                                               O.normals, C.ray.d, true),
                                 mFrame, O.shading);
            float w = s.gradient.length() / S.gradRef;
            w = std::isfinite(w) ? std::min(std::max(w, 0.0f), 1.0f) : 0.0f;
            c = c * (1.0f - w) + lit * w;
        }
        mC += c * (mT * a);
        mT *= 1.0f - a;
        if (!std::isfinite(C.res.depth) && mT <= 0.5f) {
            C.res.depth = float(t);
            if (S.shaded)
                C.res.normal = openvdb::Vec3f(surfaceNormal(
                    C.smp.gradientToWorld(openvdb::Vec3d(s.gradient)), O.normals, C.ray.d, true));
        }
        if (1.0f - mT >= float(O.earlyAlpha)) mDone = true;
    }
    const RayContext C;
    const LightFrame mFrame;
    // DVR shading of many samples (float; the double pair for non-linear maps)
    const bool mFastShade;
    std::optional<GradientShader> mShader;
    openvdb::Vec3f mC{0.0f};
    float mT = 1.0f;
    bool mPrevVisible = false; // the last sample had non-zero opacity
    bool mDone = false;
};

/// Maximum of the values at the lattice points, mapped through the window [mipLo, mipHi].
class MipIntegrator
{
public:
    static constexpr bool kQuietHasSide = false;
    explicit MipIntegrator(const RayContext& c) : C(c) {}
    bool done() const { return mDone; }
    bool skipsQuiet(bool) const { return true; }
    void quiet(bool) {}
    void evaluate(std::int64_t, double, const openvdb::Vec3d& p, bool)
    {
        mMax = std::max(mMax, C.smp.value(p));
        if (mMax >= C.S.opt.mipHi) mDone = true;
    }
    void finish()
    {
        const MarchOptions& O = C.S.opt;
        const float m = std::max(mMax, O.mipLo);
        float g = (m - O.mipLo) / (O.mipHi - O.mipLo);
        g = std::isfinite(g) ? std::min(std::max(g, 0.0f), 1.0f) : 0.0f;
        C.res.rgba = openvdb::Vec4f(g, g, g, g);
        C.res.value = mMax;
    }

private:
    const RayContext C;
    float mMax = -std::numeric_limits<float>::infinity();
    bool mDone = false;
};

} // namespace march
} // namespace splinevdb
