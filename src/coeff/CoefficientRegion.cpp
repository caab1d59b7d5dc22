// CoefficientRegion.h: the blocks a region build of the coefficients computes, and the fill of the
// blocks it drops.
#include <splinevdb/coeff/CoefficientRegion.h>

#include <openvdb/tools/Morphology.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <limits>
#include <unordered_map>
#include <vector>

namespace splinevdb {

namespace {

/// The stored range (storedRange) of each leaf's box dilated by 2 voxels below and 3 above,
/// the cubic stencil's reach plus one voxel: per leaf, the ranges of its 27 cells (each axis cut
/// into voxels 0-2, 3-5 and 6-7) once, then each box as the union of its own leaf's cells and
/// the neighbours' cells it covers (the last two voxels of the leaf below along an axis, the
/// first three of the one above); a neighbour that is a tile or background adds its value.
/// The same minima and maxima as storedRange (NaNs skipped), at a fraction of its reads.
std::vector<ValueRange>
leafStencilRanges(const openvdb::FloatGrid& grid,
                  const std::vector<const openvdb::FloatTree::LeafNodeType*>& leaves)
{
    using LeafT = openvdb::FloatTree::LeafNodeType;
    constexpr float inf = std::numeric_limits<float>::infinity();
    constexpr int kCell[8] = {0, 0, 0, 1, 1, 1, 2, 2};
    struct Cells {
        float lo[27], hi[27];
    };
    std::vector<Cells> cells(leaves.size());
    std::unordered_map<const LeafT*, std::size_t> index;
    index.reserve(leaves.size());
    for (std::size_t i = 0; i < leaves.size(); ++i) index.emplace(leaves[i], i);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size(), 64),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                              Cells& c = cells[i];
                              std::fill(c.lo, c.lo + 27, inf);
                              std::fill(c.hi, c.hi + 27, -inf);
                              const float* v = leaves[i]->buffer().data();
                              for (int x = 0; x < 8; ++x)
                                  for (int y = 0; y < 8; ++y) {
                                      const float* row = v + (x << 6) + (y << 3);
                                      const int base = 9 * kCell[x] + 3 * kCell[y];
                                      for (int z = 0; z < 8; ++z) {
                                          const int k = base + kCell[z];
                                          // a NaN value leaves the bound as it is
                                          c.lo[k] = std::min(c.lo[k], row[z]);
                                          c.hi[k] = std::max(c.hi[k], row[z]);
                                      }
                                  }
                          }
                      });
    std::vector<ValueRange> out(leaves.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size(), 64),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          auto acc = grid.getConstAccessor();
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                              float lo = inf, hi = -inf;
                              const openvdb::Coord o = leaves[i]->origin();
                              for (int dx = -1; dx <= 1; ++dx)
                                  for (int dy = -1; dy <= 1; ++dy)
                                      for (int dz = -1; dz <= 1; ++dz) {
                                          const openvdb::Coord n =
                                              o.offsetBy(8 * dx, 8 * dy, 8 * dz);
                                          const LeafT* leaf = acc.probeConstLeaf(n);
                                          if (!leaf) {
                                              const float t = acc.getValue(n);
                                              lo = std::min(lo, t);
                                              hi = std::max(hi, t);
                                              continue;
                                          }
                                          const Cells& c = cells[index.at(leaf)];
                                          // cells of the neighbour inside the box, per axis: below
                                          // -> {2}, own -> {0,1,2}, above -> {0}
                                          const int x0 = dx < 0 ? 2 : 0, x1 = dx > 0 ? 0 : 2;
                                          const int y0 = dy < 0 ? 2 : 0, y1 = dy > 0 ? 0 : 2;
                                          const int z0 = dz < 0 ? 2 : 0, z1 = dz > 0 ? 0 : 2;
                                          for (int a = x0; a <= x1; ++a)
                                              for (int b = y0; b <= y1; ++b)
                                                  for (int e = z0; e <= z1; ++e) {
                                                      lo = std::min(lo, c.lo[9 * a + 3 * b + e]);
                                                      hi = std::max(hi, c.hi[9 * a + 3 * b + e]);
                                                  }
                                      }
                              out[i].lo = lo;
                              out[i].hi = hi;
                          }
                      });
    return out;
}

} // namespace

/// Region of interest for the coefficients: the data leaves whose values over the leaf
/// dilated by the cubic stencil (plus one voxel), widened by half their extent, satisfy @a pred,
/// and the data tiles whose value does, dilated by 3 voxels so that every sample of a candidate
/// block reads only computed coefficients. Null when everything can matter (background
/// interesting).
openvdb::MaskGrid::Ptr coefficientRegion(const openvdb::FloatGrid& grid, const ValuePredicate& pred,
                                         std::size_t& candidates)
{
    candidates = 0;
    const float bg = grid.background();
    if (pred(bg, bg)) return nullptr;
    std::vector<const openvdb::FloatTree::LeafNodeType*> leaves;
    leaves.reserve(grid.tree().leafCount());
    for (auto l = grid.tree().cbeginLeaf(); l; ++l) leaves.push_back(l.getLeaf());
    const std::vector<ValueRange> ranges = leafStencilRanges(grid, leaves);
    std::vector<char> keep(leaves.size(), 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size(), 64),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                              const ValueRange& vr = ranges[i];
                              // The interpolating spline overshoots its data near sharp edges (the
                              // coefficients ring): widen the data range by half its extent on
                              // either side before asking the mode.
                              const float h = 0.5f * (vr.hi - vr.lo);
                              keep[i] = pred(vr.lo - h, vr.hi + h) ? 1 : 0;
                          }
                      });
    // Dilated by 3 voxels at leaf granularity: a kept block and its 26 neighbours, a tile's box
    // grown by one block on every side (the boxes are block-aligned: 3 voxels reach the next
    // block). (The leaves come in tree order, so neighbours mostly share the accessor's cached
    // nodes.)
    auto region = openvdb::MaskGrid::create(false);
    {
        auto acc = region->getAccessor();
        for (std::size_t i = 0; i < leaves.size(); ++i) {
            if (!keep[i]) continue;
            ++candidates;
            const openvdb::Coord o = leaves[i]->origin();
            for (int a = -8; a <= 8; a += 8)
                for (int b = -8; b <= 8; b += 8)
                    for (int c = -8; c <= 8; c += 8) {
                        auto* leaf = acc.touchLeaf(o.offsetBy(a, b, c));
                        if (!leaf->isValueMaskOn()) leaf->setValuesOn();
                    }
        }
    }
    auto it = grid.tree().cbeginValueAll();
    it.setMaxDepth(openvdb::FloatTree::ValueAllCIter::LEAF_DEPTH - 1);
    for (; it; ++it) {
        if (!pred(*it, *it)) continue;
        openvdb::CoordBBox bb;
        it.getBoundingBox(bb);
        region->tree().fill(openvdb::CoordBBox(bb.min().offsetBy(-8), bb.max().offsetBy(8)), true,
                            true);
    }
    return region;
}

/// Leaves a build without region computes: the data topology dilated by the halo @a H (box
/// distance).
std::size_t fullBuildLeaves(const openvdb::FloatGrid& grid, int H)
{
    openvdb::MaskGrid full(false);
    full.tree().topologyUnion(grid.tree());
    openvdb::tools::dilateActiveValues(full.tree(), H, openvdb::tools::NN_FACE_EDGE_VERTEX,
                                       openvdb::tools::EXPAND_TILES);
    return full.tree().leafCount();
}

/// Makes the coefficient leaves that a region build dropped read as the data there (a
/// copy of the data leaf, or the data's constant tile value) instead of the background,
/// so that the skip mask and the reconstruction see no false crossings at the region's
/// edge: a convex combination of data values outside the region stays in a range
/// the mode cannot see. Returns the number of leaves so replaced.
std::size_t fillDroppedLeaves(openvdb::FloatGrid& coeff, const openvdb::FloatGrid& data)
{
    using Int1 = openvdb::FloatTree::RootNodeType::ChildNodeType::ChildNodeType;
    std::vector<Int1*> nodes;
    coeff.tree().getNodes(nodes);
    auto dacc = data.getConstAccessor();
    std::vector<const openvdb::FloatTree::LeafNodeType*> copies;
    std::size_t replaced = 0;
    for (Int1* n : nodes) {
        for (auto t = n->beginValueAll(); t; ++t) {
            const openvdb::Coord o = t.getCoord();
            if (const auto* dl = dacc.probeConstLeaf(o)) {
                copies.push_back(dl);
                ++replaced;
            } else {
                const float v = dacc.getValue(o);
                if (*t != v) {
                    t.setValue(v);
                    ++replaced;
                }
            }
        }
    }
    auto cacc = coeff.getAccessor();
    for (const auto* dl : copies) {
        auto* leaf = cacc.touchLeaf(dl->origin());
        leaf->buffer() = dl->buffer();
        leaf->setValuesOff();
    }
    return replaced;
}

} // namespace splinevdb
