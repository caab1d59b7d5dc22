// The skip mask (include/splinevdb/march/SkipMask.h): blocks, sub-cells and floor positions whose
// value bound (ValueBounds.h) is interesting, in the layout of SkipMaskLayout.h.
#include <splinevdb/march/SkipMask.h>
#include <splinevdb/util/Error.h>

#include "SkipMaskLayout.h"
#include "ValueBounds.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <chrono>

namespace splinevdb {

const char* renderModeName(RenderMode m)
{
    switch (m) {
    case RenderMode::Iso:
        return "iso";
    case RenderMode::Dvr:
        return "dvr";
    case RenderMode::Mip:
        return "mip";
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

SkipMask::Predicate interestingValues(RenderMode mode, float iso, const TransferFunction& tf,
                                      float mipLo)
{
    switch (mode) {
    case RenderMode::Iso:
        return [iso](float lo, float hi) { return lo <= iso && iso <= hi; };
    case RenderMode::Dvr:
        return [&tf](float lo, float hi) { return tf.mayBeVisible(lo, hi); };
    case RenderMode::Mip:
        break;
    }
    return [mipLo](float, float hi) { return hi > mipLo; };
}

namespace {

using namespace bounds;
using skipmask::SubCells;
using skipmask::VoxelBits;
using Predicate = SkipMask::Predicate;

double seconds(std::chrono::steady_clock::time_point t0)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Sub-cell bounds of a marked block (see SubCells) from its positions' ranges.
/// With @a tight (the cubic B-splines), a sub-cell's bound is the union of its positions' cubic
/// bounds (cubicBounds), which hold on their closed cells and so on the sub-cell's closed box;
/// they are finite, or unbounded for a block with a value that is not finite, so need no NaN test.
SubCells subCellsOf(const PositionRanges& pr, const PositionRanges* tight, double widen,
                    const Predicate& interesting, float reference)
{
    SubCells out;
    out.interesting = 0;
    for (int bit = 0; bit < 64; ++bit) {
        Bound bd;
        if (tight) {
            ValueRange m;
            for (int d = 0; d < 8; ++d) {
                const Coord c = PositionRanges::position(bit, d);
                include(m, tight->lo(c));
                include(m, tight->hi(c));
            }
            bd.lo = m.lo;
            bd.hi = m.hi;
        } else {
            bd = widened(pr.subCell(bit), widen);
        }
        if (interesting(bd.lo, bd.hi))
            out.interesting |= std::uint64_t(1) << bit;
        else if (bd.hi < reference)
            out.below |= std::uint64_t(1) << bit;
    }
    return out;
}

/// Per-position bounds (VoxelBits) of the floor positions of a marked block that lie in
/// its interesting sub-cells @a cells, from @a tight (cubicBounds) for the cubic B-splines, else
/// from the stencil ranges @a pr; @a quiet counts the positions found not interesting.
VoxelBits voxelBitsOf(const PositionRanges& pr, const PositionRanges* tight, std::uint64_t cells,
                      double widen, const Predicate& interesting, float reference,
                      std::size_t& quiet)
{
    VoxelBits out;
    for (int bit = 0; bit < 64; ++bit) {
        if (!((cells >> bit) & 1)) continue;
        // Without cubic bounds, a position whose range is the whole (interesting) sub-cell's is
        // interesting without asking.
        const ValueRange all = tight ? ValueRange() : pr.subCell(bit);
        for (int d = 0; d < 8; ++d) {
            const Coord c = PositionRanges::position(bit, d);
            bool on;
            float hi;
            if (tight) {
                hi = tight->hi(c);
                on = interesting(tight->lo(c), hi);
            } else {
                ValueRange m;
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
            if (on)
                out.interesting[c.x()] |= b;
            else {
                ++quiet;
                if (hi < reference) out.below[c.x()] |= b;
            }
        }
    }
    return out;
}

bool allOn(const VoxelBits& v)
{
    for (std::uint64_t w : v.interesting)
        if (w != ~std::uint64_t(0)) return false;
    return true;
}

/// Sub-cells over the whole block at @a origin (not clipped to the bounds: the marcher may sample
/// a floor position just outside, on the far face of the bounds) from one gather of the block's
/// values;
/// with @a voxels, its per-position bounds appended to @a voxelBits (@a quietVoxels counts the
/// quiet ones).
SubCells blockBounds(openvdb::FloatGrid::ConstAccessor& acc, Filter f, double widen,
                     const Coord& origin, const Predicate& interesting, float reference,
                     BlockValues& b, bool voxels, std::vector<VoxelBits>& voxelBits,
                     std::size_t& quietVoxels)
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
    SubCells out = subCellsOf(pr, cubic ? &tight : nullptr, widen, interesting, reference);
    if (voxels)
        voxelBits.push_back(voxelBitsOf(pr, cubic ? &tight : nullptr, out.interesting, widen,
                                        interesting, reference, quietVoxels));
    return out;
}

/// Corners of the aligned regions of side @a dim that overlap @a box.
std::vector<Coord> regionsOf(const CoordBBox& box, int dim)
{
    std::vector<Coord> out;
    const Coord lo(box.min().x() & ~(dim - 1), box.min().y() & ~(dim - 1),
                   box.min().z() & ~(dim - 1));
    for (openvdb::Int64 x = lo.x(); x <= box.max().x(); x += dim)
        for (openvdb::Int64 y = lo.y(); y <= box.max().y(); y += dim)
            for (openvdb::Int64 z = lo.z(); z <= box.max().z(); z += dim)
                out.emplace_back(int(x), int(y), int(z));
    return out;
}

/// What one thread found in its 128^3 regions.
struct Local {
    std::vector<Coord> leaves, tiles;
    std::vector<SubCells> subs;
    std::vector<std::pair<Coord, bool>>
        quiet; // unmarked blocks whose whole bound is quiet: (origin, below)
    std::vector<std::pair<CoordBBox, bool>>
        quietRegions; // block-index boxes of quiet 128^3 regions
    std::unique_ptr<BlockValues> values{
        new BlockValues};             // a block's values, gathered for its bounds
    std::vector<VoxelBits> voxelBits; // of the blocks of subs, with voxels
    CoordBBox candidates;             // of the blocks left out as quiet throughout
    std::size_t evaluated = 0, quietVoxels = 0;
};

/// The top-down build of a SkipMask over the floor bounds @a fb: regions, blocks, sub-cells.
struct Builder {
    const openvdb::FloatGrid& grid;
    const FloatTree& tree;
    Filter f;
    double widen;
    CoordBBox fb;
    const Predicate& interesting;
    const float* reference; // null: no sub-cells
    bool voxels;

    CoordBBox clipped(const Coord& c, int dim) const
    {
        CoordBBox b(c, c.offsetBy(dim - 1));
        b.intersect(fb);
        return b;
    }

    /// Level 2 (4096^3) regions: pruned whole, made root tiles when uniform, else their level-1
    /// (128^3) regions are returned for the parallel pass.
    std::vector<Coord> levelTwo(openvdb::BoolTree& mt, std::size_t& evaluated) const
    {
        std::vector<Coord> level1;
        for (const Coord& c2 : regionsOf(fb, int(Int2T::DIM))) {
            const CoordBBox r2 = clipped(c2, int(Int2T::DIM));
            // A root tile is bounded here (cheaply: its value and the faces of its neighbours); a
            // node's level-1 regions are bounded in parallel (the node's own bound would read all
            // of its values on one thread, and prune only a node without an interesting value).
            if (!tree.root().template probeConstNode<Int2T>(c2)) {
                const Bound b2 = boundOf(tree, f, widen, r2);
                ++evaluated;
                if (!interesting(b2.lo, b2.hi)) continue;
                if (b2.stored.lo == b2.stored.hi) {
                    mt.addTile(3, c2, true, true);
                    continue;
                } // root tile, 4096^3
            }
            for (const Coord& c1 : regionsOf(r2, int(Int1T::DIM))) level1.push_back(c1);
        }
        return level1;
    }

    /// One level-1 (128^3) region at @a c1: a quiet region, a tile, or its interesting blocks.
    void levelOne(const Coord& c1, Local& L) const
    {
        const CoordBBox r1 = clipped(c1, int(Int1T::DIM));
        const Bound b1 = boundOf(tree, f, widen, r1);
        ++L.evaluated;
        if (!interesting(b1.lo, b1.hi)) {
            // Its blocks are quiet alike, on the bound's side: the blocks wholly inside the
            // bounded box (a floor position on the far face of the bounds lies outside it).
            if (reference) {
                const Coord lo((r1.min().x() + 7) >> 3, (r1.min().y() + 7) >> 3,
                               (r1.min().z() + 7) >> 3);
                const Coord hi(((r1.max().x() + 1) >> 3) - 1, ((r1.max().y() + 1) >> 3) - 1,
                               ((r1.max().z() + 1) >> 3) - 1);
                const CoordBBox bb(lo, hi);
                if (!bb.empty()) L.quietRegions.emplace_back(bb, b1.hi < *reference);
            }
            return;
        }
        if (b1.stored.lo == b1.stored.hi) {
            L.tiles.push_back(c1);
            return;
        }
        const std::size_t before = L.leaves.size();
        blocks(r1, L);
        if (reference) cells(before, L);
        // Every block of a whole 128^3 region is interesting: one tile instead of 4096 leaves
        // (unless sub-cells are wanted: they need the blocks).
        if (!reference && L.leaves.size() - before == std::size_t(Int1T::NUM_VALUES)
            && r1.volume() == Int1T::NUM_VOXELS) {
            L.leaves.resize(before);
            L.tiles.push_back(c1);
        }
    }

    /// The 8^3 blocks of the region @a r1: interesting ones to L.leaves, quiet ones (with a
    /// reference) to L.quiet.
    void blocks(const CoordBBox& r1, Local& L) const
    {
        openvdb::FloatGrid::ConstAccessor bacc = grid.getConstAccessor();
        const auto sup = valueSupport(f);
        for (const Coord& c0 : regionsOf(r1, int(LeafT::DIM))) {
            const CoordBBox fb0 = clipped(c0, int(LeafT::DIM));
            const Bound b0 = widened(rangeBox(bacc, CoordBBox(fb0.min().offsetBy(sup.first),
                                                              fb0.max().offsetBy(sup.second))),
                                     widen);
            ++L.evaluated;
            if (interesting(b0.lo, b0.hi)) {
                L.leaves.push_back(c0);
            } else if (reference) {
                // Quiet as a whole, with its side of the reference, over the whole block (the
                // marcher samples next to the bounds too, as for sub-cells).
                Bound bf = b0;
                const CoordBBox whole(c0, c0.offsetBy(int(LeafT::DIM) - 1));
                if (fb0 != whole)
                    bf = widened(rangeBox(bacc, CoordBBox(whole.min().offsetBy(sup.first),
                                                          whole.max().offsetBy(sup.second))),
                                 widen);
                if (!interesting(bf.lo, bf.hi)) L.quiet.emplace_back(c0, bf.hi < *reference);
            }
        }
    }

    /// Sub-cell (and position) bounds of the blocks L.leaves[before..]; a block whose sub-cells are
    /// all quiet on one side becomes a quiet block, not marked, so that the hierarchical DDA passes
    /// it.
    void cells(std::size_t before, Local& L) const
    {
        openvdb::FloatGrid::ConstAccessor sacc = grid.getConstAccessor();
        for (std::size_t j = before; j < L.leaves.size(); ++j)
            L.subs.push_back(blockBounds(sacc, f, widen, L.leaves[j], interesting, *reference,
                                         *L.values, voxels, L.voxelBits, L.quietVoxels));
        std::size_t w = before;
        for (std::size_t j = before; j < L.leaves.size(); ++j) {
            const SubCells& sc = L.subs[j];
            if (sc.interesting == 0 && (sc.below == 0 || sc.below == ~std::uint64_t(0))) {
                L.quiet.emplace_back(L.leaves[j], sc.below != 0);
                L.candidates.expand(
                    CoordBBox(L.leaves[j], L.leaves[j].offsetBy(int(LeafT::DIM) - 1)));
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
};

/// Records one thread's sub-cell bounds and quiet blocks in @a cells; returns the number of quiet
/// sub-cells.
std::size_t mergeCells(const Local& L, bool voxels, skipmask::Cells& cells)
{
    std::size_t quietSubCells = 0;
    auto ia = cells.index->getAccessor();
    for (std::size_t j = 0; j < L.leaves.size(); ++j) {
        const SubCells& sc = L.subs[j];
        if (sc.interesting == ~std::uint64_t(0) && (!voxels || allOn(L.voxelBits[j])))
            continue; // nothing to skip: leave it unknown
        ia.setValue(Coord(L.leaves[j].x() >> 3, L.leaves[j].y() >> 3, L.leaves[j].z() >> 3),
                    int(cells.subCells.size()));
        cells.subCells.push_back(sc);
        if (voxels) cells.voxels.push_back(L.voxelBits[j]);
        quietSubCells += std::size_t(64 - __builtin_popcountll(sc.interesting));
    }
    using skipmask::kQuietBlockAbove;
    using skipmask::kQuietBlockBelow;
    for (const auto& q : L.quiet)
        ia.setValue(Coord(q.first.x() >> 3, q.first.y() >> 3, q.first.z() >> 3),
                    q.second ? kQuietBlockBelow : kQuietBlockAbove);
    for (const auto& q : L.quietRegions)
        cells.index->tree().sparseFill(q.first, q.second ? kQuietBlockBelow : kQuietBlockAbove,
                                       true);
    return quietSubCells;
}

} // namespace

SkipMask::SkipMask(const openvdb::FloatGrid& stencilGrid, Filter f, const Predicate& interesting)
{
    build(stencilGrid, f, interesting, nullptr, false);
}

SkipMask::SkipMask(const openvdb::FloatGrid& stencilGrid, Filter f, const Predicate& interesting,
                   float reference, bool withVoxels)
{
    build(stencilGrid, f, interesting, &reference, withVoxels);
}

void SkipMask::build(const openvdb::FloatGrid& stencilGrid, Filter f, const Predicate& interesting,
                     const float* reference, bool withVoxels)
{
    const auto t0 = std::chrono::steady_clock::now();
    const FloatTree& tree = stencilGrid.tree();
    const double widen = boundsWidening(f);
    const CoordBBox fb = floorBounds(stencilGrid, f);
    mMask = openvdb::BoolGrid::create(false);
    mMask->setName("splinevdb_skip_mask");
    if (fb.empty()) {
        mBuildSeconds = seconds(t0);
        return;
    }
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

    const bool voxels = withVoxels && reference;
    const Builder B{stencilGrid, tree, f, widen, fb, interesting, reference, voxels};
    openvdb::BoolTree& mt = mMask->tree();
    std::size_t evaluated = 0;
    const std::vector<Coord> level1 = B.levelTwo(mt, evaluated);
    tbb::enumerable_thread_specific<Local> locals;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, level1.size(), 1),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          Local& L = locals.local();
                          for (std::size_t i = r.begin(); i != r.end(); ++i)
                              B.levelOne(level1[i], L);
                      });

    openvdb::tree::ValueAccessor<openvdb::BoolTree> acc(mt);
    if (reference) {
        mCells = std::make_shared<skipmask::Cells>();
        mCells->index = openvdb::Int32Grid::create(-1);
        mCells->hasVoxels = voxels;
    }
    for (const Local& L : locals) {
        evaluated += L.evaluated;
        mQuietVoxels += L.quietVoxels;
        if (reference) mQuietSubCells += mergeCells(L, voxels, *mCells);
        for (const Coord& c : L.tiles)
            mt.addTile(2, c, true, true); // tile of a level-2 node, 128^3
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

} // namespace splinevdb
