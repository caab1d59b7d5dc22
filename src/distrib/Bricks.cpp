#include <splinevdb/distrib/Bricks.h>
#include <splinevdb/coeff/Prefilter.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/util/Error.h>

#include <algorithm>
#include <cstdlib>
#include <functional>
#include <limits>

namespace splinevdb {

namespace {
constexpr int kBlock = 8;
constexpr int kFar = 1 << 30; // "infinitely far" face of an owned region, in voxels
} // namespace

std::vector<BlockCount> activeBlockCounts(const openvdb::FloatGrid& grid,
                                          const openvdb::CoordBBox& within)
{
    std::vector<BlockCount> out;
    const openvdb::CoordBBox blocks = blockAligned(within);
    if (blocks.empty()) return out;
    for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf) {
        if (!blocks.isInside(leaf->origin())) continue;
        const std::uint64_t n = leaf->onVoxelCount();
        if (n) out.push_back({leaf->origin(), n});
    }
    // Active tiles: every 8^3 block of theirs (clipped to the box) counts whole.
    auto it = grid.tree().cbeginValueOn();
    it.setMaxDepth(openvdb::FloatTree::ValueOnCIter::LEAF_DEPTH - 1);
    for (; it; ++it) {
        openvdb::CoordBBox bb;
        it.getBoundingBox(bb);
        bb.intersect(blocks);
        if (bb.empty()) continue;
        for (int x = bb.min().x() & ~(kBlock - 1); x <= bb.max().x(); x += kBlock)
            for (int y = bb.min().y() & ~(kBlock - 1); y <= bb.max().y(); y += kBlock)
                for (int z = bb.min().z() & ~(kBlock - 1); z <= bb.max().z(); z += kBlock) {
                    const openvdb::Coord o(x, y, z);
                    out.push_back({o, std::uint64_t(kBlock * kBlock * kBlock)});
                }
    }
    std::sort(out.begin(), out.end(),
              [](const BlockCount& a, const BlockCount& b) { return a.origin < b.origin; });
    return out;
}

openvdb::CoordBBox blockAligned(const openvdb::CoordBBox& box)
{
    if (box.empty()) return openvdb::CoordBBox();
    const openvdb::Coord lo(box.min().x() & ~(kBlock - 1), box.min().y() & ~(kBlock - 1),
                            box.min().z() & ~(kBlock - 1));
    const openvdb::Coord hi((box.max().x() & ~(kBlock - 1)) + kBlock - 1,
                            (box.max().y() & ~(kBlock - 1)) + kBlock - 1,
                            (box.max().z() & ~(kBlock - 1)) + kBlock - 1);
    return openvdb::CoordBBox(lo, hi);
}

std::vector<openvdb::CoordBBox> splitBricks(const std::vector<BlockCount>& blocks,
                                            const openvdb::CoordBBox& activeBox, int n)
{
    if (n < 1)
        throw Error("splitBricks: the number of bricks must be at least 1 (got " + std::to_string(n)
                    + ")");
    std::vector<openvdb::CoordBBox> out(static_cast<std::size_t>(n));
    const openvdb::CoordBBox all = blockAligned(activeBox);
    if (all.empty()) return out;
    std::vector<BlockCount> inside;
    for (const BlockCount& b : blocks)
        if (all.isInside(b.origin)) inside.push_back(b);

    std::function<void(const openvdb::CoordBBox&, int, int, std::vector<BlockCount>&)> split =
        [&](const openvdb::CoordBBox& box, int r0, int r1, std::vector<BlockCount>& mine) {
            const int ranks = r1 - r0;
            const openvdb::Coord dim = box.dim();
            int axis = -1;
            for (int a = 0; a < 3; ++a)
                if (dim[a] > kBlock && (axis < 0 || dim[a] > dim[axis])) axis = a;
            if (ranks == 1 || axis < 0) {
                out[std::size_t(r0)] = box; // the other ranks (if any) keep an empty box
                return;
            }
            const int below = ranks / 2;
            std::uint64_t total = 0;
            for (const BlockCount& b : mine) total += b.voxels;
            // Active voxels per block plane along the axis.
            const int planes = dim[axis] / kBlock;
            std::vector<std::uint64_t> perPlane(std::size_t(planes), 0);
            for (const BlockCount& b : mine)
                perPlane[std::size_t((b.origin[axis] - box.min()[axis]) / kBlock)] += b.voxels;
            // Cut before plane c (1..planes-1): the share below closest to below/ranks; without
            // active voxels, the middle.
            int best = planes / 2;
            if (total > 0) {
                const double target = double(total) * double(below) / double(ranks);
                double bestErr = std::numeric_limits<double>::infinity();
                std::uint64_t acc = perPlane[0];
                for (int c = 1; c < planes; ++c) {
                    const double err = std::abs(double(acc) - target);
                    if (err < bestErr) {
                        bestErr = err;
                        best = c;
                    }
                    acc += perPlane[std::size_t(c)];
                }
            }
            const int cut = box.min()[axis] + best * kBlock;
            openvdb::CoordBBox lo = box, hi = box;
            lo.max()[axis] = cut - 1;
            hi.min()[axis] = cut;
            std::vector<BlockCount> mLo, mHi;
            for (const BlockCount& b : mine) (b.origin[axis] < cut ? mLo : mHi).push_back(b);
            mine.clear();
            mine.shrink_to_fit();
            split(lo, r0, r0 + below, mLo);
            split(hi, r0 + below, r1, mHi);
        };
    split(all, 0, n, inside);
    return out;
}

OwnedRegion ownedRegion(const openvdb::CoordBBox& brick, const openvdb::CoordBBox& activeBox)
{
    OwnedRegion r;
    if (brick.empty()) return r;
    const openvdb::CoordBBox all = blockAligned(activeBox);
    const double inf = std::numeric_limits<double>::infinity();
    r.voxels = brick;
    for (int a = 0; a < 3; ++a) {
        if (brick.min()[a] <= all.min()[a]) {
            r.voxels.min()[a] = -kFar;
            r.min[a] = -inf;
        } else {
            r.min[a] = double(brick.min()[a]);
        }
        if (brick.max()[a] >= all.max()[a]) {
            r.voxels.max()[a] = kFar;
            r.max[a] = inf;
        } else {
            r.max[a] = double(brick.max()[a]) + 1.0;
        }
    }
    return r;
}

int brickHalo(double relTolerance, Filter f, Gradient g)
{
    const int coeff = needsCoefficients(f) ? coefficientHalo(relTolerance) : 0;
    const auto s = stencilSupport(f, g);
    const int stencil =
        std::max(std::abs(s.first), std::abs(s.second)) + (f == Filter::Nearest ? 1 : 0);
    // + 1: iso evaluates the lattice point after a brick's last one (less than a voxel outside).
    return std::max(coeff + stencil + 1, kBlock + stencil + 2);
}

openvdb::CoordBBox haloBox(const openvdb::CoordBBox& brick, int halo)
{
    if (brick.empty()) return brick;
    openvdb::CoordBBox b = brick;
    b.expand(halo);
    return b;
}

openvdb::FloatGrid::Ptr buildBrickCoefficients(const openvdb::FloatGrid& data,
                                               const openvdb::CoordBBox& brick, int halo,
                                               const CoefficientOptions& opt)
{
    openvdb::FloatGrid::Ptr local = data.deepCopy();
    const openvdb::CoordBBox box = haloBox(brick, halo);
    if (box.empty())
        local->tree().clear();
    else
        local->tree().clip(box);
    return buildCoefficients(*local, opt);
}

openvdb::CoordBBox stencilNodeBox(const openvdb::FloatGrid& stencilGrid,
                                  const openvdb::CoordBBox& owned)
{
    openvdb::CoordBBox nodes;
    if (owned.empty()) return nodes;
    const openvdb::FloatTree& tree = stencilGrid.tree();
    const float bg = tree.background();
    for (auto l = tree.cbeginLeaf(); l; ++l)
        if (owned.isInside(l->origin())) nodes.expand(l->getNodeBoundingBox());
    auto it = tree.cbeginValueAll();
    it.setMaxDepth(openvdb::FloatTree::ValueAllCIter::LEAF_DEPTH - 1);
    for (; it; ++it) {
        if (*it == bg) continue;
        openvdb::CoordBBox bb;
        it.getBoundingBox(bb);
        bb.intersect(owned);
        if (!bb.empty()) nodes.expand(bb);
    }
    return nodes;
}

openvdb::CoordBBox candidateBoxWithin(const SkipMask& plainMask, const openvdb::CoordBBox& owned)
{
    openvdb::CoordBBox box;
    if (owned.empty()) return box;
    const openvdb::BoolTree& tree = plainMask.mask()->tree();
    for (auto l = tree.cbeginLeaf(); l; ++l)
        if (owned.isInside(l->origin()) && l->onVoxelCount() > 0) {
            openvdb::CoordBBox bb;
            l->evalActiveBoundingBox(bb, false);
            box.expand(bb);
        }
    auto it = tree.cbeginValueOn();
    it.setMaxDepth(openvdb::BoolTree::ValueOnCIter::LEAF_DEPTH - 1);
    for (; it; ++it) {
        openvdb::CoordBBox bb;
        it.getBoundingBox(bb);
        bb.intersect(owned);
        if (!bb.empty()) box.expand(bb);
    }
    return box;
}

openvdb::CoordBBox latticeBoxFromNodes(const openvdb::CoordBBox& nodes, Filter f)
{
    if (nodes.empty()) return openvdb::CoordBBox();
    // The marcher's value stencil: the filter's, one voxel wider for Nearest.
    auto s = stencilSupport(f, Gradient::None);
    if (f == Filter::Nearest) {
        s.first -= 1;
        s.second += 1;
    }
    return openvdb::CoordBBox(nodes.min().offsetBy(-s.second), nodes.max().offsetBy(-s.first + 1));
}

} // namespace splinevdb
