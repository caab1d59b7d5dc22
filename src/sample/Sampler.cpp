// The Sampler: its position checks, the stencil it keeps between samples, and the dispatch to
// the evaluation of StencilKernels.h over the stencil StencilBlocks.h gathers.
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/util/Error.h>

#include "StencilBlocks.h"
#include "StencilKernels.h"

#include <cmath>
#include <limits>
#include <type_traits>

namespace splinevdb {

using namespace stencil;

namespace {

using Accessor = openvdb::FloatGrid::ConstAccessor;

[[noreturn]] void badPosition(const openvdb::Vec3d& p)
{
    throw Error("sample position (" + std::to_string(p[0]) + ", " + std::to_string(p[1]) + ", "
                + std::to_string(p[2]) + ") is not finite or lies outside the VDB index range");
}

} // namespace

std::pair<int, int> stencilSupport(Filter f, Gradient g)
{
    const Config c = makeConfig(f, g);
    return {-c.lead, c.S - 1 - c.lead};
}

struct Sampler::Impl {
    explicit Impl(const openvdb::FloatGrid& grid) : acc(grid.getConstAccessor()) {}
    Accessor acc;
    // The data's index-to-world map, held once (Transform::baseMap() returns a shared_ptr by value:
    // an atomic reference count per call, contended between threads). For a linear map the
    // inverse transpose of the Jacobian is constant: ijt's columns are applyIJT of the unit
    // vectors.
    openvdb::math::MapBase::ConstPtr map;
    bool linear = false;
    openvdb::Mat3d ijt = openvdb::Mat3d::identity();
    void setMap(const openvdb::math::Transform& xf)
    {
        map = xf.baseMap();
        linear = map->isLinear();
        if (linear)
            for (int c = 0; c < 3; ++c) {
                openvdb::Vec3d e(0.0);
                e[c] = 1.0;
                const openvdb::Vec3d col = map->applyIJT(e);
                for (int r = 0; r < 3; ++r) ijt(r, c) = col[r];
            }
    }
    void configure(Filter f, Gradient g)
    {
        config = makeConfig(f, g);
        valueConfig = makeConfig(f, Gradient::None); // values alone read the narrower stencil
        hessConfig = makeConfig(f, Gradient::Analytic);
    }
    Config config{Filter::Nearest, Gradient::None, 2, 0, true, false}, valueConfig = config,
                                                                       hessConfig = config;
    openvdb::Coord cachedOrigin{std::numeric_limits<int>::min()};
    int cachedS = 0;
    BlockCache blocks;
    alignas(32) float stencil[kMaxS * kMaxS * kMaxS + 8] = {}; // + padding read by evaluate6f
    const float* rows[16] = {};                                // fast path: the stencil's z rows
    openvdb::Coord rowsOrigin{std::numeric_limits<int>::min()};

    /// Value, and with @a grad the gradient, with @a hess the Hessian too, of configuration @a c
    /// at index-space position @a p; throws Error when @a p is not finite or too far out.
    template <typename T>
    Result<T> eval(const Config& c, const openvdb::Vec3d& p, bool grad, bool hess);
    /// eval<float> of a cubic B-spline configuration (c.bspline4) without Hessian.
    Result<float> evalBSpline4(const openvdb::Vec3d& p, bool grad);
    /// Fills stencil[] with the c.S^3 coefficients at origin @a o unless it holds them already.
    void gatherStencil(const Config& c, const openvdb::Coord& o);
};

namespace {

/// The contraction of stencil @a st with the weights @a w for configuration @a c, dispatched to
/// the compile-time variant of evaluate (the 4- and 6-tap float cases to their vector forms), so
/// the inner loops carry no flags. Forced inline into eval, the sampler's hot path.
template <typename T>
__attribute__((always_inline)) inline void contract(const Config& c, const float* st,
                                                    const AxisWeights<T> w[3], bool grad, bool hess,
                                                    Result<T>& r)
{
    constexpr bool f32 = std::is_same<T, float>::value;
    if (hess) {
        if (c.S == 4)
            evaluate<4, T, true, true, true>(st, w, r);
        else if (c.S == 2)
            evaluate<2, T, true, true, true>(st, w, r);
        else
            evaluate<6, T, true, true, true>(st, w, r);
    } else if (!grad) {
        if constexpr (f32) {
            if (c.S == 4) {
                evaluate4f<false, true>(st, w, r);
                return;
            }
        }
        if (c.S == 4)
            evaluate<4, T, false, true, false>(st, w, r);
        else if (c.S == 2)
            evaluate<2, T, false, true, false>(st, w, r);
        else
            evaluate<6, T, false, true, false>(st, w, r);
    } else if (c.sharedP) {
        if constexpr (f32) {
            if (c.S == 4) {
                evaluate4f<true, true>(st, w, r);
                return;
            }
            if (c.S == 6) {
                evaluate6f<true>(st, w, r);
                return;
            }
        }
        if (c.S == 4)
            evaluate<4, T, true, true, false>(st, w, r);
        else if (c.S == 2)
            evaluate<2, T, true, true, false>(st, w, r);
        else
            evaluate<6, T, true, true, false>(st, w, r);
    } else {
        if constexpr (f32) {
            if (c.S == 4) {
                evaluate4f<true, false>(st, w, r);
                return;
            }
        }
        if (c.S == 4)
            evaluate<4, T, true, false, false>(st, w, r);
        else if (c.S == 2)
            evaluate<2, T, true, false, false>(st, w, r);
        else
            evaluate<6, T, true, false, false>(st, w, r);
    }
}

} // namespace

// evalBSpline4 and gatherStencil are forced inline: each is a step of eval, the sampler's hot path.
__attribute__((always_inline)) inline Result<float>
Sampler::Impl::evalBSpline4(const openvdb::Vec3d& p, bool grad)
{
    // The hot path of the renderer: four B-spline weights per axis straight into plain
    // arrays (no zeroed 6-tap frames), the same arithmetic as the general path.
    alignas(16) float a[3][4], d[3][4];
    openvdb::Coord o;
    for (int ax = 0; ax < 3; ++ax) {
        const int i = int(p[ax]);
        const int fi = i - (p[ax] < double(i) ? 1 : 0);
        o[ax] = fi - 1;
        const float t = float(p[ax] - double(fi));
        kernels::bsplineWeights(t, a[ax]);
        if (grad) kernels::bsplineDerivWeights(t, d[ax]);
    }
    if (o != rowsOrigin) {
        blocks.rows<4>(acc, o, rows, stencil);
        rowsOrigin = o;
        // stencil[] now holds spilled rows
        cachedOrigin = openvdb::Coord(std::numeric_limits<int>::min());
    }
    Result<float> r;
    if (grad)
        evaluate4fBSpline<true>(rows, a, d, r);
    else
        evaluate4fBSpline<false>(rows, a, d, r);
    return r;
}

__attribute__((always_inline)) inline void Sampler::Impl::gatherStencil(const Config& c,
                                                                        const openvdb::Coord& o)
{
    if (o == cachedOrigin && c.S == cachedS) return;
    if (c.S == 4)
        blocks.gather<4>(acc, o, stencil);
    else if (c.S == 2)
        blocks.gather<2>(acc, o, stencil);
    else
        blocks.gather<6>(acc, o, stencil);
    cachedOrigin = o;
    cachedS = c.S;
    // the fast path's rows may point into stencil[]
    rowsOrigin = openvdb::Coord(std::numeric_limits<int>::min());
}

template <typename T>
Result<T> Sampler::Impl::eval(const Config& c, const openvdb::Vec3d& p, bool grad, bool hess)
{
    constexpr double kLimit = double(std::numeric_limits<int>::max() - 16);
    if (!(std::abs(p[0]) < kLimit && std::abs(p[1]) < kLimit && std::abs(p[2]) < kLimit))
        badPosition(p);
    if constexpr (std::is_same<T, float>::value) {
        if (c.bspline4 && !hess) return evalBSpline4(p, grad);
    }
    AxisWeights<T> w[3];
    openvdb::Coord o;
    for (int a = 0; a < 3; ++a) {
        // floor without a libm call (portable builds have no roundsd): |p| < INT_MAX was checked
        const int i = int(p[a]);
        const int fi = i - (p[a] < double(i) ? 1 : 0);
        const double fl = double(fi);
        o[a] = fi - c.lead;
        axisWeights<T>(c, T(p[a] - fl), hess, w[a]);
    }
    gatherStencil(c, o);
    Result<T> r;
    contract<T>(c, stencil, w, grad, hess, r);
    return r;
}

Sampler::Sampler(const openvdb::FloatGrid& data, const openvdb::FloatGrid* coefficients, Filter f,
                 Gradient g, Precision p)
    : mData(&data), mGrid(&data), mFilter(f), mGradient(g), mPrecision(p), mImpl(nullptr)
{
    if (!isValidPair(f, g))
        throw Error(std::string("gradient '") + gradientName(g) + "' is not defined for filter '"
                    + filterName(f)
                    + "' (nearest-neighbour reconstruction has no derivative; use central)");
    if (needsCoefficients(f)) {
        if (!coefficients)
            throw Error(std::string("filter '") + filterName(f)
                        + "' needs the B-spline coefficient grid of '" + data.getName()
                        + "' (see buildCoefficients)");
        mGrid = coefficients;
    }
    mImpl = new Impl(*mGrid);
    mImpl->configure(f, g);
    mImpl->setMap(mData->transform());
}

Sampler::Sampler(const Sampler& o)
    : mData(o.mData), mGrid(o.mGrid), mFilter(o.mFilter), mGradient(o.mGradient),
      mPrecision(o.mPrecision), mImpl(new Impl(*o.mGrid))
{
    mImpl->configure(mFilter, mGradient);
    mImpl->setMap(mData->transform());
}

Sampler::~Sampler() { delete mImpl; }

bool Sampler::sampleValueIsValue() const
{
    // The same frame: the value's partial sums are formed alike with or without the gradient's.
    return mImpl->config.S == mImpl->valueConfig.S && mImpl->config.lead == mImpl->valueConfig.lead;
}

float Sampler::value(const openvdb::Vec3d& p)
{
    if (mPrecision == Precision::Double)
        return float(mImpl->eval<double>(mImpl->valueConfig, p, false, false).v);
    return mImpl->eval<float>(mImpl->valueConfig, p, false, false).v;
}

Sample Sampler::sample(const openvdb::Vec3d& p)
{
    const bool grad = mGradient != Gradient::None;
    const Config& c = mImpl->config;
    Sample s;
    if (mPrecision == Precision::Double) {
        const auto r = mImpl->eval<double>(c, p, grad, false);
        s.value = float(r.v);
        s.gradient = openvdb::Vec3f(float(r.g[0]), float(r.g[1]), float(r.g[2]));
    } else {
        const auto r = mImpl->eval<float>(c, p, grad, false);
        s.value = r.v;
        s.gradient = openvdb::Vec3f(r.g[0], r.g[1], r.g[2]);
    }
    return s;
}

Sample Sampler::sampleWorld(const openvdb::Vec3d& w)
{
    Sample s = sample(mData->transform().worldToIndex(w));
    s.gradient = openvdb::Vec3f(gradientToWorld(openvdb::Vec3d(s.gradient)));
    return s;
}

SampleHessian Sampler::sampleHessian(const openvdb::Vec3d& p)
{
    if (!hasHessian(mFilter))
        throw Error(std::string("filter '") + filterName(mFilter) + "' has no second derivatives");
    // The Hessian (and the gradient returned with it) is always the analytic one of the filter.
    SampleHessian s;
    auto fill = [&](const auto& r) {
        s.value = float(r.v);
        s.gradient = openvdb::Vec3f(float(r.g[0]), float(r.g[1]), float(r.g[2]));
        s.hessian = openvdb::math::Mat3f(float(r.h[0]), float(r.h[3]), float(r.h[4]), float(r.h[3]),
                                         float(r.h[1]), float(r.h[5]), float(r.h[4]), float(r.h[5]),
                                         float(r.h[2]));
    };
    if (mPrecision == Precision::Double)
        fill(mImpl->eval<double>(mImpl->hessConfig, p, true, true));
    else
        fill(mImpl->eval<float>(mImpl->hessConfig, p, true, true));
    return s;
}

SampleHessian Sampler::sampleHessianWorld(const openvdb::Vec3d& w)
{
    SampleHessian s = sampleHessian(mData->transform().worldToIndex(w));
    s.gradient = openvdb::Vec3f(gradientToWorld(openvdb::Vec3d(s.gradient)));
    s.hessian = openvdb::math::Mat3f(hessianToWorld(openvdb::Mat3d(s.hessian)));
    return s;
}

openvdb::Vec3d Sampler::gradientToWorld(const openvdb::Vec3d& g) const
{
    if (mImpl->linear) {
        const openvdb::Mat3d& m = mImpl->ijt;
        return openvdb::Vec3d(m(0, 0) * g[0] + m(0, 1) * g[1] + m(0, 2) * g[2],
                              m(1, 0) * g[0] + m(1, 1) * g[1] + m(1, 2) * g[2],
                              m(2, 0) * g[0] + m(2, 1) * g[1] + m(2, 2) * g[2]);
    }
    return mImpl->map->applyIJT(g);
}

bool Sampler::gradientMatrix(openvdb::Mat3d& m) const
{
    if (!mImpl->linear) return false;
    m = mImpl->ijt;
    return true;
}

openvdb::Mat3d Sampler::hessianToWorld(const openvdb::Mat3d& h) const
{
    return mImpl->map->applyIJC(h);
}

} // namespace splinevdb
