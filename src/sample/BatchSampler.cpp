// Batched reconstruction: points binned by the leaf their stencil starts in (a parallel counting
// sort), each leaf's stencil data gathered once into a dense block, evaluated leaf by leaf.
//
// Passes over the points (all parallel, the index position recomputed in each from the caller's
// point, through the map's own non-virtual applyInverseMap, so each pass reads 24 bytes per point
// and writes nothing it does not need):
//   1. check every point, the box of the leaves the stencils start in;
//   2. per chunk of points, a histogram over the leaves of that box;
//   3. per chunk, its points' caller indices and index positions written in leaf order (the
//      prefix sums of the histograms say where: a stable counting sort, no atomics);
//   4. per leaf: the cubic B-spline paths copy the leaf and the three voxels past it along each
//      axis (11^3 floats) into one dense block and evaluate the leaf's points on it; the other
//      filters, and leaves with few points, evaluate a Sampler point by point.
// The dense evaluation performs the Sampler's own operations in the Sampler's order (weights,
// x then y then z contraction on 4-float rows, the same horizontal sums), so every result is
// bit-for-bit Sampler::sample's (tests/sample/test_batch_sampler.cpp checks it).
#include <splinevdb/sample/BatchSampler.h>
#include <splinevdb/sample/Kernels.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/util/Heap.h>

#include "Simd4.h"

#include <openvdb/math/Maps.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <utility>
#include <vector>

namespace splinevdb {

namespace {

using openvdb::Coord;
using openvdb::Vec3d;
namespace vm = openvdb::math;

constexpr int kLeafLog = int(openvdb::FloatTree::LeafNodeType::LOG2DIM);
constexpr int kLeafDim = 1 << kLeafLog;
// The Sampler's own bound on index coordinates (beyond it the stencil origin overflows int).
constexpr double kLimit = double(std::numeric_limits<int>::max() - 16);
// The dense block of a leaf: the 4-tap stencils that start in it reach 3 voxels past it.
constexpr int kBlock = kLeafDim + 3, kBlockYZ = kBlock * kBlock, kBlockSize = kBlock * kBlockYZ;
// Leaves with fewer points are evaluated point by point (a block costs about as much as 8 Sampler
// calls).
constexpr std::size_t kDenseMin = 8;
// Points per chunk of the binning passes, and the largest histogram table (chunks x leaves).
constexpr std::size_t kChunkPoints = std::size_t(1) << 15, kMaxHistogram = std::size_t(1) << 22;

std::string pointText(std::size_t n, const Vec3d& p)
{
    std::ostringstream s;
    s.precision(9);
    s << "point " << n << " (" << p[0] << ", " << p[1] << ", " << p[2] << ")";
    return s.str();
}

struct LeafBox {
    Coord lo{std::numeric_limits<int>::max()}, hi{std::numeric_limits<int>::min()};
    void expand(const Coord& c)
    {
        lo.minComponent(c);
        hi.maxComponent(c);
    }
    void expand(const LeafBox& b)
    {
        lo.minComponent(b.lo);
        hi.maxComponent(b.hi);
    }
};

/// The extremes of index positions along each axis, and whether every position was finite and
/// within the index range (accumulated without branches, so the loop vectorises).
struct PointBox {
    double lo[3] = {kLimit, kLimit, kLimit}, hi[3] = {-kLimit, -kLimit, -kLimit};
    bool good = true;
    static bool inRange(const Vec3d& p)
    {
        return std::abs(p[0]) < kLimit && std::abs(p[1]) < kLimit && std::abs(p[2]) < kLimit;
    }
    void expand(const Vec3d& p)
    {
        good &= inRange(p);
        for (int a = 0; a < 3; ++a) {
            lo[a] = p[a] < lo[a] ? p[a] : lo[a];
            hi[a] = p[a] > hi[a] ? p[a] : hi[a];
        }
    }
    PointBox join(const PointBox& o) const
    {
        PointBox r;
        r.good = good && o.good;
        for (int a = 0; a < 3; ++a) {
            r.lo[a] = std::min(lo[a], o.lo[a]);
            r.hi[a] = std::max(hi[a], o.hi[a]);
        }
        return r;
    }
};

// World to index: Transform::worldToIndex is the map's applyInverseMap; called qualified on the
// concrete map it inlines, with the same arithmetic.
struct IndexPoints {
    Vec3d operator()(const Vec3d& p) const { return p; }
};
template <typename M> struct MapInverse {
    const M* map;
    Vec3d operator()(const Vec3d& w) const { return map->M::applyInverseMap(w); }
};
struct VirtualInverse {
    const vm::MapBase* map;
    Vec3d operator()(const Vec3d& w) const { return map->applyInverseMap(w); }
};

template <typename F> void withIndexMap(const vm::Transform& xf, bool world, F&& f)
{
    if (!world) return f(IndexPoints{});
    const vm::MapBase::ConstPtr map = xf.baseMap();
    if (auto* m = dynamic_cast<const vm::ScaleTranslateMap*>(map.get()))
        return f(MapInverse<vm::ScaleTranslateMap>{m});
    if (auto* m = dynamic_cast<const vm::ScaleMap*>(map.get()))
        return f(MapInverse<vm::ScaleMap>{m});
    if (auto* m = dynamic_cast<const vm::AffineMap*>(map.get()))
        return f(MapInverse<vm::AffineMap>{m});
    if (auto* m = dynamic_cast<const vm::TranslationMap*>(map.get()))
        return f(MapInverse<vm::TranslationMap>{m});
    f(VirtualInverse{map.get()});
}

/// floor(x) without a libm call, as the Sampler computes it (|x| < INT_MAX checked before).
inline int floorOf(double x)
{
    const int i = int(x);
    return i - (x < double(i) ? 1 : 0);
}

/// The points sorted by the leaf their stencil starts in, with the leaves' runs.
struct Binned {
    std::unique_ptr<LargeBuffer> orderBuf, sortedBuf;
    std::uint32_t* order32 = nullptr; ///< caller index of each sorted point (counting sort)
    std::size_t* order64 = nullptr;   ///< the same (comparison sort, which has no runs)
    Vec3d* sorted = nullptr;          ///< index positions in sorted order
    /// counting sort: the points of leaf b are [start[b], start[b+1])
    std::vector<std::size_t> start;
    Coord lo, ext; ///< the box of leaves the bins cover
    std::size_t order(std::size_t q) const { return order32 ? order32[q] : order64[q]; }
};

/// Where an evaluation writes its results, and what it evaluates.
struct Output {
    float* values;
    float* gradients;
    float* hessians;
    bool world;
    bool linear;      ///< the gradient's world matrix is constant (gradientMatrix)
    openvdb::Mat3d m; ///< that matrix
};

/// Copies the block of the stencil grid at [o, o + kBlock) into block[(x*kBlock + y)*kBlock + z]
/// (z fastest, as in a leaf): leaf buffers where there are leaves, the tile (or background)
/// value elsewhere, as the Sampler's block cache reads them.
void gatherBlock(openvdb::FloatGrid::ConstAccessor& acc, const Coord& o, float* block)
{
    using LeafT = openvdb::FloatTree::LeafNodeType;
    for (int slot = 0; slot < 8; ++slot) {
        const int sx = slot >> 2, sy = (slot >> 1) & 1, sz = slot & 1;
        const Coord c = o.offsetBy(sx * kLeafDim, sy * kLeafDim, sz * kLeafDim);
        const int x0 = sx * kLeafDim, x1 = sx ? kBlock : kLeafDim, y0 = sy * kLeafDim,
                  y1 = sy ? kBlock : kLeafDim;
        const int z0 = sz * kLeafDim, nz = (sz ? kBlock : kLeafDim) - z0;
        if (const LeafT* leaf = acc.probeConstLeaf(c)) {
            const float* data = leaf->buffer().data();
            for (int x = x0; x < x1; ++x)
                for (int y = y0; y < y1; ++y)
                    std::memcpy(block + (x * kBlock + y) * kBlock + z0,
                                data + (((x - x0) << (2 * kLeafLog)) | ((y - y0) << kLeafLog)),
                                sizeof(float) * nz);
        } else {
            const float v = acc.getValue(c);
            for (int x = x0; x < x1; ++x)
                for (int y = y0; y < y1; ++y)
                    std::fill_n(block + (x * kBlock + y) * kBlock + z0, nz, v);
        }
    }
}

using detail::hsum;
using detail::load4;
using detail::v4sf;

// Points whose weights are computed together, and the stride between the taps of one weight table.
constexpr int kGroup = 16, kTapStride = 3 * kGroup;

/// Value and gradient of the cubic B-spline on the 4x4x4 stencil whose row (i, j) starts at
/// base + i*kBlockYZ + j*kBlock, with the value weights wa[tap*kTapStride + axis] and the
/// derivative weights wd alike: Sampler.cpp's evaluate4fBSpline, operation for operation.
template <bool grad>
inline void bspline4(const float* base, const float* wa, const float* wd, float& value, float g[3])
{
    auto A = [wa](int ax, int j) { return wa[j * kTapStride + ax]; };
    auto D = [wd](int ax, int j) { return wd[j * kTapStride + ax]; };
    v4sf xa[4], xd[4];
    for (int j = 0; j < 4; ++j) {
        const float* r = base + j * kBlock;
        const v4sf s0 = load4(r), s1 = load4(r + kBlockYZ), s2 = load4(r + 2 * kBlockYZ),
                   s3 = load4(r + 3 * kBlockYZ);
        xa[j] = A(0, 0) * s0 + A(0, 1) * s1 + A(0, 2) * s2 + A(0, 3) * s3;
        if (grad) xd[j] = D(0, 0) * s0 + D(0, 1) * s1 + D(0, 2) * s2 + D(0, 3) * s3;
    }
    const v4sf aa = A(1, 0) * xa[0] + A(1, 1) * xa[1] + A(1, 2) * xa[2] + A(1, 3) * xa[3];
    const v4sf za = {A(2, 0), A(2, 1), A(2, 2), A(2, 3)};
    value = hsum(za * aa);
    if (!grad) return;
    const v4sf dp = A(1, 0) * xd[0] + A(1, 1) * xd[1] + A(1, 2) * xd[2] + A(1, 3) * xd[3];
    const v4sf pd = D(1, 0) * xa[0] + D(1, 1) * xa[1] + D(1, 2) * xa[2] + D(1, 3) * xa[3];
    const v4sf zd = {D(2, 0), D(2, 1), D(2, 2), D(2, 3)};
    g[0] = hsum(za * dp);
    g[1] = hsum(za * pd);
    g[2] = hsum(zd * aa);
}

/// The cubic B-spline weights of kTapStride coordinates t, tap by tap (a loop the compiler
/// vectorises).
template <bool grad> inline void weightTables(const float* t, float* wa, float* wd)
{
    for (int e = 0; e < kTapStride; ++e) {
        float w[4], d[4];
        kernels::bsplineWeights(t[e], w);
        for (int j = 0; j < 4; ++j) wa[j * kTapStride + e] = w[j];
        if (grad) {
            kernels::bsplineDerivWeights(t[e], d);
            for (int j = 0; j < 4; ++j) wd[j * kTapStride + e] = d[j];
        }
    }
}

/// Writes a value and an index-space gradient of caller point i (mapped to world as sampleWorld
/// does).
inline void store(const Output& out, std::size_t i, float v, const float* g, const Sampler* s)
{
    out.values[i] = v;
    if (!out.gradients) return;
    float* o = out.gradients + 3 * i;
    if (!out.world) {
        o[0] = g[0];
        o[1] = g[1];
        o[2] = g[2];
        return;
    }
    const Vec3d gi{double(g[0]), double(g[1]), double(g[2])};
    if (out.linear) { // Sampler::gradientToWorld's linear branch
        const openvdb::Mat3d& m = out.m;
        o[0] = float(m(0, 0) * gi[0] + m(0, 1) * gi[1] + m(0, 2) * gi[2]);
        o[1] = float(m(1, 0) * gi[0] + m(1, 1) * gi[1] + m(1, 2) * gi[2]);
        o[2] = float(m(2, 0) * gi[0] + m(2, 1) * gi[1] + m(2, 2) * gi[2]);
    } else {
        const Vec3d w = s->gradientToWorld(gi);
        o[0] = float(w[0]);
        o[1] = float(w[1]);
        o[2] = float(w[2]);
    }
}

/// Evaluates sorted points [q0, q1), whose stencils all start in the leaf at @a leafOrigin, on its
/// dense block.
template <bool grad>
void evaluateDense(const Binned& bins, std::size_t q0, std::size_t q1, const Coord& leafOrigin,
                   const float* block, const Output& out, const Sampler& s)
{
    alignas(16) float t[kTapStride], wa[4 * kTapStride], wd[4 * kTapStride];
    int off[kGroup];
    for (std::size_t g0 = q0; g0 < q1; g0 += kGroup) {
        const int m = int(std::min<std::size_t>(kGroup, q1 - g0));
        // A group's fractional positions (the Sampler's floor and t), its weights, then its sums.
        const double* p = bins.sorted[g0].asPointer();
        for (int e = 0; e < 3 * m; ++e) {
            const int fi = floorOf(p[e]);
            t[e] = float(p[e] - double(fi));
        }
        for (int e = 3 * m; e < kTapStride; ++e) t[e] = 0.0f;
        weightTables<grad>(t, wa, wd);
        for (int k = 0; k < m; ++k) {
            int o[3];
            for (int ax = 0; ax < 3; ++ax) o[ax] = floorOf(p[3 * k + ax]) - 1 - leafOrigin[ax];
            off[k] = (o[0] * kBlock + o[1]) * kBlock + o[2];
            // The results go to the caller's order, all over the output: start fetching their lines
            // now.
            const std::size_t i = bins.order(g0 + k);
            __builtin_prefetch(out.values + i, 1);
            if (out.gradients) __builtin_prefetch(out.gradients + 3 * i, 1);
        }
        for (int k = 0; k < m; ++k) {
            float v, g[3] = {0.0f, 0.0f, 0.0f};
            bspline4<grad>(block + off[k], wa + 3 * k, wd + 3 * k, v, g);
            store(out, bins.order(g0 + k), v, g, &s);
        }
    }
}

/// Evaluates sorted points [q0, q1) point by point with the Sampler @a s (any filter, Hessians).
void evaluatePoints(const Binned& bins, std::size_t q0, std::size_t q1, const Output& out,
                    Sampler& s)
{
    for (std::size_t q = q0; q != q1; ++q) {
        const std::size_t i = bins.order(q);
        const Vec3d& p = bins.sorted[q];
        if (out.hessians) {
            SampleHessian h = s.sampleHessian(p);
            if (out.world) { // as Sampler::sampleHessianWorld
                h.gradient = openvdb::Vec3f(s.gradientToWorld(Vec3d(h.gradient)));
                h.hessian = vm::Mat3f(s.hessianToWorld(openvdb::Mat3d(h.hessian)));
            }
            out.values[i] = h.value;
            if (out.gradients)
                for (int c = 0; c < 3; ++c) out.gradients[3 * i + c] = h.gradient[c];
            for (int r = 0; r < 3; ++r)
                for (int c = 0; c < 3; ++c) out.hessians[9 * i + 3 * r + c] = h.hessian(r, c);
        } else if (out.gradients) {
            Sample v = s.sample(p);
            // as sampleWorld
            if (out.world) v.gradient = openvdb::Vec3f(s.gradientToWorld(Vec3d(v.gradient)));
            out.values[i] = v.value;
            for (int c = 0; c < 3; ++c) out.gradients[3 * i + c] = v.gradient[c];
        } else {
            out.values[i] = s.value(p);
        }
    }
}

/// Passes 2 and 3: the stable counting sort of the points by leaf, in chunks, without atomics.
template <typename ToIndex, typename LeafOf>
void countingSort(const Vec3d* points, std::size_t n, const ToIndex& toIndex, const LeafOf& leafOf,
                  Binned& b)
{
    const std::size_t ey = std::size_t(b.ext[1]), ez = std::size_t(b.ext[2]);
    const std::size_t nb = std::size_t(b.ext[0]) * ey * ez;
    const std::size_t chunks = std::max<std::size_t>(
        1, std::min((n + kChunkPoints - 1) / kChunkPoints, kMaxHistogram / nb));
    const std::size_t per = (n + chunks - 1) / chunks;
    auto binOf = [&](const Vec3d& p) {
        const Coord c = leafOf(p) - b.lo;
        return (std::size_t(c[0]) * ey + std::size_t(c[1])) * ez + std::size_t(c[2]);
    };
    std::unique_ptr<std::uint32_t[]> hist(new std::uint32_t[chunks * nb]);
    auto eachChunk = [&](auto&& body) {
        tbb::parallel_for(
            tbb::blocked_range<std::size_t>(0, chunks, 1),
            [&](const tbb::blocked_range<std::size_t>& r) {
                for (std::size_t c = r.begin(); c != r.end(); ++c)
                    body(c, c * per, std::min(n, (c + 1) * per));
            },
            tbb::simple_partitioner());
    };
    eachChunk([&](std::size_t c, std::size_t i0, std::size_t i1) {
        std::uint32_t* h = hist.get() + c * nb;
        std::fill_n(h, nb, 0u);
        for (std::size_t i = i0; i < i1; ++i) ++h[binOf(toIndex(points[i]))];
    });
    // Leaf b's points: chunk 0's, then chunk 1's, ...; each histogram entry becomes its chunk's
    // next slot.
    b.start.assign(nb + 1, 0);
    std::size_t q = 0;
    for (std::size_t bin = 0; bin < nb; ++bin) {
        b.start[bin] = q;
        for (std::size_t c = 0; c < chunks; ++c) {
            const std::uint32_t count = hist[c * nb + bin];
            hist[c * nb + bin] = std::uint32_t(q - b.start[bin]);
            q += count;
        }
    }
    b.start[nb] = q;
    eachChunk([&](std::size_t c, std::size_t i0, std::size_t i1) {
        std::uint32_t* h = hist.get() + c * nb;
        for (std::size_t i = i0; i < i1; ++i) {
            const Vec3d p = toIndex(points[i]);
            const std::size_t bin = binOf(p);
            const std::size_t at = b.start[bin] + h[bin]++;
            b.order32[at] = std::uint32_t(i);
            b.sorted[at] = p;
        }
    });
}

/// The points spread over far more leaves than there are of them: a comparison sort by leaf.
template <typename ToIndex, typename LeafOf>
void comparisonSort(const Vec3d* points, std::size_t n, const ToIndex& toIndex,
                    const LeafOf& leafOf, Binned& b)
{
    std::vector<Coord> leaf(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                              b.order64[i] = i;
                              leaf[i] = leafOf(toIndex(points[i]));
                          }
                      });
    tbb::parallel_sort(b.order64, b.order64 + n, [&](std::size_t x, std::size_t y) {
        return leaf[x] < leaf[y] || (leaf[x] == leaf[y] && x < y);
    });
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t q = r.begin(); q != r.end(); ++q)
                              b.sorted[q] = toIndex(points[b.order64[q]]);
                      });
}

/// Pass 4 of the counting sort: leaf by leaf, dense blocks where they pay.
void evaluateLeaves(const Sampler& proto, const Binned& b, const Output& out, bool dense, bool grad)
{
    const std::size_t ey = std::size_t(b.ext[1]), ez = std::size_t(b.ext[2]);
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, b.start.size() - 1),
        [&](const tbb::blocked_range<std::size_t>& r) {
            std::optional<Sampler> s;
            std::optional<openvdb::FloatGrid::ConstAccessor> acc;
            alignas(16) float block[kBlockSize + 4];
            for (std::size_t bin = r.begin(); bin != r.end(); ++bin) {
                const std::size_t q0 = b.start[bin], q1 = b.start[bin + 1];
                if (q0 == q1) continue;
                if (!s) s.emplace(proto);
                if (!dense || q1 - q0 < kDenseMin) {
                    evaluatePoints(b, q0, q1, out, *s);
                    continue;
                }
                const Coord leaf =
                    b.lo + Coord(int(bin / (ey * ez)), int(bin / ez % ey), int(bin % ez));
                const Coord origin(leaf[0] * kLeafDim, leaf[1] * kLeafDim, leaf[2] * kLeafDim);
                if (!acc) acc.emplace(proto.stencilGrid().getConstAccessor());
                gatherBlock(*acc, origin, block);
                if (grad)
                    evaluateDense<true>(b, q0, q1, origin, block, out, *s);
                else
                    evaluateDense<false>(b, q0, q1, origin, block, out, *s);
            }
        });
}

} // namespace

void BatchSampler::evaluate(const Vec3d* points, std::size_t n, bool world, float* values,
                            float* gradients, float* hessians, BatchPhases* phases) const
{
    if (n == 0) return;
    auto t0 = std::chrono::steady_clock::now();
    auto lap = [&](double BatchPhases::*phase) {
        const auto t = std::chrono::steady_clock::now();
        if (phases) phases->*phase = std::chrono::duration<double>(t - t0).count();
        t0 = t;
    };
    const Sampler& proto = *mProto;
    // The stencil the evaluation reads starts at floor(x) + first along each axis.
    const Gradient g = hessians    ? Gradient::Analytic
                       : gradients ? proto.gradient()
                                   : Gradient::None;
    const int first = stencilSupport(proto.filter(), g).first;
    // The dense blocks carry the Sampler's fast path: cubic B-splines in float, no or the analytic
    // gradient.
    const bool dense = !hessians && isCubicBSpline(proto.filter())
                       && proto.precision() == Precision::Float
                       && (g == Gradient::None || g == Gradient::Analytic);
    Output out{values, gradients, hessians, world, false, openvdb::Mat3d::identity()};
    out.linear = proto.gradientMatrix(out.m);
    auto leafOf = [first](const Vec3d& p) {
        return Coord((floorOf(p[0]) + first) >> kLeafLog, (floorOf(p[1]) + first) >> kLeafLog,
                     (floorOf(p[2]) + first) >> kLeafLog);
    };

    withIndexMap(proto.dataGrid().transform(), world, [&](const auto& toIndex) {
        // Pass 1: the box of the leaves the stencils start in, from the extremes of the index
        // positions (leafOf is monotonic along each axis), branch-free; a rescan finds the first
        // bad point in the caller's order only when there is one.
        const PointBox box = tbb::parallel_reduce(
            tbb::blocked_range<std::size_t>(0, n, 4096), PointBox(),
            [&](const tbb::blocked_range<std::size_t>& r, PointBox acc) {
                for (std::size_t i = r.begin(); i != r.end(); ++i) acc.expand(toIndex(points[i]));
                return acc;
            },
            [](PointBox x, const PointBox& y) { return x.join(y); });
        if (!box.good) {
            std::size_t i = 0;
            while (i < n && PointBox::inRange(toIndex(points[i]))) ++i;
            throw Error(pointText(i, points[i]) + ": " + (world ? "index position " : "")
                        + "not finite or outside the VDB index range");
        }
        LeafBox leaves;
        leaves.expand(leafOf(Vec3d(box.lo[0], box.lo[1], box.lo[2])));
        leaves.expand(leafOf(Vec3d(box.hi[0], box.hi[1], box.hi[2])));

        lap(&BatchPhases::check);
        Binned b;
        b.lo = leaves.lo;
        b.ext = leaves.hi - b.lo + Coord(1);
        b.sortedBuf = std::make_unique<LargeBuffer>(n * sizeof(Vec3d));
        b.sorted = b.sortedBuf->as<Vec3d>();
        const double nb = double(b.ext[0]) * double(b.ext[1]) * double(b.ext[2]);
        if (nb <= double(std::max<std::size_t>(n, std::size_t(1) << 16))
            && nb <= double(kMaxHistogram) && n <= std::numeric_limits<std::uint32_t>::max()) {
            b.orderBuf = std::make_unique<LargeBuffer>(n * sizeof(std::uint32_t));
            b.order32 = b.orderBuf->as<std::uint32_t>();
            countingSort(points, n, toIndex, leafOf, b);
            lap(&BatchPhases::bin);
            evaluateLeaves(proto, b, out, dense, gradients != nullptr && g == Gradient::Analytic);
            lap(&BatchPhases::evaluate);
            return;
        }
        b.orderBuf = std::make_unique<LargeBuffer>(n * sizeof(std::size_t));
        b.order64 = b.orderBuf->as<std::size_t>();
        comparisonSort(points, n, toIndex, leafOf, b);
        lap(&BatchPhases::bin);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 2048),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                              Sampler s(proto);
                              evaluatePoints(b, r.begin(), r.end(), out, s);
                          });
        lap(&BatchPhases::evaluate);
    });
}

} // namespace splinevdb
