#include <splinevdb/march/RayMarcher.h>
#include <splinevdb/sample/Kernels.h>
#include <splinevdb/util/Error.h>

#include <openvdb/tools/RayIntersector.h>

#include "Gather.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <cstring>

namespace splinevdb {

// ------------------------------------------------------------------ names

const char* renderModeName(RenderMode m)
{
    switch (m) {
    case RenderMode::Iso: return "iso";
    case RenderMode::Dvr: return "dvr";
    case RenderMode::Mip: return "mip";
    }
    return "?";
}

RenderMode parseRenderMode(const std::string& name)
{
    if (name == "iso") return RenderMode::Iso;
    if (name == "dvr") return RenderMode::Dvr;
    if (name == "mip") return RenderMode::Mip;
    throw Error("unknown render mode '" + name + "': expected iso, dvr or mip");
}

void RayStats::add(const RayStats& o)
{
    rays += o.rays;
    samples += o.samples;
    refineSamples += o.refineSamples;
    visible += o.visible;
    spans += o.spans;
    quiet += o.quiet;
    lengthInBounds += o.lengthInBounds;
    lengthMarched += o.lengthMarched;
}

// ------------------------------------------------------------------ range queries on the tree

namespace {

using openvdb::Coord;
using openvdb::CoordBBox;
using FloatTree = openvdb::FloatTree;
using RootT = FloatTree::RootNodeType;
using Int2T = RootT::ChildNodeType;
using Int1T = Int2T::ChildNodeType;
using LeafT = Int1T::ChildNodeType;

struct MinMax {
    float lo = std::numeric_limits<float>::infinity();
    float hi = -std::numeric_limits<float>::infinity();
    void add(float v)
    {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
    }
};

void rangeNode(const LeafT& leaf, const CoordBBox& box, MinMax& r)
{
    CoordBBox b = leaf.getNodeBoundingBox();
    const bool whole = box.isInside(b);
    b.intersect(box);
    if (b.empty()) return;
    const float* data = leaf.buffer().data();
    if (whole) { // the common case of a region's own leaves: one vectorised pass
        detail::foldRange(data, LeafT::SIZE, r.lo, r.hi);
        return;
    }
    for (int x = b.min().x(); x <= b.max().x(); ++x)
        for (int y = b.min().y(); y <= b.max().y(); ++y) {
            const openvdb::Index base = LeafT::coordToOffset(Coord(x, y, b.min().z()));
            const int nz = b.max().z() - b.min().z() + 1;
            for (int k = 0; k < nz; ++k) r.add(data[base + k]);
        }
}

template <typename NodeT> void rangeNode(const NodeT& node, const CoordBBox& box, MinMax& r)
{
    using ChildT = typename NodeT::ChildNodeType;
    CoordBBox b = node.getNodeBoundingBox();
    b.intersect(box);
    if (b.empty()) return;
    constexpr int D = int(ChildT::DIM);
    const Coord lo(b.min().x() & ~(D - 1), b.min().y() & ~(D - 1), b.min().z() & ~(D - 1));
    for (int x = lo.x(); x <= b.max().x(); x += D)
        for (int y = lo.y(); y <= b.max().y(); y += D)
            for (int z = lo.z(); z <= b.max().z(); z += D) {
                const Coord c(x, y, z);
                const openvdb::Index n = NodeT::coordToOffset(c);
                if (node.isChildMaskOn(n)) rangeNode(*node.template probeConstNode<ChildT>(c), box, r);
                else r.add(node.getValue(c));
            }
}

/// rangeTree() of a small box through a cached accessor: one probe per leaf-sized piece (the
/// root-down walk of rangeTree costs more than the values for the boxes of blocks).
MinMax rangeBox(openvdb::FloatGrid::ConstAccessor& acc, const CoordBBox& box)
{
    MinMax r;
    detail::rangeOfBox(acc, box, r.lo, r.hi);
    return r;
}

MinMax rangeTree(const FloatTree& tree, const CoordBBox& box)
{
    MinMax r;
    if (box.empty()) return r;
    const RootT& root = tree.root();
    constexpr int D = int(Int2T::DIM);
    const Coord lo(box.min().x() & ~(D - 1), box.min().y() & ~(D - 1), box.min().z() & ~(D - 1));
    for (openvdb::Int64 x = lo.x(); x <= box.max().x(); x += D)
        for (openvdb::Int64 y = lo.y(); y <= box.max().y(); y += D)
            for (openvdb::Int64 z = lo.z(); z <= box.max().z(); z += D) {
                const Coord c{int(x), int(y), int(z)};
                if (const Int2T* n = root.template probeConstNode<Int2T>(c)) rangeNode(*n, box, r);
                else r.add(root.getValue(c));
            }
    return r;
}

/// Value stencil of a filter, widened by one voxel for Nearest (its reconstruction is
/// discontinuous across block faces; the widening makes adjacent blocks' bounds overlap).
std::pair<int, int> valueSupport(Filter f)
{
    auto s = stencilSupport(f, Gradient::None);
    if (f == Filter::Nearest) { s.first -= 1; s.second += 1; }
    return s;
}

/// Raw stored range and the widened reconstruction bound of one floor box.
struct Bound {
    MinMax stored;
    float lo, hi;
};

/// std::nextafter(x, -inf) for a float, without the library call (the bounds of every block and position go through it).
inline float nextDown(float x)
{
    if (!(x == x) || x == -std::numeric_limits<float>::infinity()) return x;
    if (x == 0.0f) return -std::numeric_limits<float>::denorm_min();
    std::uint32_t u;
    std::memcpy(&u, &x, sizeof(u));
    u = x > 0.0f ? u - 1 : u + 1;
    std::memcpy(&x, &u, sizeof(x));
    return x;
}
/// std::nextafter(x, +inf) for a float.
inline float nextUp(float x) { return -nextDown(-x); }

inline Bound widened(const MinMax& stored, double widen)
{
    Bound b;
    b.stored = stored;
    double lo = b.stored.lo, hi = b.stored.hi;
    if (widen > 1.0) {
        const double m = 0.5 * (lo + hi), h = 0.5 * (hi - lo) * widen;
        lo = m - h;
        hi = m + h;
    }
    // Float rounding of the weighted sums: below 64 * FLT_EPSILON/2 * sum|w| * max|c|.
    const double e = 1e-5 * widen * std::max(std::abs(lo), std::abs(hi));
    b.lo = float(lo - e);
    b.hi = float(hi + e);
    if (double(b.lo) > lo - e) b.lo = nextDown(b.lo);
    if (double(b.hi) < hi + e) b.hi = nextUp(b.hi);
    return b;
}

Bound boundOf(const FloatTree& tree, Filter f, double widen, const CoordBBox& floorBox)
{
    const auto s = valueSupport(f);
    CoordBBox box(floorBox.min().offsetBy(s.first), floorBox.max().offsetBy(s.second));
    return widened(rangeTree(tree, box), widen);
}

/// Inclusive box of floor positions whose samples can read a value that is not the background.
CoordBBox floorBounds(const openvdb::FloatGrid& g, Filter f)
{
    const FloatTree& tree = g.tree();
    const float bg = tree.background();
    CoordBBox nodes;
    for (auto l = tree.cbeginLeaf(); l; ++l) nodes.expand(l->getNodeBoundingBox());
    auto it = tree.cbeginValueAll();
    it.setMaxDepth(FloatTree::ValueAllCIter::LEAF_DEPTH - 1);
    for (; it; ++it) {
        if (*it == bg) continue;
        CoordBBox bb;
        it.getBoundingBox(bb);
        nodes.expand(bb);
    }
    if (nodes.empty()) return CoordBBox();
    const auto s = valueSupport(f);
    return CoordBBox(nodes.min().offsetBy(-s.second), nodes.max().offsetBy(-s.first));
}

/// Sub-cell bits (SkipMask::SubCells) of each 4^3 quadrant of a block, quadrant (qx << 2) | (qy << 1) | qz.
constexpr std::uint64_t quadrantMask(int q)
{
    std::uint64_t m = 0;
    for (int d = 0; d < 8; ++d) {
        const int sx = 2 * ((q >> 2) & 1) + ((d >> 2) & 1), sy = 2 * ((q >> 1) & 1) + ((d >> 1) & 1), sz = 2 * (q & 1) + (d & 1);
        m |= std::uint64_t(1) << ((sx << 4) | (sy << 2) | sz);
    }
    return m;
}
constexpr std::uint64_t kQuadrant[8] = {quadrantMask(0), quadrantMask(1), quadrantMask(2), quadrantMask(3),
                                        quadrantMask(4), quadrantMask(5), quadrantMask(6), quadrantMask(7)};

/// Bit of SkipMask::SubCells for floor position @a ip (of its 8^3 block).
inline int subCellBit(const openvdb::Coord& ip)
{
    return (((ip.x() & 7) >> 1) << 4) | (((ip.y() & 7) >> 1) << 2) | ((ip.z() & 7) >> 1);
}

/// floor of a position known to lie well inside int range, without a libm call.
inline openvdb::Coord floorCoord(const openvdb::Vec3d& p)
{
    auto f = [](double x) { const int i = int(x); return i - (x < double(i) ? 1 : 0); };
    return openvdb::Coord(f(p[0]), f(p[1]), f(p[2]));
}

double seconds(std::chrono::steady_clock::time_point t0)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

} // namespace

ValueRange storedRange(const openvdb::FloatGrid& grid, const openvdb::CoordBBox& box)
{
    // Boxes of a few blocks per axis through an accessor, larger ones down the tree.
    const openvdb::Coord d = box.dim();
    MinMax m;
    if (!box.empty() && std::max({d.x(), d.y(), d.z()}) <= 32) {
        openvdb::FloatGrid::ConstAccessor acc = grid.getConstAccessor();
        m = rangeBox(acc, box);
    } else {
        m = rangeTree(grid.tree(), box);
    }
    ValueRange r;
    r.lo = m.lo;
    r.hi = m.hi;
    return r;
}

double boundsWidening(Filter f)
{
    if (isConvex(f)) return 1.0;
    const double B = f == Filter::CatmullRom ? 0.0 : 1.0 / 3.0;
    const double C = f == Filter::CatmullRom ? 0.5 : 1.0 / 3.0;
    double L = 1.0;
    for (int i = 0; i <= 4096; ++i) {
        double w[4];
        kernels::bcWeights<double>(i / 4096.0, B, C, w, nullptr, nullptr);
        L = std::max(L, std::abs(w[0]) + std::abs(w[1]) + std::abs(w[2]) + std::abs(w[3]));
    }
    L *= 1.0 + 1e-6; // the sum is smooth in t: the sampled maximum is within 1e-7 of the true one
    return L * L * L;
}

ValueRange reconstructionBound(const openvdb::FloatGrid& stencilGrid, Filter f, const openvdb::CoordBBox& floorBox)
{
    const Bound b = boundOf(stencilGrid.tree(), f, boundsWidening(f), floorBox);
    ValueRange r;
    r.lo = b.lo;
    r.hi = b.hi;
    return r;
}

// ------------------------------------------------------------------ skip mask

namespace {
/// Values of a block's floor box dilated by the value stencil, gathered once for its bounds:
/// v[(x * ny + y) * nz + z] over the box [o, o + (nx, ny, nz)).
struct BlockValues {
    static constexpr int kMax = 8 + 8; // the widest value stencil adds well under 8 positions
    float v[kMax * kMax * kMax];
    int nx = 0, ny = 0, nz = 0;
    openvdb::Coord o;
};

/// Value range of the stencil of each floor position of a block (the values a sample whose floor
/// is that position reads): separable window ranges of a block's gathered values over z, then y,
/// then x, eight z positions at a time in two 4-wide vectors. The selects are MinMax::add's
/// std::min(lo, v) / std::max(hi, v), so NaNs are skipped alike.
struct PositionRanges {
    typedef float v4 __attribute__((vector_size(16)));
    struct Row {
        v4 l[2], h[2]; // lanes z = 0..3 and 4..7
    };
    Row r[8][8]; // [x][y]
    float lo(const Coord& c) const { return r[c.x()][c.y()].l[c.z() >> 2][c.z() & 3]; }
    float hi(const Coord& c) const { return r[c.x()][c.y()].h[c.z() >> 2][c.z() & 3]; }
    /// Position @a d (0..7) of sub-cell @a bit (SkipMask::SubCells), in block coordinates.
    static Coord position(int bit, int d)
    {
        return Coord(2 * (bit >> 4) + (d >> 2), 2 * ((bit >> 2) & 3) + ((d >> 1) & 1), 2 * (bit & 3) + (d & 1));
    }
    /// Range over the 2^3 floor positions of sub-cell @a bit: the union of their stencils, which is
    /// the stencil of the sub-cell.
    MinMax subCell(int bit) const
    {
        MinMax m;
        for (int d = 0; d < 8; ++d) {
            m.add(lo(position(bit, d)));
            m.add(hi(position(bit, d)));
        }
        return m;
    }
};

void positionRanges(const BlockValues& b, PositionRanges& out)
{
    using v4 = PositionRanges::v4;
    using Row = PositionRanges::Row;
    constexpr int K = BlockValues::kMax;
    constexpr float inf = std::numeric_limits<float>::infinity();
    const int n = b.nz;
    const int W = n - 8 + 1; // one floor position plus the stencil's reach
    auto load = [](const float* p) { v4 v; std::memcpy(&v, p, sizeof(v)); return v; };
    auto lo4 = [](v4 l, v4 v) { return v < l ? v : l; };
    auto hi4 = [](v4 h, v4 v) { return h < v ? v : h; };
    const v4 pinf = {inf, inf, inf, inf}, ninf = -pinf;
    Row zr[K][K], yr[K][8];
    for (int x = 0; x < n; ++x)
        for (int y = 0; y < n; ++y) {
            const float* row = &b.v[(std::size_t(x) * n + y) * n];
            Row r{{pinf, pinf}, {ninf, ninf}};
            for (int w = 0; w < W; ++w)
                for (int q = 0; q < 2; ++q) {
                    const v4 v = load(row + w + 4 * q);
                    r.l[q] = lo4(r.l[q], v);
                    r.h[q] = hi4(r.h[q], v);
                }
            zr[x][y] = r;
        }
    for (int x = 0; x < n; ++x)
        for (int y0 = 0; y0 < 8; ++y0) {
            Row r{{pinf, pinf}, {ninf, ninf}};
            for (int w = 0; w < W; ++w)
                for (int q = 0; q < 2; ++q) {
                    r.l[q] = lo4(r.l[q], zr[x][y0 + w].l[q]);
                    r.h[q] = hi4(r.h[q], zr[x][y0 + w].h[q]);
                }
            yr[x][y0] = r;
        }
    for (int x0 = 0; x0 < 8; ++x0)
        for (int y0 = 0; y0 < 8; ++y0) {
            Row r{{pinf, pinf}, {ninf, ninf}};
            for (int w = 0; w < W; ++w)
                for (int q = 0; q < 2; ++q) {
                    r.l[q] = lo4(r.l[q], yr[x0 + w][y0].l[q]);
                    r.h[q] = hi4(r.h[q], yr[x0 + w][y0].h[q]);
                }
            out.r[x0][y0] = r;
        }
}

/// Sub-cell bounds of a marked block (see SkipMask::SubCells) from its positions' ranges.
/// With @a tight (the cubic B-splines), a sub-cell's bound is the union of its positions' cubic
/// bounds (cubicBounds), which hold on their closed cells and so on the sub-cell's closed box;
/// they are finite, or unbounded for a block with a value that is not finite, so need no NaN test.
SkipMask::SubCells subCellsOf(const PositionRanges& pr, const PositionRanges* tight, double widen,
                              const SkipMask::Predicate& interesting, float reference)
{
    SkipMask::SubCells out;
    out.interesting = 0;
    for (int bit = 0; bit < 64; ++bit) {
        Bound bd;
        if (tight) {
            MinMax m;
            for (int d = 0; d < 8; ++d) {
                const Coord c = PositionRanges::position(bit, d);
                m.add(tight->lo(c));
                m.add(tight->hi(c));
            }
            bd.lo = m.lo;
            bd.hi = m.hi;
        } else {
            bd = widened(pr.subCell(bit), widen);
        }
        if (interesting(bd.lo, bd.hi)) out.interesting |= std::uint64_t(1) << bit;
        else if (bd.hi < reference) out.below |= std::uint64_t(1) << bit;
    }
    return out;
}

/// The cubic B-splines' bounds of all 512 positions of a block, from the Bernstein (Bezier) form of
/// each position's spline piece. On its cell [0, 1] a 1D cubic B-spline piece with coefficients
/// c0..c3 is the cubic Bezier curve with control points (c0 + 4 c1 + c2)/6, (2 c1 + c2)/3,
/// (c1 + 2 c2)/3 and (c1 + 4 c2 + c3)/6, so it lies within their least and greatest. Per axis on
/// intervals: the z hulls of a position's 16 z lines bound each line's piece for every z of the
/// cell; the y pieces of those bounds, whose weights are non-negative, are bounded by their own y
/// hulls, and likewise in x. The bound holds on the closed cell and is exact at its corners (where
/// the spline is a corner control point) and for data linear along each axis. It is never looser
/// than the stencil's range (each control point is a convex combination of the stencil).
/// Eight z positions at a time in float: the rounding margin is 1.1e-5 of the stencil's largest
/// magnitude (widened()'s 1e-5 for the sampler's sums, plus the roundings of the three passes,
/// each under 1e-7 of it). A block with a value that is not finite gets unbounded positions.
void cubicBounds(const BlockValues& b, const PositionRanges& pr, PositionRanges& tight)
{
    using v4 = PositionRanges::v4;
    using Row = PositionRanges::Row;
    constexpr int K = BlockValues::kMax;
    constexpr float inf = std::numeric_limits<float>::infinity();
    const int n = b.nz; // 8 + 3
    auto load = [](const float* p) { v4 v; std::memcpy(&v, p, sizeof(v)); return v; };
    auto vmin = [](v4 x, v4 y) { return x < y ? x : y; };
    auto vmax = [](v4 x, v4 y) { return x < y ? y : x; };
    auto vabs = [](v4 x) { return x < -x ? -x : x; };
    // Every value finite (a sum stays finite; an overflowing one only leaves the block unbounded).
    {
        v4 s = {0.0f, 0.0f, 0.0f, 0.0f};
        const std::size_t N = std::size_t(n) * n * n;
        std::size_t i = 0;
        for (; i + 4 <= N; i += 4) s += load(&b.v[i]) * 0.0f;
        float t = s[0] + s[1] + s[2] + s[3];
        for (; i < N; ++i) t += b.v[i] * 0.0f;
        if (t != 0.0f) { // NaN
            const v4 pinf = {inf, inf, inf, inf};
            for (int x = 0; x < 8; ++x)
                for (int y = 0; y < 8; ++y)
                    for (int q = 0; q < 2; ++q) {
                        tight.r[x][y].l[q] = -pinf;
                        tight.r[x][y].h[q] = pinf;
                    }
            return;
        }
    }
    const float s6 = 1.0f / 6.0f, s3 = 1.0f / 3.0f;
    // The least and the greatest Bezier control point of the pieces with coefficients c0..c3 (lane-wise).
    struct Ctrl {
        v4 b[4];
    };
    auto ctrl = [&](v4 c0, v4 c1, v4 c2, v4 c3) {
        return Ctrl{{(c0 + 4.0f * c1 + c2) * s6, (2.0f * c1 + c2) * s3, (c1 + 2.0f * c2) * s3, (c1 + 4.0f * c2 + c3) * s6}};
    };
    auto lower = [&](const Ctrl& k) { return vmin(vmin(k.b[0], k.b[1]), vmin(k.b[2], k.b[3])); };
    auto upper = [&](const Ctrl& k) { return vmax(vmax(k.b[0], k.b[1]), vmax(k.b[2], k.b[3])); };
    Row zr[K][K], yr[K][8];
    for (int x = 0; x < n; ++x)
        for (int y = 0; y < n; ++y) {
            const float* row = &b.v[(std::size_t(x) * n + y) * n];
            Row& r = zr[x][y];
            for (int q = 0; q < 2; ++q) {
                const Ctrl k = ctrl(load(row + 4 * q), load(row + 4 * q + 1), load(row + 4 * q + 2), load(row + 4 * q + 3));
                r.l[q] = lower(k);
                r.h[q] = upper(k);
            }
        }
    for (int x = 0; x < n; ++x)
        for (int y0 = 0; y0 < 8; ++y0) {
            Row& r = yr[x][y0];
            const Row* z = &zr[x][y0];
            for (int q = 0; q < 2; ++q) {
                r.l[q] = lower(ctrl(z[0].l[q], z[1].l[q], z[2].l[q], z[3].l[q]));
                r.h[q] = upper(ctrl(z[0].h[q], z[1].h[q], z[2].h[q], z[3].h[q]));
            }
        }
    for (int x0 = 0; x0 < 8; ++x0)
        for (int y0 = 0; y0 < 8; ++y0)
            for (int q = 0; q < 2; ++q) {
                const v4 lo = lower(ctrl(yr[x0][y0].l[q], yr[x0 + 1][y0].l[q], yr[x0 + 2][y0].l[q], yr[x0 + 3][y0].l[q]));
                const v4 hi = upper(ctrl(yr[x0][y0].h[q], yr[x0 + 1][y0].h[q], yr[x0 + 2][y0].h[q], yr[x0 + 3][y0].h[q]));
                const auto& P = pr.r[x0][y0];
                const v4 e = 1.1e-5f * vmax(vabs(P.l[q]), vabs(P.h[q]));
                tight.r[x0][y0].l[q] = lo - e;
                tight.r[x0][y0].h[q] = hi + e;
            }
}

/// Per-position bounds (SkipMask::VoxelBits) of the floor positions of a marked block that lie in
/// its interesting sub-cells @a cells, from @a tight (cubicBounds) for the cubic B-splines, else
/// from the stencil ranges @a pr; @a quiet counts the positions found not interesting.
SkipMask::VoxelBits voxelBitsOf(const PositionRanges& pr, const PositionRanges* tight, std::uint64_t cells,
                                double widen, const SkipMask::Predicate& interesting, float reference, std::size_t& quiet)
{
    SkipMask::VoxelBits out;
    for (int bit = 0; bit < 64; ++bit) {
        if (!((cells >> bit) & 1)) continue;
        // Without cubic bounds, a position whose range is the whole (interesting) sub-cell's is
        // interesting without asking.
        const MinMax all = tight ? MinMax() : pr.subCell(bit);
        for (int d = 0; d < 8; ++d) {
            const Coord c = PositionRanges::position(bit, d);
            bool on;
            float hi;
            if (tight) {
                hi = tight->hi(c);
                on = interesting(tight->lo(c), hi);
            } else {
                MinMax m;
                m.lo = pr.lo(c);
                m.hi = pr.hi(c);
                on = m.lo == all.lo && m.hi == all.hi;
                if (!on) {
                    const Bound bd = widened(m, widen);
                    hi = bd.hi;
                    on = interesting(bd.lo, bd.hi);
                }
            }
            const std::uint64_t b = std::uint64_t(1) << ((c.y() << 3) | c.z());
            if (on) out.interesting[c.x()] |= b;
            else {
                ++quiet;
                if (hi < reference) out.below[c.x()] |= b;
            }
        }
    }
    return out;
}

bool allOn(const SkipMask::VoxelBits& v)
{
    for (std::uint64_t w : v.interesting)
        if (w != ~std::uint64_t(0)) return false;
    return true;
}

/// Sub-cells over the whole block at @a origin (not clipped to the bounds: the marcher may sample
/// a floor position just outside, on the far face of the bounds) from one gather of the block's
/// values;
/// with @a voxels, its per-position bounds appended to @a voxelBits (@a quietVoxels counts the quiet ones).
SkipMask::SubCells blockBounds(openvdb::FloatGrid::ConstAccessor& acc, Filter f, double widen, const Coord& origin,
                               const SkipMask::Predicate& interesting, float reference, BlockValues& b, bool voxels,
                               std::vector<SkipMask::VoxelBits>& voxelBits, std::size_t& quietVoxels)
{
    const auto s = valueSupport(f);
    b.o = origin.offsetBy(s.first);
    b.nx = b.ny = b.nz = 8 + s.second - s.first;
    detail::gatherBox(acc, b.o, b.nx, b.ny, b.nz, b.v);
    PositionRanges pr;
    positionRanges(b, pr);
    // The cubic B-splines' tighter bounds (the hulls of each position's Bezier control points).
    const bool cubic = isCubicBSpline(f) && b.nz == 8 + 3;
    PositionRanges tight;
    if (cubic) cubicBounds(b, pr, tight);
    SkipMask::SubCells out = subCellsOf(pr, cubic ? &tight : nullptr, widen, interesting, reference);
    if (voxels)
        voxelBits.push_back(voxelBitsOf(pr, cubic ? &tight : nullptr, out.interesting, widen, interesting, reference, quietVoxels));
    return out;
}
} // namespace

SkipMask::SkipMask(const openvdb::FloatGrid& stencilGrid, Filter f, const Predicate& interesting)
{
    build(stencilGrid, f, interesting, nullptr, false);
}

SkipMask::SkipMask(const openvdb::FloatGrid& stencilGrid, Filter f, const Predicate& interesting, float reference,
                   bool withVoxels)
{
    build(stencilGrid, f, interesting, &reference, withVoxels);
}

void SkipMask::build(const openvdb::FloatGrid& stencilGrid, Filter f, const Predicate& interesting, const float* reference,
                     bool withVoxels)
{
    const auto t0 = std::chrono::steady_clock::now();
    const FloatTree& tree = stencilGrid.tree();
    const double widen = boundsWidening(f);
    const CoordBBox fb = floorBounds(stencilGrid, f);
    mMask = openvdb::BoolGrid::create(false);
    mMask->setName("splinevdb_skip_mask");
    if (fb.empty()) { mBuildSeconds = seconds(t0); return; }
    mBounds = CoordBBox(fb.min(), fb.max().offsetBy(1));

    {
        const float bg = tree.background();
        const double e = 1e-5 * widen * std::abs(bg);
        mBackgroundInteresting = interesting(float(bg - e), float(bg + e));
    }
    if (mBackgroundInteresting) {
        mMask->tree().fill(fb, true, true);
        mCandidateBox = fb;
        mLeafCount = mMask->tree().leafCount();
        mTileCount = mMask->tree().activeTileCount();
        mBuildSeconds = seconds(t0);
        return;
    }

    auto regionsOf = [&](const CoordBBox& box, int dim) {
        std::vector<Coord> out;
        const Coord lo(box.min().x() & ~(dim - 1), box.min().y() & ~(dim - 1), box.min().z() & ~(dim - 1));
        for (openvdb::Int64 x = lo.x(); x <= box.max().x(); x += dim)
            for (openvdb::Int64 y = lo.y(); y <= box.max().y(); y += dim)
                for (openvdb::Int64 z = lo.z(); z <= box.max().z(); z += dim) out.emplace_back(int(x), int(y), int(z));
        return out;
    };
    auto clipped = [&](const Coord& c, int dim) {
        CoordBBox b(c, c.offsetBy(dim - 1));
        b.intersect(fb);
        return b;
    };

    openvdb::BoolTree& mt = mMask->tree();
    std::size_t evaluated = 0;
    // Level 2 (4096^3) and level 1 (128^3) regions: pruned whole, or made tiles when uniform.
    std::vector<Coord> level1;
    for (const Coord& c2 : regionsOf(fb, int(Int2T::DIM))) {
        const CoordBBox r2 = clipped(c2, int(Int2T::DIM));
        // A root tile is bounded here (cheaply: its value and the faces of its neighbours); a node's
        // level-1 regions are bounded in parallel below (the node's own bound would read all of
        // its values on one thread, and prune only a node without an interesting value).
        if (!tree.root().template probeConstNode<Int2T>(c2)) {
            const Bound b2 = boundOf(tree, f, widen, r2);
            ++evaluated;
            if (!interesting(b2.lo, b2.hi)) continue;
            if (b2.stored.lo == b2.stored.hi) { mt.addTile(3, c2, true, true); continue; } // root tile, 4096^3
        }
        for (const Coord& c1 : regionsOf(r2, int(Int1T::DIM))) level1.push_back(c1);
    }

    const bool voxels = withVoxels && reference;
    mHasVoxels = voxels;
    struct Local {
        std::vector<Coord> leaves, tiles;
        std::vector<SubCells> subs;
        std::vector<std::pair<Coord, bool>> quiet; // unmarked blocks whose whole bound is not interesting: (origin, below)
        std::vector<std::pair<CoordBBox, bool>> quietRegions; // block-index boxes of uninteresting 128^3 regions
        std::unique_ptr<BlockValues> values{new BlockValues}; // a block's values, gathered for its bounds
        std::vector<VoxelBits> voxelBits;                     // of the blocks of subs, with voxels
        CoordBBox candidates;                                 // of the blocks left out as quiet throughout
        std::size_t evaluated = 0, quietVoxels = 0;
    };
    tbb::enumerable_thread_specific<Local> locals;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, level1.size(), 1), [&](const tbb::blocked_range<std::size_t>& r) {
        Local& L = locals.local();
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const CoordBBox r1 = clipped(level1[i], int(Int1T::DIM));
            const Bound b1 = boundOf(tree, f, widen, r1);
            ++L.evaluated;
            if (!interesting(b1.lo, b1.hi)) {
                // Its blocks are quiet alike, on the bound's side: the blocks wholly inside the
                // bounded box (a floor position on the far face of the bounds lies outside it).
                if (reference) {
                    const Coord lo((r1.min().x() + 7) >> 3, (r1.min().y() + 7) >> 3, (r1.min().z() + 7) >> 3);
                    const Coord hi(((r1.max().x() + 1) >> 3) - 1, ((r1.max().y() + 1) >> 3) - 1, ((r1.max().z() + 1) >> 3) - 1);
                    const CoordBBox bb(lo, hi);
                    if (!bb.empty()) L.quietRegions.emplace_back(bb, b1.hi < *reference);
                }
                continue;
            }
            if (b1.stored.lo == b1.stored.hi) { L.tiles.push_back(level1[i]); continue; }
            const std::size_t before = L.leaves.size();
            openvdb::FloatGrid::ConstAccessor bacc = stencilGrid.getConstAccessor();
            const auto sup = valueSupport(f);
            for (const Coord& c0 : regionsOf(r1, int(LeafT::DIM))) {
                const CoordBBox fb0 = clipped(c0, int(LeafT::DIM));
                const Bound b0 = widened(rangeBox(bacc, CoordBBox(fb0.min().offsetBy(sup.first), fb0.max().offsetBy(sup.second))), widen);
                ++L.evaluated;
                if (interesting(b0.lo, b0.hi)) {
                    L.leaves.push_back(c0);
                } else if (reference) {
                    // Quiet as a whole, with its side of the reference, over the whole block (the
                    // marcher samples next to the bounds too, as for sub-cells).
                    Bound bf = b0;
                    const CoordBBox whole(c0, c0.offsetBy(int(LeafT::DIM) - 1));
                    if (fb0 != whole)
                        bf = widened(rangeBox(bacc, CoordBBox(whole.min().offsetBy(sup.first), whole.max().offsetBy(sup.second))), widen);
                    if (!interesting(bf.lo, bf.hi)) L.quiet.emplace_back(c0, bf.hi < *reference);
                }
            }
            if (reference) {
                openvdb::FloatGrid::ConstAccessor sacc = stencilGrid.getConstAccessor();
                for (std::size_t j = before; j < L.leaves.size(); ++j) {
                    L.subs.push_back(blockBounds(sacc, f, widen, L.leaves[j], interesting, *reference, *L.values, voxels,
                                                 L.voxelBits, L.quietVoxels));
                }
                // A block whose sub-cells are all quiet on one side is a quiet block: not marked,
                // so that the hierarchical DDA passes it.
                std::size_t w = before;
                for (std::size_t j = before; j < L.leaves.size(); ++j) {
                    const SubCells& sc = L.subs[j];
                    if (sc.interesting == 0 && (sc.below == 0 || sc.below == ~std::uint64_t(0))) {
                        L.quiet.emplace_back(L.leaves[j], sc.below != 0);
                        L.candidates.expand(CoordBBox(L.leaves[j], L.leaves[j].offsetBy(int(LeafT::DIM) - 1)));
                        continue;
                    }
                    L.leaves[w] = L.leaves[j];
                    L.subs[w] = L.subs[j];
                    if (voxels) L.voxelBits[w] = L.voxelBits[j];
                    ++w;
                }
                L.leaves.resize(w);
                L.subs.resize(w);
                if (voxels) L.voxelBits.resize(w);
            }
            // Every block of a whole 128^3 region is interesting: one tile instead of 4096 leaves
            // (unless sub-cells are wanted: they need the blocks).
            if (!reference && L.leaves.size() - before == std::size_t(Int1T::NUM_VALUES) && r1.volume() == Int1T::NUM_VOXELS) {
                L.leaves.resize(before);
                L.tiles.push_back(level1[i]);
            }
        }
    });
    openvdb::tree::ValueAccessor<openvdb::BoolTree> acc(mt);
    if (reference) mSubIndex = openvdb::Int32Grid::create(-1);
    for (const Local& L : locals) {
        evaluated += L.evaluated;
        mQuietVoxels += L.quietVoxels;
        if (reference) {
            auto ia = mSubIndex->getAccessor();
            for (std::size_t j = 0; j < L.leaves.size(); ++j) {
                const SubCells& sc = L.subs[j];
                if (sc.interesting == ~std::uint64_t(0) && (!voxels || allOn(L.voxelBits[j])))
                    continue; // nothing to skip: leave it unknown
                ia.setValue(Coord(L.leaves[j].x() >> 3, L.leaves[j].y() >> 3, L.leaves[j].z() >> 3), int(mSub.size()));
                mSub.push_back(sc);
                if (voxels) mVoxelBits.push_back(L.voxelBits[j]);
                mQuietSubCells += std::size_t(64 - __builtin_popcountll(sc.interesting));
            }
            for (const auto& q : L.quiet)
                ia.setValue(Coord(q.first.x() >> 3, q.first.y() >> 3, q.first.z() >> 3), q.second ? kQuietBlockBelow : kQuietBlockAbove);
            for (const auto& q : L.quietRegions)
                mSubIndex->tree().sparseFill(q.first, q.second ? kQuietBlockBelow : kQuietBlockAbove, true);
        }
        for (const Coord& c : L.tiles) mt.addTile(2, c, true, true); // tile of a level-2 node, 128^3
        for (const Coord& c : L.leaves) {
            acc.touchLeaf(c)->setValuesOn();
            ++mLeafCount;
        }
    }
    // Fully-on leaves become tiles (the hierarchical DDA treats an active tile like a leaf).
    acc.clear();
    mt.prune();
    // Count the tiles of whole nodes (128^3 and 4096^3), not the pruned leaves.
    auto ti = mt.cbeginValueOn();
    ti.setMaxDepth(openvdb::BoolTree::ValueOnCIter::LEAF_DEPTH - 2);
    for (; ti; ++ti) ++mTileCount;
    mCandidateBox = mt.empty() ? CoordBBox() : mMask->evalActiveVoxelBoundingBox();
    for (const Local& L : locals) mCandidateBox.expand(L.candidates);
    mBoundsEvaluated = evaluated;
    mBuildSeconds = seconds(t0);
}

// ------------------------------------------------------------------ ray marcher

SkipMask::Predicate visibleValues(RenderMode mode, float iso, const TransferFunction& tf, float mipLo)
{
    switch (mode) {
    case RenderMode::Iso: return [iso](float lo, float hi) { return lo <= iso && iso <= hi; };
    case RenderMode::Dvr: return [&tf](float lo, float hi) { return tf.mayBeVisible(lo, hi); };
    case RenderMode::Mip: break;
    }
    return [mipLo](float, float hi) { return hi > mipLo; };
}

// The hierarchical DDA starts at the 128^3 nodes (NodeLevel 1) instead of the 4096^3 ones: rays
// are clipped to the marked blocks' box first, so the top level has few cells to cross, and each
// span's walk descends one level less (sphere d=256 at 1024^2: tracing 0.405 -> 0.39 s).
using Intersector = openvdb::tools::VolumeRayIntersector<openvdb::BoolGrid, 1>;
using RayT = openvdb::math::Ray<double>;

struct RayMarcher::Shared {
    MarchOptions opt;
    std::unique_ptr<SkipMask> skip;
    std::unique_ptr<Intersector> master; // null when skipping is off or nothing is interesting
    CoordBBox bounds;                    // (min, min + dim) of the marched region
    openvdb::math::Transform::ConstPtr xform;
    openvdb::math::MapBase::ConstPtr map; // xform's map, held once (baseMap() copies a shared_ptr)
    double voxel = 1.0;    // smallest voxel side, world units
    double dt = 0.5;       // lattice step, world units
    double refineTol = 1e-4;
    float gradRef = 1.0f;  // DVR |grad| per voxel for full shading
    float stepVoxels = 0.5f;
    bool shaded = false;   // the sampler has a gradient (DVR shading, iso normals)
    bool valueFromSample = false; // shaded, and sample().value is value() (Sampler::sampleValueIsValue)
    bool gradientLinear = false;  // the grid's map is linear: DVR shades with a GradientShader of gradientMatrix
    openvdb::Mat3d gradientMatrix = openvdb::Mat3d::identity();
};

struct RayMarcher::Impl {
    Impl(std::shared_ptr<const Shared> s, const Sampler& smp)
        : shared(std::move(s)), sampler(smp)
    {
        if (shared->master) inter.reset(new Intersector(*shared->master));
        if (shared->skip && shared->skip->subCellIndex())
            subAcc.reset(new openvdb::Int32Grid::ConstAccessor(shared->skip->subCellIndex()->getConstAccessor()));
    }
    std::shared_ptr<const Shared> shared;
    Sampler sampler;
    std::unique_ptr<Intersector> inter;
    std::unique_ptr<openvdb::Int32Grid::ConstAccessor> subAcc;   // per-block sub-cell bounds
};

RayMarcher::RayMarcher(const Sampler& sampler, const MarchOptions& opt)
{
    if (!(opt.stepVoxels > 0.0) || !std::isfinite(opt.stepVoxels)) throw Error("--step must be a positive number of voxels");
    if (opt.mode == RenderMode::Dvr && opt.tf.empty()) throw Error("dvr mode needs a non-empty transfer function");
    if (opt.mode == RenderMode::Mip && !(opt.mipHi > opt.mipLo)) throw Error("mip window must have hi > lo");
    auto s = std::make_shared<Shared>();
    s->opt = opt;
    const openvdb::FloatGrid& sg = sampler.stencilGrid();
    s->xform = sampler.dataGrid().transformPtr();
    s->map = s->xform->baseMap();
    const openvdb::Vec3d vs = s->xform->voxelSize();
    s->voxel = std::min({vs[0], vs[1], vs[2]});
    s->dt = opt.stepVoxels * s->voxel;
    s->stepVoxels = float(opt.stepVoxels);
    s->refineTol = opt.refineVoxels * s->voxel;
    s->shaded = sampler.gradient() != Gradient::None;
    s->valueFromSample = s->shaded && sampler.sampleValueIsValue();
    s->gradientLinear = sampler.gradientMatrix(s->gradientMatrix);
    if (opt.mode == RenderMode::Dvr) {
        const auto& p = opt.tf.points();
        const float span = p.back().value - p.front().value;
        s->gradRef = opt.gradientShadingScale > 0.0f ? opt.gradientShadingScale : std::max(0.05f * span, 1e-20f);
    }

    const SkipMask::Predicate pred = visibleValues(opt.mode, opt.iso, s->opt.tf, opt.mipLo);
    if (opt.skip) {
        // Per-position bounds: a DVR or MIP sample in a quiet position adds nothing, an iso sample's
        // sign is its bound's side. (No derivative bounds: with the positions' bounds a walk over
        // them proved 0.1 lattice points per ray on the d=256 sphere and cost more than it saved.)
        s->skip.reset(new SkipMask(sg, sampler.filter(), pred, opt.mode == RenderMode::Iso ? opt.iso : 0.0f, true));
        s->bounds = s->skip->bounds();
        if (!s->skip->mask()->tree().empty() && !s->bounds.empty()) {
            // Rays are clipped to the marked blocks' box (every span lies in it), so that a ray
            // that passes the field's bounds but no marked block costs one box test, not a walk.
            CoordBBox box = s->skip->mask()->evalActiveVoxelBoundingBox();
            box.max().offset(1); // (min, min + dim), as the intersector takes it
            box.intersect(s->bounds);
            if (!box.empty()) s->master.reset(new Intersector(*s->skip->mask(), box));
        }
    } else {
        const CoordBBox fb = floorBounds(sg, sampler.filter());
        if (!fb.empty()) s->bounds = CoordBBox(fb.min(), fb.max().offsetBy(1));
    }
    mImpl.reset(new Impl(std::move(s), sampler));
}

RayMarcher::RayMarcher(const RayMarcher& other) : mImpl(new Impl(other.mImpl->shared, other.mImpl->sampler)) {}

RayMarcher::~RayMarcher() = default;

const SkipMask* RayMarcher::skipMask() const { return mImpl->shared->skip.get(); }
const openvdb::CoordBBox& RayMarcher::bounds() const { return mImpl->shared->bounds; }
const MarchOptions& RayMarcher::options() const { return mImpl->shared->opt; }

RayResult RayMarcher::trace(const openvdb::Vec3d& origin, const openvdb::Vec3d& dir, RayStats* stats)
{
    return traceImpl(origin, dir, nullptr, stats);
}

RayResult RayMarcher::trace(const openvdb::Vec3d& origin, const openvdb::Vec3d& dir, const RaySegment& segment,
                            RayStats* stats)
{
    return traceImpl(origin, dir, &segment, stats);
}

RayResult RayMarcher::traceImpl(const openvdb::Vec3d& origin, const openvdb::Vec3d& dirIn, const RaySegment* seg,
                                RayStats* statsOut)
{
    const Shared& S = *mImpl->shared;
    const MarchOptions& O = S.opt;
    Sampler& smp = mImpl->sampler;
    RayStats st;
    st.rays = 1;
    RayResult res;
    auto finish = [&]() {
        if (statsOut) statsOut->add(st);
        for (int i = 0; i < 4; ++i) if (!std::isfinite(res.rgba[i])) res.rgba[i] = 0.0f;
        return res;
    };

    // The box anchoring the lattice: the field's bounds, or the segment's (the whole field's when
    // this marcher holds a part of it).
    const CoordBBox& LB = seg && !seg->latticeBox.empty() ? seg->latticeBox : S.bounds;
    const double dl = dirIn.length();
    if (!(dl > 0.0) || !std::isfinite(dl) || LB.empty()) return finish();
    const openvdb::Vec3d d = dirIn / dl;
    if (!std::isfinite(origin[0]) || !std::isfinite(origin[1]) || !std::isfinite(origin[2])) return finish();

    // Index-space ray whose parameter is the world distance along d.
    const openvdb::Vec3d oi = S.xform->worldToIndex(origin);
    openvdb::Vec3d di = S.map->applyInverseJacobian(d);
    for (int a = 0; a < 3; ++a) // axis-parallel rays: a vanishing component keeps every division finite
        if (std::abs(di[a]) < 1e-15) di[a] = std::signbit(di[a]) ? -1e-15 : 1e-15;

    // Clip to the field's bounds (continuous box [min, max]).
    double t0 = 0.0, t1 = std::numeric_limits<double>::max();
    for (int a = 0; a < 3; ++a) {
        const double inv = 1.0 / di[a];
        double ta = (double(LB.min()[a]) - oi[a]) * inv;
        double tb = (double(LB.max()[a]) - oi[a]) * inv;
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
    }
    if (!(t0 <= t1) || !std::isfinite(t1)) return finish();
    st.lengthInBounds = t1 - t0;

    const double dt = S.dt;
    const std::int64_t K = std::int64_t(std::floor((t1 - t0) / dt));
    auto tAt = [&](std::int64_t k) { return t0 + double(k) * dt; };
    auto posAt = [&](double t) { return oi + di * t; };

    // The lattice indices this trace visits: all of [0, K], or a segment's own points [kA, kB]
    // (iso: and kB + 1, the far end of its last interval). A point is the segment's when its
    // position, computed as the marching computes it, lies in the owned half-open box.
    std::int64_t kLo = 0, kHi = K;
    double tOwn0 = t0, tOwn1 = t1; // the owned part of [t0, t1] (counters)
    if (seg) {
        auto owned = [&](std::int64_t k) {
            const openvdb::Vec3d p = posAt(tAt(k));
            for (int a = 0; a < 3; ++a)
                if (!(p[a] >= seg->ownedMin[a] && p[a] < seg->ownedMax[a])) return false;
            return true;
        };
        double lo = t0, hi = t1;
        for (int a = 0; a < 3; ++a) {
            double ta = (seg->ownedMin[a] - oi[a]) / di[a], tb = (seg->ownedMax[a] - oi[a]) / di[a];
            if (ta > tb) std::swap(ta, tb);
            lo = std::max(lo, ta);
            hi = std::min(hi, tb);
        }
        if (!(lo <= hi)) return finish();
        tOwn0 = lo;
        tOwn1 = hi;
        st.lengthInBounds = hi - lo;
        // A loose range (one step of margin either side), then tightened by the exact test.
        const double fa = std::min(std::max(std::ceil((lo - t0) / dt) - 1.0, 0.0), double(K));
        const double fb = std::min(std::max(std::floor((hi - t0) / dt) + 1.0, 0.0), double(K));
        std::int64_t kA = std::int64_t(fa), kB = std::int64_t(fb);
        while (kA <= kB && !owned(kA)) ++kA;
        while (kB >= kA && !owned(kB)) --kB;
        if (kA > kB) return finish();
        kLo = kA;
        kHi = O.mode == RenderMode::Iso ? std::min(kB + 1, K) : kB;
    }

    // Per-mode state.
    bool done = false;
    float prevF = 0.0f;
    float mipMax = -std::numeric_limits<float>::infinity();
    openvdb::Vec3f C(0.0f);
    float T = 1.0f;
    std::int64_t last = -2;
    bool prevExact = true;    // iso: prevF was evaluated (false: only its sign is known, from a sub-cell bound)
    auto* subAcc = mImpl->subAcc.get();
    const std::vector<SkipMask::SubCells>* subList = subAcc ? &S.skip->subCellList() : nullptr;
    // per-position bounds inside the interesting sub-cells
    const std::vector<SkipMask::VoxelBits>* voxList = subAcc && S.skip->hasVoxels() ? &S.skip->voxelList() : nullptr;
    const openvdb::Vec3d inv(1.0 / di[0], 1.0 / di[1], 1.0 / di[2]);
    const double invDt = 1.0 / dt;
    // Ray parameter from the point @a from to the exit of the aligned cell of side @a cell that
    // holds floor position @a ip.
    auto cellExit = [&](const openvdb::Vec3d& from, const openvdb::Coord& ip, int cell) {
        double te = std::numeric_limits<double>::max();
        for (int a = 0; a < 3; ++a) {
            const double c = double(ip[a] & ~(cell - 1));
            te = std::min(te, ((di[a] > 0 ? c + double(cell) : c) - from[a]) * inv[a]);
        }
        return te;
    };

    const LightFrame frame = lightFrame(d, O.shading); // light and half vectors of this ray
    // DVR shading of many samples along the ray (float; the double pair for non-linear maps).
    const bool fastShade = O.mode == RenderMode::Dvr && S.shaded && S.gradientLinear;
    std::optional<GradientShader> shader;
    if (fastShade) shader.emplace(d, frame, O.normals, S.gradientMatrix, O.shading);
    auto shadeHit = [&](double th, const openvdb::Vec3f& gradient) {
        const openvdb::Vec3d gw = smp.gradientToWorld(openvdb::Vec3d(gradient));
        const openvdb::Vec3d n = surfaceNormal(gw, O.normals, d, O.twoSided);
        const openvdb::Vec3f c = blinnPhong(O.shading.surfaceColor, n, frame, O.shading);
        res.rgba = openvdb::Vec4f(c[0], c[1], c[2], 1.0f);
        res.normal = openvdb::Vec3f(n);
        res.depth = float(th);
    };

    // Bracketed root of f - iso on [a, b] (signs of fa and fb differ), shaded. Newton's method
    // on the ray with the filter's own gradient (each step's sample gives value and gradient,
    // which the shading needs anyway), safeguarded by the bracket: a step that leaves it, or
    // a derivative of the wrong sign, falls back to the Illinois variant of regula falsi.
    // Stops when a Newton step is within the tolerance (the root is then far closer than
    // that: the error squares) or the bracket is; the normal is the gradient at the last sample.
    auto refineAndShade = [&](double a, float fa, double b, float fb) {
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
            sx = grad ? smp.sample(posAt(x)) : Sample{smp.value(posAt(x)), openvdb::Vec3f(0.0f)};
            ++st.refineSamples;
            const float fx = sx.value - O.iso;
            if (fx == 0.0f) break;
            if ((fx < 0.0f) == (fa < 0.0f)) {
                a = x; fa = fx; ga = fx;
                if (side == -1) gb *= 0.5;
                side = -1;
            } else {
                b = x; fb = fx; gb = fx;
                if (side == 1) ga *= 0.5;
                side = 1;
            }
            // derivative along the ray per unit t: index-space gradient . index-space direction
            const double dfdt = double(sx.gradient[0]) * di[0] + double(sx.gradient[1]) * di[1] + double(sx.gradient[2]) * di[2];
            const double xn = x - double(fx) / dfdt;
            const bool newtonOk = grad && std::isfinite(xn) && xn >= a && xn <= b && ((fb > fa) == (dfdt > 0.0));
            if (newtonOk && std::abs(xn - x) <= S.refineTol) { x = xn; break; }
            if ((b - a) <= S.refineTol) { x = std::min(std::max(xn, a), b); if (!newtonOk) x = falsi(); break; }
            x = newtonOk ? xn : falsi();
        }
        shadeHit(x, sx.gradient);
    };

    bool prevVisible = false; // DVR: the last sample had non-zero opacity
    auto process = [&](std::int64_t k, double t, const openvdb::Vec3d& p) {
        const bool contiguous = (k == last + 1);
        last = k;
        ++st.samples;
        switch (O.mode) {
        case RenderMode::Iso: {
            const float f = smp.value(p) - O.iso;
            if (contiguous && ((f < 0.0f) != (prevF < 0.0f))) {
                if (!prevExact) { // the bracket's start was only known by its sign
                    prevF = smp.value(posAt(tAt(k - 1))) - O.iso;
                    ++st.refineSamples;
                }
                refineAndShade(tAt(k - 1), prevF, t, f);
                ++st.visible;
                done = true;
            }
            prevF = f;
            prevExact = true;
            break;
        }
        case RenderMode::Mip: {
            mipMax = std::max(mipMax, smp.value(p));
            if (mipMax >= O.mipHi) done = true;
            break;
        }
        case RenderMode::Dvr: {
            // After a visible sample the next is likely visible too: then the value comes with
            // the gradient from one evaluation (where that value is exactly value(p)).
            Sample s;
            bool haveSample = false;
            float v;
            if (S.valueFromSample && prevVisible) {
                s = smp.sample(p);
                v = s.value;
                haveSample = true;
            } else {
                v = smp.value(p);
            }
            const openvdb::Vec4f e = O.tf(v);
            prevVisible = e[3] > 0.0f;
            if (!(e[3] > 0.0f)) break;
            ++st.visible;
            // Opacity for the step: 1 - (1 - a)^step (the default half-voxel step is a square root).
            const float keep = 1.0f - std::min(e[3], 0.999999f);
            const float a = 1.0f - (S.stepVoxels == 0.5f ? std::sqrt(keep) : S.stepVoxels == 1.0f ? keep : std::pow(keep, S.stepVoxels));
            openvdb::Vec3f c(e[0], e[1], e[2]);
            if (S.shaded) {
                if (!haveSample) s = smp.sample(p);
                const openvdb::Vec3f lit = fastShade ? (*shader)(c, s.gradient)
                                                     : blinnPhong(c, surfaceNormal(smp.gradientToWorld(openvdb::Vec3d(s.gradient)), O.normals, d, true), frame, O.shading);
                float w = s.gradient.length() / S.gradRef;
                w = std::isfinite(w) ? std::min(std::max(w, 0.0f), 1.0f) : 0.0f;
                c = c * (1.0f - w) + lit * w;
            }
            C += c * (T * a);
            T *= 1.0f - a;
            if (!std::isfinite(res.depth) && T <= 0.5f) {
                res.depth = float(t);
                if (S.shaded) res.normal = openvdb::Vec3f(surfaceNormal(smp.gradientToWorld(openvdb::Vec3d(s.gradient)), O.normals, d, true));
            }
            if (1.0f - T >= float(O.earlyAlpha)) done = true;
            break;
        }
        }
    };

    // True when the sub-cell holding lattice position p has a bound that is not interesting;
    // @a below then tells on which side of the reference (the iso value) it lies.
    // Consecutive lattice points mostly share an 8^3 block: its sub-cell entry is looked up once.
    openvdb::Coord lastBlock(std::numeric_limits<int>::min());
    int lastIdx = -1;
    // @a cell gets the size of the quiet cell: a 2^3 sub-cell, a 4^3 quadrant of them, or a whole quiet 8^3 block.
    auto quietAt = [&](const openvdb::Vec3d& p, bool& below, openvdb::Coord& ip, int& cell) {
        ip = floorCoord(p);
        const openvdb::Coord blk(ip.x() >> 3, ip.y() >> 3, ip.z() >> 3);
        if (blk != lastBlock) {
            lastBlock = blk;
            lastIdx = subAcc->getValue(blk);
        }
        const int idx = lastIdx;
        if (idx == SkipMask::kQuietBlockAbove || idx == SkipMask::kQuietBlockBelow) {
            below = idx == SkipMask::kQuietBlockBelow;
            cell = 8;
            return true;
        }
        if (idx < 0) return false;
        cell = 2;
        const int bit = subCellBit(ip);
        const SkipMask::SubCells& sc = (*subList)[std::size_t(idx)];
        if ((sc.interesting >> bit) & 1) return false;
        below = (sc.below >> bit) & 1;
        // The 4^3 quadrant of the block around it, when all of its 8 sub-cells are quiet on the same side.
        const std::uint64_t quad = kQuadrant[((bit >> 3) & 4) | ((bit >> 2) & 2) | ((bit >> 1) & 1)];
        if (!(sc.interesting & quad) && (sc.below & quad) == (below ? quad : 0)) cell = 4;
        return true;
    };

    // Last lattice index inside the quiet cell (a 2^3 sub-cell, a 4^3 quadrant or an 8^3 block, floor origin c)
    // when lattice point k lies in it: the cell's bound holds on its closed box [c, c + cell],
    // so every lattice point before the ray's exit from it is quiet alike.
    auto lastInQuietCell = [&](std::int64_t k, const openvdb::Coord& ip, int cell) {
        const double te = cellExit(oi, ip, cell);
        // te > t_k >= t0 here (up to rounding, which the comparison below absorbs): truncation is floor
        const double kk = std::min((te - t0) * invDt, double(K));
        const std::int64_t ke = kk > 0.0 ? std::int64_t(kk) : 0;
        return ke > k ? ke : k;
    };

    // Quiet lattice points: DVR/MIP samples there add nothing; an iso sample's sign is the
    // bound's side (the bound holds every value read there), so only a sign change needs evaluating.
    const bool iso = O.mode == RenderMode::Iso;
    auto visit = [&](std::int64_t ka, std::int64_t kb) {
        ka = std::max<std::int64_t>({ka, kLo, last + 1});
        kb = std::min(kb, kHi);
        for (std::int64_t k = ka; k <= kb && !done; ++k) {
            const double t = tAt(k);
            const openvdb::Vec3d p = posAt(t);
            bool below = false;
            openvdb::Coord ip;
            int cell = 0; // side of the quiet cell holding p (8, 4 or 2; 1: only its floor position is quiet); 0: none
            if (subAcc && !quietAt(p, below, ip, cell)) {
                cell = 0;
                if (voxList && lastIdx >= 0 && !(*voxList)[std::size_t(lastIdx)].at(ip)) {
                    cell = 1;
                    below = (*voxList)[std::size_t(lastIdx)].belowAt(ip);
                }
            }
            if (cell && (!iso || k != last + 1 || below == (prevF < 0.0f))) {
                // The rest of a quiet cell along the ray is skipped alike.
                const std::int64_t ke = cell == 1 ? k : std::min(lastInQuietCell(k, ip, cell), kb);
                st.quiet += std::uint64_t(ke - k + 1);
                k = ke;
                if (iso) {
                    last = ke;
                    prevF = below ? -1.0f : 1.0f;
                    prevExact = false;
                }
                continue;
            }
            process(k, t, p);
        }
    };

    if (!O.skip) {
        st.lengthMarched = st.lengthInBounds;
        visit(kLo, kHi);
    } else if (mImpl->inter) {
        Intersector& in = *mImpl->inter;
        if (in.setIndexRay(RayT(oi, di, t0, t1))) {
            double s0 = 0.0, s1 = 0.0;
            while (!done && in.march(s0, s1)) {
                if (seg && std::floor((std::max(s0, t0) - t0) / dt) > double(kHi)) break; // past the segment's points
                ++st.spans;
                s0 = std::max(s0, t0);
                s1 = std::min(s1, t1);
                if (s1 < s0) continue;
                st.lengthMarched += seg ? std::max(0.0, std::min(s1, tOwn1) - std::max(s0, tOwn0)) : s1 - s0;
                // The lattice points in the span plus one on each side.
                visit(std::int64_t(std::floor((s0 - t0) / dt)), std::int64_t(std::ceil((s1 - t0) / dt)));
            }
        }
    }

    if (O.mode == RenderMode::Dvr) {
        res.rgba = openvdb::Vec4f(C[0], C[1], C[2], 1.0f - T);
    } else if (O.mode == RenderMode::Mip) {
        const float m = std::max(mipMax, O.mipLo);
        float g = (m - O.mipLo) / (O.mipHi - O.mipLo);
        g = std::isfinite(g) ? std::min(std::max(g, 0.0f), 1.0f) : 0.0f;
        res.rgba = openvdb::Vec4f(g, g, g, g);
        res.value = mipMax;
    }
    return finish();
}

} // namespace splinevdb
