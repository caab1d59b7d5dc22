// Private to src/march/ (and the tests): the value bounds the skip mask is built from. One range
// type, ValueRange (empty until a value is added; NaNs skipped), for stored ranges and for the
// reconstruction bounds derived from them: range queries on the tree, the widening of a stencil's
// range into a bound of the filter's reconstruction (docs/bspline.md §8), and the per-block
// kernels that bound every floor position of an 8^3 block at once (the stencil ranges, and for the
// cubic B-splines the hulls of each position's Bezier control points).
#pragma once

#include <splinevdb/march/ValueBounds.h>
#include <splinevdb/sample/Filter.h>
#include <splinevdb/util/ValueRange.h>

#include <openvdb/openvdb.h>

#include "Gather.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <utility>

namespace splinevdb {
namespace bounds {

using openvdb::Coord;
using openvdb::CoordBBox;
using FloatTree = openvdb::FloatTree;
using RootT = FloatTree::RootNodeType;
using Int2T = RootT::ChildNodeType;
using Int1T = Int2T::ChildNodeType;
using LeafT = Int1T::ChildNodeType;

/// Adds @a v to @a r (std::min(lo, v) / std::max(hi, v): a NaN is skipped).
inline void include(ValueRange& r, float v)
{
    r.lo = std::min(r.lo, v);
    r.hi = std::max(r.hi, v);
}

/// rangeTree() of a small box through a cached accessor: one probe per leaf-sized piece (the
/// root-down walk of rangeTree costs more than the values for the boxes of blocks).
inline ValueRange rangeBox(openvdb::FloatGrid::ConstAccessor& acc, const CoordBBox& box)
{
    ValueRange r;
    detail::rangeOfBox(acc, box, r.lo, r.hi);
    return r;
}
/// Exact range of the values (voxels, tiles and background) of @a tree over the inclusive box @a
/// box, walked down from the root.
ValueRange rangeTree(const FloatTree& tree, const CoordBBox& box);

/// Value stencil of a filter, widened by one voxel for a discontinuous one (Nearest: its
/// reconstruction jumps across block faces; the widening makes adjacent blocks' bounds overlap).
std::pair<int, int> valueSupport(Filter f);

/// The widened reconstruction bound of one floor box (lo, hi) and the raw stored range it comes
/// from.
struct Bound : ValueRange {
    ValueRange stored;
};

/// std::nextafter(x, -inf) for a float, without the library call (the bounds of every block and
/// position go through it).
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

/// The bound of a reconstruction reading the values of @a stored: widened about the midpoint by
/// @a widen (boundsWidening) and by a margin for the float rounding of the weighted sums.
inline Bound widened(const ValueRange& stored, double widen)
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

/// Bound of the samples whose floor lies in @a floorBox (inclusive), from the tree.
Bound boundOf(const FloatTree& tree, Filter f, double widen, const CoordBBox& floorBox);

/// Inclusive box of floor positions whose samples can read a value that is not the background.
CoordBBox floorBounds(const openvdb::FloatGrid& g, Filter f);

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
/// then x, eight z positions at a time in two 4-wide vectors. The selects are include()'s
/// std::min(lo, v) / std::max(hi, v), so NaNs are skipped alike.
struct PositionRanges {
    typedef float v4 __attribute__((vector_size(16)));
    struct Row {
        v4 l[2], h[2]; // lanes z = 0..3 and 4..7
    };
    Row r[8][8]; // [x][y]
    float lo(const Coord& c) const { return r[c.x()][c.y()].l[c.z() >> 2][c.z() & 3]; }
    float hi(const Coord& c) const { return r[c.x()][c.y()].h[c.z() >> 2][c.z() & 3]; }
    /// Position @a d (0..7) of sub-cell @a bit (skipmask::SubCells), in block coordinates.
    static Coord position(int bit, int d)
    {
        return Coord(2 * (bit >> 4) + (d >> 2), 2 * ((bit >> 2) & 3) + ((d >> 1) & 1),
                     2 * (bit & 3) + (d & 1));
    }
    /// Range over the 2^3 floor positions of sub-cell @a bit: the union of their stencils, which is
    /// the stencil of the sub-cell.
    ValueRange subCell(int bit) const
    {
        ValueRange m;
        for (int d = 0; d < 8; ++d) {
            include(m, lo(position(bit, d)));
            include(m, hi(position(bit, d)));
        }
        return m;
    }
};

/// Fills @a out with the stencil range of every floor position of the block whose values are @a b.
void positionRanges(const BlockValues& b, PositionRanges& out);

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
/// Needs the 11^3 values of a cubic stencil in @a b and their ranges @a pr (for the margin).
void cubicBounds(const BlockValues& b, const PositionRanges& pr, PositionRanges& tight);

} // namespace bounds
} // namespace splinevdb
