// The three line passes of a sparse coefficient build.
//
// Each pass filters 64 lines side by side through a run of consecutive leaves and H voxels
// beyond either end (the constant-extension recursion on that segment). The z pass writes the
// output leaves O; it reads the xy-filtered field within H along z of them: on O dilated by
// R = ceil(H/8) leaves along z (Sz). The y pass makes that and reads the x-filtered field on Sz
// dilated by R along y (Syz), which the x pass makes from the data. Work per output voxel is a
// few line steps per pass instead of the (8+2H)^3 / 512 of a block per leaf.
//
// The x and y passes stay within a z slab of leaves: they run slab by slab, the x-filtered slab
// in a scratch store of the thread, and the y pass writes the xy-filtered field into the output
// leaves (O) and a side tree (Sz minus O). The z pass then works in place on the output. Memory
// beyond the output: Sz minus O, and a slab per thread.
#include "RunPasses.h"

#include "CoefficientTopology.h"
#include "LeafRuns.h"
#include "LineFilter.h"

#include <splinevdb/coeff/Prefilter.h>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <iterator>
#include <limits>
#include <vector>

namespace splinevdb {
namespace detail {
namespace {

/// Per-thread buffers of the passes.
struct Scratch {
    std::vector<float> buf, slab;
    std::vector<openvdb::Coord> slabCells; // (y, x) of the slab's leaves, sorted
    std::vector<double> run = std::vector<double>(64), prev = std::vector<double>(64);
    std::vector<std::size_t> offsets;
};

/// Ranges of x-pass and y-pass columns with the same z.
struct Slab {
    std::size_t x0, x1, y0, y1;
};

class LinePasses
{
public:
    LinePasses(const openvdb::FloatGrid& data, openvdb::FloatGrid& out, int H,
               openvdb::util::NullInterrupter* interrupter);
    /// Runs the passes; false when cancelled. finite() then says whether every output is.
    bool run();
    bool finite() const { return mFinite; }

private:
    template <typename SourceT, typename DestT>
    bool filterColumns(Scratch& s, int axis, std::size_t c0, std::size_t c1, const SourceT& source,
                       const DestT& dest, bool checkFinite);
    std::vector<Slab> slabs() const;
    void xyPassesOf(Scratch& s, const Slab& sl,
                    openvdb::tree::ValueAccessor<const openvdb::FloatTree>& dacc,
                    openvdb::tree::ValueAccessor<openvdb::FloatTree>& oacc,
                    openvdb::tree::ValueAccessor<openvdb::FloatTree>& sacc);
    void xyPasses();
    void zPass();
    void progress(std::size_t columns);

    const openvdb::FloatGrid& mData;
    openvdb::FloatGrid& mOut;
    const int mH;
    const float mBackground;
    openvdb::util::NullInterrupter* mInterrupter;
    PrefilterOptions mLineOpt;
    openvdb::FloatTree mSide;
    std::vector<Run> mRuns[3];
    std::vector<std::size_t> mCols[3];
    std::size_t mTotalColumns = 0;
    tbb::enumerable_thread_specific<Scratch> mScratch;
    std::atomic<std::size_t> mDone{0};
    std::atomic<bool> mCancelled{false}, mFinite{true};
};

LinePasses::LinePasses(const openvdb::FloatGrid& data, openvdb::FloatGrid& out, int H,
                       openvdb::util::NullInterrupter* interrupter)
    : mData(data), mOut(out), mH(H), mBackground(data.background()), mInterrupter(interrupter),
      mSide(data.background())
{
    mLineOpt.boundary = Boundary::Constant;
    mLineOpt.background = mBackground;
    std::vector<openvdb::Coord> outCells;
    for (auto leaf = out.tree().cbeginLeaf(); leaf; ++leaf) {
        const openvdb::Coord o = leaf->origin();
        outCells.emplace_back(o.x() >> 3, o.y() >> 3, o.z() >> 3);
    }
    std::sort(outCells.begin(), outCells.end());
    const int R = (H + kLeafDim - 1) / kLeafDim;
    const std::vector<openvdb::Coord> syz = dilatedCells(outCells, R, true),
                                      sz = dilatedCells(outCells, R, false);
    std::vector<openvdb::Coord> extra;
    std::set_difference(sz.begin(), sz.end(), outCells.begin(), outCells.end(),
                        std::back_inserter(extra));
    addLeaves(mSide, extra, mBackground, false);
    runsAlong(syz, 0, mRuns[0], mCols[0]);
    runsAlong(sz, 1, mRuns[1], mCols[1]);
    runsAlong(outCells, 2, mRuns[2], mCols[2]);
    mTotalColumns = mCols[0].size() + mCols[1].size() + mCols[2].size() - 3;
}

void LinePasses::progress(std::size_t columns)
{
    const std::size_t n = mDone += columns;
    if (mInterrupter
        && mInterrupter->wasInterrupted(int(100 * n / std::max<std::size_t>(1, mTotalColumns))))
        mCancelled = true;
}

// Filters the columns [c0, c1) of a pass: every run of a column is read before any is written.
template <typename SourceT, typename DestT>
bool LinePasses::filterColumns(Scratch& s, int axis, std::size_t c0, std::size_t c1,
                               const SourceT& source, const DestT& dest, bool checkFinite)
{
    const std::vector<Run>& rs = mRuns[axis];
    const std::vector<std::size_t>& cs = mCols[axis];
    const int H = mH;
    bool ok = true;
    for (std::size_t c = c0; c != c1; ++c) {
        std::size_t total = 0;
        s.offsets.clear();
        for (std::size_t i = cs[c]; i < cs[c + 1]; ++i) {
            s.offsets.push_back(total);
            total += std::size_t((rs[i].a1 - rs[i].a0 + 1) * kLeafDim + 2 * H) * 64;
        }
        if (s.buf.size() < total) s.buf.resize(total);
        for (std::size_t i = cs[c]; i < cs[c + 1]; ++i) {
            float* line = s.buf.data() + s.offsets[i - cs[c]];
            gatherRun(source, axis, rs[i], H, line);
            const std::size_t n = std::size_t((rs[i].a1 - rs[i].a0 + 1) * kLeafDim + 2 * H);
            filterLines(line, n, 64, 64, mLineOpt, s.run.data(), s.prev.data(), std::size_t(H));
        }
        for (std::size_t i = cs[c]; i < cs[c + 1]; ++i)
            ok &=
                scatterRun(dest, axis, rs[i], H, s.buf.data() + s.offsets[i - cs[c]], checkFinite);
    }
    return ok;
}

// Columns are sorted by z first, so a slab's columns are consecutive in each pass.
std::vector<Slab> LinePasses::slabs() const
{
    std::vector<Slab> out;
    std::size_t cx = 0, cy = 0;
    const std::size_t nx = mCols[0].size() - 1, ny = mCols[1].size() - 1;
    while (cx < nx || cy < ny) {
        const int zx = cx < nx ? mRuns[0][mCols[0][cx]].v : std::numeric_limits<int>::max();
        const int zy = cy < ny ? mRuns[1][mCols[1][cy]].v : std::numeric_limits<int>::max();
        const int z = std::min(zx, zy);
        Slab sl{cx, cx, cy, cy};
        while (sl.x1 < nx && mRuns[0][mCols[0][sl.x1]].v == z) ++sl.x1;
        while (sl.y1 < ny && mRuns[1][mCols[1][sl.y1]].v == z) ++sl.y1;
        cx = sl.x1;
        cy = sl.y1;
        out.push_back(sl);
    }
    return out;
}

// The x pass of one slab into the thread's slab store, then its y pass into the output and the
// side tree.
void LinePasses::xyPassesOf(Scratch& s, const Slab& sl,
                            openvdb::tree::ValueAccessor<const openvdb::FloatTree>& dacc,
                            openvdb::tree::ValueAccessor<openvdb::FloatTree>& oacc,
                            openvdb::tree::ValueAccessor<openvdb::FloatTree>& sacc)
{
    // the slab's x-pass leaves, in (y, x) order (the x runs come sorted so)
    s.slabCells.clear();
    for (std::size_t c = sl.x0; c < sl.x1; ++c)
        for (std::size_t i = mCols[0][c]; i < mCols[0][c + 1]; ++i)
            for (int a = mRuns[0][i].a0; a <= mRuns[0][i].a1; ++a)
                s.slabCells.emplace_back(a, mRuns[0][i].u, 0);
    if (s.slab.size() < s.slabCells.size() * 512) s.slab.resize(s.slabCells.size() * 512);
    auto slot = [&](const openvdb::Coord& o) -> float* { // o: leaf origin in the slab
        const openvdb::Coord key(o.x() >> 3, o.y() >> 3, 0);
        auto it = std::lower_bound(s.slabCells.begin(), s.slabCells.end(), key,
                                   [](const openvdb::Coord& p, const openvdb::Coord& q) {
                                       return p.y() != q.y() ? p.y() < q.y() : p.x() < q.x();
                                   });
        if (it == s.slabCells.end() || *it != key) return nullptr;
        return s.slab.data() + std::size_t(it - s.slabCells.begin()) * 512;
    };
    auto fromData = [&](const openvdb::Coord& o, float& tile) -> const float* {
        if (const LeafT* l = dacc.probeConstLeaf(o)) return l->buffer().data();
        tile = dacc.getValue(o);
        return nullptr;
    };
    const float b = mBackground;
    auto fromSlab = [&](const openvdb::Coord& o, float& tile) -> const float* {
        tile = b; // outside Syz: never read by the runs built here
        return slot(o);
    };
    auto toOutput = [&](const openvdb::Coord& o) -> float* {
        if (LeafT* l = oacc.probeLeaf(o)) return l->buffer().data();
        return sacc.probeLeaf(o)->buffer().data();
    };
    bool ok = filterColumns(s, 0, sl.x0, sl.x1, fromData, slot, false);
    ok &= filterColumns(s, 1, sl.y0, sl.y1, fromSlab, toOutput, false);
    if (!ok) mFinite = false;
    progress((sl.x1 - sl.x0) + (sl.y1 - sl.y0));
}

void LinePasses::xyPasses()
{
    const std::vector<Slab> all = slabs();
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, all.size(), 1),
        [&](const tbb::blocked_range<std::size_t>& range) {
            Scratch& s = mScratch.local();
            openvdb::tree::ValueAccessor<const openvdb::FloatTree> dacc(mData.tree());
            openvdb::tree::ValueAccessor<openvdb::FloatTree> oacc(mOut.tree()), sacc(mSide);
            for (std::size_t si = range.begin(); si != range.end() && !mCancelled; ++si)
                xyPassesOf(s, all[si], dacc, oacc, sacc);
        });
}

void LinePasses::zPass()
{
    const openvdb::FloatTree& outTree = mOut.tree();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mCols[2].size() - 1, 4),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                          if (mCancelled) return;
                          Scratch& s = mScratch.local();
                          openvdb::tree::ValueAccessor<const openvdb::FloatTree> oc(outTree),
                              sc(mSide);
                          openvdb::tree::ValueAccessor<openvdb::FloatTree> oacc(mOut.tree());
                          auto fromXY = [&](const openvdb::Coord& o, float& tile) -> const float* {
                              if (const LeafT* l = oc.probeConstLeaf(o)) return l->buffer().data();
                              if (const LeafT* l = sc.probeConstLeaf(o)) return l->buffer().data();
                              tile = oc.getValue(o);
                              return nullptr;
                          };
                          auto toOut = [&](const openvdb::Coord& o) {
                              return oacc.probeLeaf(o)->buffer().data();
                          };
                          if (!filterColumns(s, 2, range.begin(), range.end(), fromXY, toOut, true))
                              mFinite = false;
                          progress(range.size());
                      });
}

bool LinePasses::run()
{
    xyPasses();
    if (!mCancelled) zPass();
    return !mCancelled;
}

} // namespace

PassOutcome filterByRuns(const openvdb::FloatGrid& data, openvdb::FloatGrid& out, int H,
                         openvdb::util::NullInterrupter* interrupter)
{
    LinePasses passes(data, out, H, interrupter);
    PassOutcome r;
    r.completed = passes.run();
    r.finite = passes.finite();
    return r;
}

} // namespace detail
} // namespace splinevdb
