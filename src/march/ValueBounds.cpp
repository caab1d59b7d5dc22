// Value bounds (src/march/ValueBounds.h): range queries on the tree, reconstruction bounds, and
// the per-block kernels of the skip mask (stencil ranges, cubic Bezier hulls).
#include "ValueBounds.h"

#include <splinevdb/sample/Kernels.h>
#include <splinevdb/sample/Sampler.h>

namespace splinevdb {
namespace bounds {

namespace {

void rangeNode(const LeafT& leaf, const CoordBBox& box, ValueRange& r)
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
            for (int k = 0; k < nz; ++k) include(r, data[base + k]);
        }
}

template <typename NodeT> void rangeNode(const NodeT& node, const CoordBBox& box, ValueRange& r)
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
                if (node.isChildMaskOn(n))
                    rangeNode(*node.template probeConstNode<ChildT>(c), box, r);
                else
                    include(r, node.getValue(c));
            }
}

} // namespace

ValueRange rangeTree(const FloatTree& tree, const CoordBBox& box)
{
    ValueRange r;
    if (box.empty()) return r;
    const RootT& root = tree.root();
    constexpr int D = int(Int2T::DIM);
    const Coord lo(box.min().x() & ~(D - 1), box.min().y() & ~(D - 1), box.min().z() & ~(D - 1));
    for (openvdb::Int64 x = lo.x(); x <= box.max().x(); x += D)
        for (openvdb::Int64 y = lo.y(); y <= box.max().y(); y += D)
            for (openvdb::Int64 z = lo.z(); z <= box.max().z(); z += D) {
                const Coord c{int(x), int(y), int(z)};
                if (const Int2T* n = root.template probeConstNode<Int2T>(c))
                    rangeNode(*n, box, r);
                else
                    include(r, root.getValue(c));
            }
    return r;
}

std::pair<int, int> valueSupport(Filter f)
{
    auto s = stencilSupport(f, Gradient::None);
    if (!filterTraits(f).continuous) {
        s.first -= 1;
        s.second += 1;
    }
    return s;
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

void positionRanges(const BlockValues& b, PositionRanges& out)
{
    using v4 = PositionRanges::v4;
    using Row = PositionRanges::Row;
    constexpr int K = BlockValues::kMax;
    constexpr float inf = std::numeric_limits<float>::infinity();
    const int n = b.nz;
    const int W = n - 8 + 1; // one floor position plus the stencil's reach
    auto load = [](const float* p) {
        v4 v;
        std::memcpy(&v, p, sizeof(v));
        return v;
    };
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

void cubicBounds(const BlockValues& b, const PositionRanges& pr, PositionRanges& tight)
{
    using v4 = PositionRanges::v4;
    using Row = PositionRanges::Row;
    constexpr int K = BlockValues::kMax;
    constexpr float inf = std::numeric_limits<float>::infinity();
    const int n = b.nz; // 8 + 3
    auto load = [](const float* p) {
        v4 v;
        std::memcpy(&v, p, sizeof(v));
        return v;
    };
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
    // The least and the greatest Bezier control point of the pieces with coefficients c0..c3
    // (lane-wise).
    struct Ctrl {
        v4 b[4];
    };
    auto ctrl = [&](v4 c0, v4 c1, v4 c2, v4 c3) {
        return Ctrl{{(c0 + 4.0f * c1 + c2) * s6, (2.0f * c1 + c2) * s3, (c1 + 2.0f * c2) * s3,
                     (c1 + 4.0f * c2 + c3) * s6}};
    };
    auto lower = [&](const Ctrl& k) { return vmin(vmin(k.b[0], k.b[1]), vmin(k.b[2], k.b[3])); };
    auto upper = [&](const Ctrl& k) { return vmax(vmax(k.b[0], k.b[1]), vmax(k.b[2], k.b[3])); };
    Row zr[K][K], yr[K][8];
    for (int x = 0; x < n; ++x)
        for (int y = 0; y < n; ++y) {
            const float* row = &b.v[(std::size_t(x) * n + y) * n];
            Row& r = zr[x][y];
            for (int q = 0; q < 2; ++q) {
                const Ctrl k = ctrl(load(row + 4 * q), load(row + 4 * q + 1), load(row + 4 * q + 2),
                                    load(row + 4 * q + 3));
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
                const v4 lo = lower(ctrl(yr[x0][y0].l[q], yr[x0 + 1][y0].l[q], yr[x0 + 2][y0].l[q],
                                         yr[x0 + 3][y0].l[q]));
                const v4 hi = upper(ctrl(yr[x0][y0].h[q], yr[x0 + 1][y0].h[q], yr[x0 + 2][y0].h[q],
                                         yr[x0 + 3][y0].h[q]));
                const auto& P = pr.r[x0][y0];
                const v4 e = 1.1e-5f * vmax(vabs(P.l[q]), vabs(P.h[q]));
                tight.r[x0][y0].l[q] = lo - e;
                tight.r[x0][y0].h[q] = hi + e;
            }
}

} // namespace bounds

ValueRange storedRange(const openvdb::FloatGrid& grid, const openvdb::CoordBBox& box)
{
    // Boxes of a few blocks per axis through an accessor, larger ones down the tree.
    const openvdb::Coord d = box.dim();
    if (!box.empty() && std::max({d.x(), d.y(), d.z()}) <= 32) {
        openvdb::FloatGrid::ConstAccessor acc = grid.getConstAccessor();
        return bounds::rangeBox(acc, box);
    }
    return bounds::rangeTree(grid.tree(), box);
}

double boundsWidening(Filter f)
{
    if (isConvex(f)) return 1.0;
    const double B = filterTraits(f).bcB, C = filterTraits(f).bcC;
    double L = 1.0;
    for (int i = 0; i <= 4096; ++i) {
        double w[4];
        kernels::bcWeights<double>(i / 4096.0, B, C, w, nullptr, nullptr);
        L = std::max(L, std::abs(w[0]) + std::abs(w[1]) + std::abs(w[2]) + std::abs(w[3]));
    }
    L *= 1.0 + 1e-6; // the sum is smooth in t: the sampled maximum is within 1e-7 of the true one
    return L * L * L;
}

ValueRange reconstructionBound(const openvdb::FloatGrid& stencilGrid, Filter f,
                               const openvdb::CoordBBox& floorBox)
{
    const bounds::Bound b = bounds::boundOf(stencilGrid.tree(), f, boundsWidening(f), floorBox);
    return ValueRange(b);
}

} // namespace splinevdb
