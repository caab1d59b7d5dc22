// Stencil gathering and separable evaluation of value, gradient and Hessian.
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
#include <splinevdb/sample/Kernels.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/util/Error.h>

#include "Simd4.h"


#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

namespace splinevdb {

namespace {

constexpr int kMaxS = 6;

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

struct Config {
    Filter filter;
    Gradient gradient;
    int S;          // frame taps
    int lead;       // origin = floor(x) - lead
    bool sharedP;   // p == a
    bool bspline4;  // cubic B-spline with no gradient or the analytic one: the fast path
};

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
    case Filter::Nearest: a[0] = t < T(0.5) ? T(1) : T(0); a[1] = T(1) - a[0]; break;
    case Filter::Trilinear: a[0] = T(1) - t; a[1] = t; break;
    case Filter::CatmullRom: kernels::catmullRomWeights(t, a); break;
    case Filter::Mitchell: kernels::bcWeights<T>(t, T(1) / T(3), T(1) / T(3), a, nullptr, nullptr); break;
    case Filter::BSplineApprox:
    case Filter::BSplineInterp: kernels::bsplineWeights(t, a); break;
    }
}

/// Analytic derivative (and second derivative) weights over the value frame.
template <typename T> void analyticWeights(Filter f, T t, T* d, T* s)
{
    switch (f) {
    case Filter::Nearest: d[0] = d[1] = T(0); if (s) s[0] = s[1] = T(0); break;
    case Filter::Trilinear: d[0] = T(-1); d[1] = T(1); if (s) s[0] = s[1] = T(0); break;
    case Filter::CatmullRom: kernels::bcWeights<T>(t, T(0), T(0.5), nullptr, d, s); break;
    case Filter::Mitchell: kernels::bcWeights<T>(t, T(1) / T(3), T(1) / T(3), nullptr, d, s); break;
    case Filter::BSplineApprox:
    case Filter::BSplineInterp:
        kernels::bsplineDerivWeights(t, d);
        if (s) kernels::bsplineSecondWeights(t, s);
        break;
    }
}

template <typename T> struct AxisWeights { T a[kMaxS], p[kMaxS], d[kMaxS], s[kMaxS]; };

template <typename T> void axisWeights(const Config& c, T t, bool hess, AxisWeights<T>& w)
{
    const int v = valueTaps(c.filter), pad = (c.S - v) / 2;
    for (int k = 0; k < kMaxS; ++k) w.a[k] = w.p[k] = w.d[k] = w.s[k] = T(0); // fixed bound: no memset call
    valueWeights(c.filter, t, w.a + pad);
    switch (c.gradient) {
    case Gradient::None: break;
    case Gradient::Analytic: analyticWeights(c.filter, t, w.d + pad, hess ? w.s + pad : nullptr); break;
    case Gradient::Central: // (A(x+1) - A(x-1)) / 2
        for (int k = 0; k < c.S; ++k)
            w.d[k] = ((k > 0 ? w.a[k - 1] : T(0)) - (k + 1 < c.S ? w.a[k + 1] : T(0))) * T(0.5);
        break;
    case Gradient::ImprovedCentral: // frame is 4 taps i-1..i+2
        kernels::bsplineDerivWeights(t, w.d);
        w.p[1] = T(1) - t; w.p[2] = t;
        break;
    }
    if (c.sharedP)
        for (int k = 0; k < kMaxS; ++k) w.p[k] = w.a[k];
}

template <typename T> struct Result { T v = 0, g[3] = {0, 0, 0}, h[6] = {0, 0, 0, 0, 0, 0}; }; // h: xx yy zz xy xz yz

/// Stencil layout: st[(i*S + j)*S + k], i along x, j along y, k along z (z contiguous, as in a VDB leaf).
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
                if (grad) { sd += Z.d[k] * v; if (!sharedP) sp += Z.p[k] * v; }
                if (hess) ss += Z.s[k] * v;
            }
            za[i][j] = sa; zd[i][j] = sd; zp[i][j] = sharedP ? sa : sp; zs[i][j] = ss;
        }
    T v = 0, gx = 0, gy = 0, gz = 0, hxx = 0, hyy = 0, hzz = 0, hxy = 0, hxz = 0, hyz = 0;
    for (int i = 0; i < S; ++i) {
        T ya_za = 0, yp_zp = 0, yd_zp = 0, yp_zd = 0, ys_za = 0, ya_zs = 0, ya_zd = 0, yd_zd = 0;
        for (int j = 0; j < S; ++j) {
            ya_za += Y.a[j] * za[i][j];
            if (grad) {
                yd_zp += Y.d[j] * zp[i][j];
                if (sharedP) { yp_zd += Y.a[j] * zd[i][j]; }
                else { yp_zp += Y.p[j] * zp[i][j]; yp_zd += Y.p[j] * zd[i][j]; }
            }
            if (hess) { ys_za += Y.s[j] * za[i][j]; ya_zs += Y.a[j] * zs[i][j]; yd_zd += Y.d[j] * zd[i][j]; }
        }
        if (sharedP) yp_zp = ya_za;
        ya_zd = yp_zd; // equal when sharedP (the only case with hess)
        (void)ya_zd; (void)ys_za; (void)ya_zs; (void)yd_zd;
        v += X.a[i] * ya_za;
        if (grad) { gx += X.d[i] * yp_zp; gy += X.p[i] * yd_zp; gz += X.p[i] * yp_zd; }
        if (hess) {
            hxx += X.s[i] * ya_za; hyy += X.a[i] * ys_za; hzz += X.a[i] * ya_zs;
            hxy += X.d[i] * yd_zp; hxz += X.d[i] * ya_zd; hyz += X.a[i] * yd_zd;
        }
    }
    r.v = v; r.g[0] = gx; r.g[1] = gy; r.g[2] = gz;
    r.h[0] = hxx; r.h[1] = hyy; r.h[2] = hzz; r.h[3] = hxy; r.h[4] = hxz; r.h[5] = hyz;
}

/// The hot case, S = 4 in float without Hessian, written with 4-wide vectors
/// (GCC/Clang vector extensions: SSE on x86-64, NEON on arm64) over the x taps.
using detail::v4sf;
using detail::load4;
using detail::hsum;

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
    const v4sf dp = YP[0] * xd[0] + YP[1] * xd[1] + YP[2] * xd[2] + YP[3] * xd[3]; // d_x p_y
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
void evaluate4fBSpline(const float* const* row, const float a[3][4], const float d[3][4], Result<float>& r)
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
        if (grad) { dp = fma8(dp, Y.a[j], xd[j]); pd = fma8(pd, Y.d[j], xa[j]); }
    }
    float za[8] = {0, 0, 0, 0, 0, 0, 0, 0}, zd[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (int k = 0; k < 6; ++k) { za[k] = Z.a[k]; zd[k] = Z.d[k]; }
    const V8 vza = load8(za);
    r.v = dot8(vza, aa);
    if (!grad) return;
    r.g[0] = dot8(vza, dp);
    r.g[1] = dot8(vza, pd);
    r.g[2] = dot8(load8(zd), aa);
}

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

/// The 2x2x2 leaf-sized blocks a stencil (S <= 8) can touch, with their data:
/// a leaf buffer, or a row of the tile value addressed with the x/y offset masked
/// out. Slots are probed lazily and kept while the stencil stays in the same
/// 2x2x2 block neighbourhood, so ray-coherent samples rarely touch the tree.
struct BlockCache {
    using LeafT = openvdb::FloatTree::LeafNodeType;
    static constexpr int kDim = int(LeafT::DIM), kMask = kDim - 1, kLog = int(LeafT::LOG2DIM);
    openvdb::Coord base{std::numeric_limits<int>::min()}; // leaf origin of slot (0,0,0)
    const float* data[8];
    int xyMask[8];
    bool valid[8];
    float tileRow[8][kDim];

    void reset(const openvdb::Coord& b)
    {
        base = b;
        for (bool& v : valid) v = false;
    }
    template <typename AccT> void fetch(AccT& acc, int slot)
    {
        const openvdb::Coord c = base.offsetBy(slot & 4 ? kDim : 0, slot & 2 ? kDim : 0, slot & 1 ? kDim : 0);
        if (const LeafT* leaf = acc.probeConstLeaf(c)) {
            data[slot] = leaf->buffer().data();
            xyMask[slot] = ~0;
        } else {
            std::fill(tileRow[slot], tileRow[slot] + kDim, acc.getValue(c));
            data[slot] = tileRow[slot];
            xyMask[slot] = 0;
        }
        valid[slot] = true;
    }

    /// Pointers to the S*S z rows of the S^3 stencil at origin o, row[i*S + j] (i along x):
    /// into the leaf buffers (or tile rows) where a row lies in one block, else into
    /// spill + (i*S + j)*S, where the rows that cross a z block boundary are copied.
    /// @return true when rows were copied into @a spill (the stencil crosses a z block boundary).
    /// Forced inline: it is the sampler's hot path, and as one function shared by the four
    /// stencil sizes GCC left it out of line (tracing 4% slower).
    template <int S, typename AccT> __attribute__((always_inline)) inline bool rows(AccT& acc, const openvdb::Coord& o, const float** row, float* spill)
    {
        static_assert(S <= kDim, "a stencil spans at most two blocks per axis");
        const openvdb::Coord b(o.x() & ~kMask, o.y() & ~kMask, o.z() & ~kMask);
        if (b != base) reset(b);
        const int lx0 = o.x() & kMask, ly0 = o.y() & kMask, lz = o.z() & kMask;
        const int nz0 = std::min(S, kDim - lz); // taps in the first z block
        const bool splitX = lx0 + S > kDim, splitY = ly0 + S > kDim, splitZ = nz0 < S;
        // make sure every slot this stencil touches is fetched
        for (int sx = 0; sx <= int(splitX); ++sx)
            for (int sy = 0; sy <= int(splitY); ++sy)
                for (int sz = 0; sz <= int(splitZ); ++sz) {
                    const int slot = (sx << 2) | (sy << 1) | sz;
                    if (!valid[slot]) fetch(acc, slot);
                }
        for (int i = 0; i < S; ++i) {
            const int xi = lx0 + i, sX = (xi >> kLog) << 2, oX = (xi & kMask) << (2 * kLog);
            for (int j = 0; j < S; ++j) {
                const int yj = ly0 + j, slot = sX | ((yj >> kLog) << 1), xy = oX | ((yj & kMask) << kLog);
                const float* p0 = data[slot] + (xy & xyMask[slot]) + lz;
                if (!splitZ) {
                    row[i * S + j] = p0;
                } else {
                    float* dst = spill + (i * S + j) * S;
                    const float* p1 = data[slot | 1] + (xy & xyMask[slot | 1]);
                    for (int k = 0; k < S; ++k) dst[k] = k < nz0 ? p0[k] : p1[k - nz0];
                    row[i * S + j] = dst;
                }
            }
        }
        return splitZ;
    }

    /// Copies the S^3 stencil at origin o into st[(i*S + j)*S + k] (z fastest, as in a leaf).
    template <int S, typename AccT> void gather(AccT& acc, const openvdb::Coord& o, float* st)
    {
        const float* row[S * S];
        if (rows<S>(acc, o, row, st)) return; // every row was copied into place
        for (int r = 0; r < S * S; ++r) std::memcpy(st + r * S, row[r], sizeof(float) * S); // constant size: a few moves
    }
};

struct Sampler::Impl {
    explicit Impl(const openvdb::FloatGrid& grid) : acc(grid.getConstAccessor()) {}
    Accessor acc;
    // The data's index-to-world map, held once (Transform::baseMap() returns a shared_ptr by value:
    // an atomic reference count per call, contended between threads). For a linear map the
    // inverse transpose of the Jacobian is constant: ijt's columns are applyIJT of the unit vectors.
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
    Config config{Filter::Nearest, Gradient::None, 2, 0, true, false}, valueConfig = config, hessConfig = config;
    openvdb::Coord cachedOrigin{std::numeric_limits<int>::min()};
    int cachedS = 0;
    BlockCache blocks;
    alignas(32) float stencil[kMaxS * kMaxS * kMaxS + 8] = {}; // + padding read by evaluate6f
    const float* rows[16] = {};                                  // fast path: the stencil's z rows
    openvdb::Coord rowsOrigin{std::numeric_limits<int>::min()};

    template <typename T> Result<T> eval(const Config& c, const openvdb::Vec3d& p, bool grad, bool hess);
};

template <typename T>
Result<T> Sampler::Impl::eval(const Config& c, const openvdb::Vec3d& p, bool grad, bool hess)
{
    constexpr double kLimit = double(std::numeric_limits<int>::max() - 16);
    if (!(std::abs(p[0]) < kLimit && std::abs(p[1]) < kLimit && std::abs(p[2]) < kLimit)) badPosition(p);
    if constexpr (std::is_same<T, float>::value) {
        if (c.bspline4 && !hess) {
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
                cachedOrigin = openvdb::Coord(std::numeric_limits<int>::min()); // stencil[] now holds spilled rows
            }
            Result<float> r;
            if (grad) evaluate4fBSpline<true>(rows, a, d, r);
            else evaluate4fBSpline<false>(rows, a, d, r);
            return r;
        }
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
    if (o != cachedOrigin || c.S != cachedS) {
        if (c.S == 4) blocks.gather<4>(acc, o, stencil);
        else if (c.S == 2) blocks.gather<2>(acc, o, stencil);
        else blocks.gather<6>(acc, o, stencil);
        cachedOrigin = o;
        cachedS = c.S;
        rowsOrigin = openvdb::Coord(std::numeric_limits<int>::min()); // the fast path's rows may point into stencil[]
    }
    Result<T> r;
    // compile-time variants: the inner loops carry no flags
    if (hess) {
        if (c.S == 4) evaluate<4, T, true, true, true>(stencil, w, r);
        else if (c.S == 2) evaluate<2, T, true, true, true>(stencil, w, r);
        else evaluate<6, T, true, true, true>(stencil, w, r);
    } else if (!grad) {
        if constexpr (std::is_same<T, float>::value) {
            if (c.S == 4) { evaluate4f<false, true>(stencil, w, r); return r; }
        }
        if (c.S == 4) evaluate<4, T, false, true, false>(stencil, w, r);
        else if (c.S == 2) evaluate<2, T, false, true, false>(stencil, w, r);
        else evaluate<6, T, false, true, false>(stencil, w, r);
    } else if (c.sharedP) {
        if constexpr (std::is_same<T, float>::value) {
            if (c.S == 4) { evaluate4f<true, true>(stencil, w, r); return r; }
            if (c.S == 6) { evaluate6f<true>(stencil, w, r); return r; }
        }
        if (c.S == 4) evaluate<4, T, true, true, false>(stencil, w, r);
        else if (c.S == 2) evaluate<2, T, true, true, false>(stencil, w, r);
        else evaluate<6, T, true, true, false>(stencil, w, r);
    } else {
        if constexpr (std::is_same<T, float>::value) {
            if (c.S == 4) { evaluate4f<true, false>(stencil, w, r); return r; }
        }
        if (c.S == 4) evaluate<4, T, true, false, false>(stencil, w, r);
        else if (c.S == 2) evaluate<2, T, true, false, false>(stencil, w, r);
        else evaluate<6, T, true, false, false>(stencil, w, r);
    }
    return r;
}

Sampler::Sampler(const openvdb::FloatGrid& data, const openvdb::FloatGrid* coefficients, Filter f, Gradient g,
                 Precision p)
    : mData(&data), mGrid(&data), mFilter(f), mGradient(g), mPrecision(p), mImpl(nullptr)
{
    if (!isValidPair(f, g))
        throw Error(std::string("gradient '") + gradientName(g) + "' is not defined for filter '" + filterName(f)
                    + "' (nearest-neighbour reconstruction has no derivative; use central)");
    if (needsCoefficients(f)) {
        if (!coefficients)
            throw Error(std::string("filter '") + filterName(f) + "' needs the B-spline coefficient grid of '"
                        + data.getName() + "' (see buildCoefficients)");
        mGrid = coefficients;
    }
    mImpl = new Impl(*mGrid);
    mImpl->configure(f, g);
    mImpl->setMap(mData->transform());
}

Sampler::Sampler(const Sampler& o)
    : mData(o.mData), mGrid(o.mGrid), mFilter(o.mFilter), mGradient(o.mGradient), mPrecision(o.mPrecision),
      mImpl(new Impl(*o.mGrid))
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
    if (mPrecision == Precision::Double) return float(mImpl->eval<double>(mImpl->valueConfig, p, false, false).v);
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
        s.hessian = openvdb::math::Mat3f(float(r.h[0]), float(r.h[3]), float(r.h[4]),
                                   float(r.h[3]), float(r.h[1]), float(r.h[5]),
                                   float(r.h[4]), float(r.h[5]), float(r.h[2]));
    };
    if (mPrecision == Precision::Double) fill(mImpl->eval<double>(mImpl->hessConfig, p, true, true));
    else fill(mImpl->eval<float>(mImpl->hessConfig, p, true, true));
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
