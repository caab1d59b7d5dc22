// The leaf topology of coefficient grids (full and region builds) and the leaf-index dilations
// the line passes read through.
#include "CoefficientTopology.h"

#include "BoxDilation.h"
#include "LeafRuns.h"

#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cstdint>

namespace splinevdb {
namespace detail {

void addLeaves(openvdb::FloatTree& tree, const std::vector<openvdb::Coord>& cells, float value,
               bool active)
{
    std::vector<LeafT*> made(cells.size(), nullptr);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cells.size(), 256),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i)
                              made[i] = new LeafT(openvdb::Coord(cells[i].x() * kLeafDim,
                                                                 cells[i].y() * kLeafDim,
                                                                 cells[i].z() * kLeafDim),
                                                  value, active);
                      });
    openvdb::tree::ValueAccessor<openvdb::FloatTree> acc(tree);
    for (LeafT* l : made) acc.addLeaf(l);
}

openvdb::FloatGrid::Ptr dilatedTopology(const openvdb::FloatGrid& data, int H)
{
    openvdb::FloatGrid::Ptr out = data.copyWithNewTree();
    out->setTransform(data.transform().copy());
    const float b = data.background();
    auto tile = data.tree().cbeginValueOff();
    tile.setMaxDepth(openvdb::FloatTree::ValueOffCIter::LEAF_DEPTH - 1);
    for (; tile; ++tile) out->tree().addTile(tile.getLevel(), tile.getCoord(), *tile, false);

    std::vector<LeafMask> cells = boxDilatedLeafMasks(data.tree(), H);
    std::vector<LeafMask> idle; // leaves of the data with no active voxel beyond the dilation
    auto less = [](const LeafMask& p, const openvdb::Coord& q) { return p.first < q; };
    for (auto leaf = data.tree().cbeginLeaf(); leaf; ++leaf) {
        const openvdb::Coord o = leaf->origin(), c(o.x() >> 3, o.y() >> 3, o.z() >> 3);
        auto it = std::lower_bound(cells.begin(), cells.end(), c, less);
        if (it == cells.end() || it->first != c)
            idle.emplace_back(c, openvdb::util::NodeMask<3>(false));
    }
    cells.insert(cells.end(), idle.begin(), idle.end());
    std::vector<LeafT*> made(cells.size(), nullptr);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cells.size(), 256),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                              const openvdb::Coord& c = cells[i].first;
                              made[i] = new LeafT(openvdb::Coord(c.x() * kLeafDim, c.y() * kLeafDim,
                                                                 c.z() * kLeafDim),
                                                  b, false);
                              made[i]->setValueMask(cells[i].second);
                          }
                      });
    openvdb::tree::ValueAccessor<openvdb::FloatTree> acc(out->tree());
    for (LeafT* l : made) acc.addLeaf(l);
    return out;
}

namespace {

/// The leaf origins @a region asks for: its leaves with an active voxel, and its active tiles
/// cut into leaf-sized pieces.
std::vector<openvdb::Coord> regionLeafOrigins(const openvdb::MaskGrid& region)
{
    std::vector<openvdb::Coord> want;
    for (auto l = region.tree().cbeginLeaf(); l; ++l)
        if (!l->isEmpty()) want.push_back(l->origin());
    auto t = region.tree().cbeginValueOn();
    t.setMaxDepth(openvdb::MaskTree::ValueOnCIter::LEAF_DEPTH - 1); // tiles only
    for (; t; ++t) {
        openvdb::CoordBBox bb;
        t.getBoundingBox(bb);
        for (int x = bb.min().x(); x <= bb.max().x(); x += kLeafDim)
            for (int y = bb.min().y(); y <= bb.max().y(); y += kLeafDim)
                for (int z = bb.min().z(); z <= bb.max().z(); z += kLeafDim)
                    want.emplace_back(x, y, z);
    }
    return want;
}

} // namespace

openvdb::FloatGrid::Ptr regionTopology(const openvdb::FloatGrid& data,
                                       const openvdb::MaskGrid& region, int H)
{
    openvdb::FloatGrid::Ptr out = data.copyWithNewTree();
    out->setTransform(data.transform().copy());
    const float b = data.background();
    auto tile = data.tree().cbeginValueAll();
    tile.setMaxDepth(openvdb::FloatTree::ValueAllCIter::LEAF_DEPTH - 1);
    for (; tile; ++tile)
        out->tree().addTile(tile.getLevel(), tile.getCoord(), *tile, tile.isValueOn());

    const int R = (H + kLeafDim - 1) / kLeafDim; // neighbour leaves within reach of the halo
    const std::vector<openvdb::Coord> want = regionLeafOrigins(region);
    std::vector<char> near(want.size(), 0);
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, want.size(), 256),
        [&](const tbb::blocked_range<std::size_t>& r) {
            auto acc = data.getConstAccessor();
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                bool any = false;
                for (int a = -R; a <= R && !any; ++a)
                    for (int c = -R; c <= R && !any; ++c)
                        for (int e = -R; e <= R && !any; ++e) {
                            const openvdb::Coord q =
                                want[i].offsetBy(a * kLeafDim, c * kLeafDim, e * kLeafDim);
                            any = acc.probeConstLeaf(q) != nullptr || acc.getValue(q) != b;
                        }
                near[i] = any ? 1 : 0;
            }
        });
    std::vector<openvdb::Coord> make;
    for (std::size_t i = 0; i < want.size(); ++i)
        if (near[i]) make.emplace_back(want[i].x() >> 3, want[i].y() >> 3, want[i].z() >> 3);
    tbb::parallel_sort(make.begin(), make.end());
    make.erase(std::unique(make.begin(), make.end()), make.end());
    addLeaves(out->tree(), make, b, true);
    return out;
}

std::vector<openvdb::Coord> dilatedCells(const std::vector<openvdb::Coord>& outCells, int R,
                                         bool alongY)
{
    // Through a byte per leaf of the bounding box when that is small (a dense scan in sorted
    // order), else by sorting the copies.
    std::vector<openvdb::Coord> cells;
    if (outCells.empty()) return cells;
    const int ry = alongY ? R : 0;
    openvdb::CoordBBox bb;
    for (const openvdb::Coord& c : outCells) bb.expand(c);
    bb.min().offset(0, -ry, -R);
    bb.max().offset(0, ry, R);
    const openvdb::Coord d = bb.dim();
    const std::uint64_t nx = std::uint64_t(d.x()), ny = std::uint64_t(d.y()),
                        nz = std::uint64_t(d.z());
    if (nx * ny * nz <= (std::uint64_t(1) << 24)) {
        std::vector<unsigned char> on(std::size_t(nx * ny * nz), 0);
        for (const openvdb::Coord& c : outCells) {
            const openvdb::Coord l = c - bb.min();
            for (int dy = -ry; dy <= ry; ++dy) {
                unsigned char* row = on.data()
                                     + (std::size_t(l.x()) * ny + std::size_t(l.y() + dy)) * nz
                                     + std::size_t(l.z());
                for (int dz = -R; dz <= R; ++dz) row[dz] = 1;
            }
        }
        for (std::size_t i = 0; i < on.size(); ++i)
            if (on[i])
                cells.emplace_back(bb.min().x() + int(i / (ny * nz)),
                                   bb.min().y() + int((i / nz) % ny), bb.min().z() + int(i % nz));
        return cells;
    }
    cells.reserve(outCells.size() * std::size_t(2 * R + 1) * std::size_t(2 * ry + 1));
    for (const openvdb::Coord& c : outCells)
        for (int dy = -ry; dy <= ry; ++dy)
            for (int dz = -R; dz <= R; ++dz) cells.push_back(c.offsetBy(0, dy, dz));
    tbb::parallel_sort(cells.begin(), cells.end());
    cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
    return cells;
}

} // namespace detail
} // namespace splinevdb
