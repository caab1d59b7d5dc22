// Private to src/march/: the lattice walker, the one place that owns the lattice contract
// (docs/bspline.md §9). Along one ray the samples are the lattice points t_k = t0 + k dt,
// k = 0..K, with t0 the ray's entry into the lattice box (the marcher's bounds(), or a
// RaySegment's latticeBox) and K = floor((t1 - t0) / dt); the index position of point k is
// oi + di t_k, evaluated exactly so by every path. The walker visits, in increasing k, the points
// of the spans the hierarchical DDA returns through the skip mask plus one on either side (or all
// points without skipping), restricted to the owned range [kLo, kHi], and yields runs to an
// integrator (Integrators.h): a single point to evaluate, or a run of quiet points (SkipMask.h:
// their bound is not interesting) with the side of the reference their bound lies on. A quiet run
// ends where the ray leaves the quiet cell (a 2^3 sub-cell, a 4^3 quadrant, an 8^3 block, or a
// single floor position) holding its first point.
#pragma once

#include "Integrators.h"
#include "MarchSetup.h"
#include "SkipMaskLayout.h"

#include <openvdb/tools/RayIntersector.h>

#include <algorithm>
#include <cstdint>
#include <limits>

namespace splinevdb {
namespace march {

// The hierarchical DDA starts at the 128^3 nodes (NodeLevel 1) instead of the 4096^3 ones: rays
// are clipped to the marked blocks' box first, so the top level has few cells to cross, and each
// span's walk descends one level less (sphere d=256 at 1024^2: tracing 0.405 -> 0.39 s).
using Intersector = openvdb::tools::VolumeRayIntersector<openvdb::BoolGrid, 1>;
using RayT = openvdb::math::Ray<double>;

/// floor of a position known to lie well inside int range, without a libm call.
inline openvdb::Coord floorCoord(const openvdb::Vec3d& p)
{
    auto f = [](double x) {
        const int i = int(x);
        return i - (x < double(i) ? 1 : 0);
    };
    return openvdb::Coord(f(p[0]), f(p[1]), f(p[2]));
}

/// The per-ray cursor into the bounds inside the skip mask's blocks (SkipMaskLayout.h):
/// consecutive lattice points mostly share an 8^3 block, whose entry is looked up once.
class QuietCursor
{
public:
    QuietCursor(const skipmask::Cells* cells, openvdb::Int32Grid::ConstAccessor* acc)
        : mAcc(acc), mCells(cells), mVoxels(acc && cells->hasVoxels)
    {}
    explicit operator bool() const { return mAcc != nullptr; }

    /// Side of the quiet cell holding the index position @a p, with its floor position @a ip:
    /// 8, 4 or 2 for a quiet block, quadrant or sub-cell, 1 when only the floor position is quiet,
    /// 0 when it is not quiet; @a below then tells on which side of the reference its bound lies.
    SPLINEVDB_MARCH_INLINE int quietCell(const openvdb::Vec3d& p, openvdb::Coord& ip, bool& below)
    {
        ip = floorCoord(p);
        const openvdb::Coord blk(ip.x() >> 3, ip.y() >> 3, ip.z() >> 3);
        if (blk != mBlock) {
            mBlock = blk;
            mIdx = mAcc->getValue(blk);
        }
        const int idx = mIdx;
        if (idx == skipmask::kQuietBlockAbove || idx == skipmask::kQuietBlockBelow) {
            below = idx == skipmask::kQuietBlockBelow;
            return 8;
        }
        if (idx < 0) return 0;
        const int bit = skipmask::subCellBit(ip);
        const skipmask::SubCells& sc = mCells->subCells[std::size_t(idx)];
        if (!((sc.interesting >> bit) & 1)) {
            below = (sc.below >> bit) & 1;
            // The 4^3 quadrant of the block around it, when all of its 8 sub-cells are quiet on the
            // same side.
            const std::uint64_t quad = skipmask::quadrantOf(bit);
            return !(sc.interesting & quad) && (sc.below & quad) == (below ? quad : 0) ? 4 : 2;
        }
        if (mVoxels && !mCells->voxels[std::size_t(idx)].at(ip)) {
            below = mCells->voxels[std::size_t(idx)].belowAt(ip);
            return 1;
        }
        return 0;
    }

private:
    openvdb::Int32Grid::ConstAccessor* mAcc;
    const skipmask::Cells* mCells;
    bool mVoxels;
    openvdb::Coord mBlock{std::numeric_limits<int>::min()};
    int mIdx = -1;
};

/// Walks one ray's lattice for integrator I over the owned range [kLo, kHi] (0..K for a whole ray).
template <typename I> class LatticeWalker
{
public:
    LatticeWalker(const RayLattice& ray, QuietCursor cursor, I& integrator, RayStats& st,
                  std::int64_t kLo, std::int64_t kHi)
        : R(ray), mCursor(cursor), mI(integrator), mSt(st), mKLo(kLo), mKHi(kHi), mLast(kLo - 2)
    {}

    /// Every owned point (no skipping).
    void all() { visit(0, R.K); }

    /// The owned points of the spans of @a in along the ray between @a ta and @a tb, plus one on
    /// either side of each span; @a lo, @a hi clip the marched length counted.
    void spans(Intersector& in, double ta, double tb, double lo, double hi)
    {
        if (!in.setIndexRay(RayT(R.oi, R.di, ta, tb))) return;
        double s0 = 0.0, s1 = 0.0;
        while (!mI.done() && in.march(s0, s1)) {
            ++mSt.spans;
            s0 = std::max(s0, R.t0);
            s1 = std::min(s1, R.t1);
            if (s1 < s0) continue;
            mSt.lengthMarched += std::max(0.0, std::min(s1, hi) - std::max(s0, lo));
            // The lattice points in the span plus one on each side.
            visit(std::int64_t(std::floor((s0 - R.t0) / R.dt)),
                  std::int64_t(std::ceil((s1 - R.t0) / R.dt)));
        }
    }

private:
    /// Ray parameter from the origin to the exit of the aligned cell of side @a cell holding floor
    /// position @a ip.
    double cellExit(const openvdb::Coord& ip, int cell) const
    {
        double te = std::numeric_limits<double>::max();
        for (int a = 0; a < 3; ++a) {
            const double c = double(ip[a] & ~(cell - 1));
            te = std::min(te, ((R.di[a] > 0 ? c + double(cell) : c) - R.oi[a]) * R.inv[a]);
        }
        return te;
    }

    /// Last lattice index inside the quiet cell (side @a cell, floor position @a ip) when lattice
    /// point k lies in it: the cell's bound holds on its closed box, so every lattice point before
    /// the ray's exit from it is quiet alike.
    std::int64_t lastInQuietCell(std::int64_t k, const openvdb::Coord& ip, int cell) const
    {
        const double te = cellExit(ip, cell);
        // te > t_k >= t0 here (up to rounding, which the comparison below absorbs): truncation is
        // floor
        const double kk = std::min((te - R.t0) * R.invDt, double(R.K));
        const std::int64_t ke = kk > 0.0 ? std::int64_t(kk) : 0;
        return ke > k ? ke : k;
    }

    /// Points ka..kb (clipped to the owned range and past the last point yielded), as runs.
    void visit(std::int64_t ka, std::int64_t kb)
    {
        ka = std::max<std::int64_t>({ka, mKLo, mLast + 1});
        kb = std::min(kb, mKHi);
        for (std::int64_t k = ka; k <= kb && !mI.done(); ++k) {
            const double t = R.tAt(k);
            const openvdb::Vec3d p = R.posAt(t);
            bool below = false;
            openvdb::Coord ip;
            const int cell = mCursor ? mCursor.quietCell(p, ip, below) : 0;
            if (cell && (!I::kQuietHasSide || k != mLast + 1 || mI.skipsQuiet(below))) {
                // The rest of a quiet cell along the ray is skipped alike.
                const std::int64_t ke = cell == 1 ? k : std::min(lastInQuietCell(k, ip, cell), kb);
                mSt.quiet += std::uint64_t(ke - k + 1);
                k = ke;
                if (I::kQuietHasSide) {
                    mLast = ke;
                    mI.quiet(below);
                }
                continue;
            }
            const bool contiguous = k == mLast + 1;
            mLast = k;
            ++mSt.samples;
            mI.evaluate(k, t, p, contiguous);
        }
    }

    const RayLattice& R;
    QuietCursor mCursor;
    I& mI;
    RayStats& mSt;
    const std::int64_t mKLo, mKHi;
    // last point yielded (evaluated, or for kQuietHasSide the end of a quiet run)
    std::int64_t mLast;
};

} // namespace march
} // namespace splinevdb
