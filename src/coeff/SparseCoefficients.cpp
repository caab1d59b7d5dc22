// Sparse interpolating B-spline coefficients (docs/bspline.md §3).
//
// The coefficient field c of a grid's field f (background b) on the infinite
// lattice is c = b + T(f - b), T the separable direct B-spline transform. Its
// impulse response decays as sqrt(3)|z|^k, so a coefficient depends on the
// data within H voxels only, to within the tolerance. The transform runs as
// three line passes (x, y, z) over runs of consecutive leaves: each line is
// filtered by the exact constant-extension recursion through its run and H
// voxels of field beyond either end, so every output reads at least H voxels
// of the field on each side along each axis (the truncation the tolerance
// allows), and nothing is filtered twice. A full build's lines run through all
// of the data, so there the result is the global transform up to float rounding.
#include <splinevdb/coeff/Prefilter.h>
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/util/Error.h>

#include "LineFilter.h"
#include "BoxDilation.h"

#include <openvdb/tree/LeafManager.h>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <limits>
#include <cmath>
#include <sstream>
#include <type_traits>
#include <vector>

namespace splinevdb {

std::string coefficientGridName(const std::string& source) { return source + "_bspline_coeff"; }

namespace {

struct RangeScan {
    double maxDev = 0.0;
    bool finite = true;
    openvdb::Coord firstBad{0};
};

RangeScan scanValues(const openvdb::FloatGrid& grid)
{
    const float b = grid.background();
    openvdb::tree::LeafManager<const openvdb::FloatTree> leaves(grid.tree());
    RangeScan r = tbb::parallel_reduce(
        leaves.leafRange(), RangeScan(),
        [&](const auto& range, RangeScan acc) {
            for (auto leaf = range.begin(); leaf; ++leaf) {
                const float* v = leaf->buffer().data();
                for (openvdb::Index i = 0; i < openvdb::FloatTree::LeafNodeType::SIZE; ++i) {
                    if (!std::isfinite(v[i])) {
                        if (acc.finite) { acc.finite = false; acc.firstBad = leaf->offsetToGlobalCoord(i); }
                        continue;
                    }
                    acc.maxDev = std::max(acc.maxDev, std::abs(double(v[i]) - b));
                }
            }
            return acc;
        },
        [](RangeScan a, const RangeScan& c) {
            a.maxDev = std::max(a.maxDev, c.maxDev);
            if (a.finite && !c.finite) { a.finite = false; a.firstBad = c.firstBad; }
            return a;
        });
    // tiles (root and internal nodes), active or not
    auto it = grid.tree().cbeginValueAll();
    it.setMaxDepth(openvdb::FloatTree::ValueAllCIter::LEAF_DEPTH - 1);
    for (; it; ++it) {
        const float v = *it;
        if (!std::isfinite(v)) {
            if (r.finite) { r.finite = false; r.firstBad = it.getCoord(); }
            continue;
        }
        r.maxDev = std::max(r.maxDev, std::abs(double(v) - b));
    }
    if (!std::isfinite(b)) { r.finite = false; }
    return r;
}

std::string coordString(const openvdb::Coord& c)
{
    std::ostringstream s;
    s << "(" << c.x() << ", " << c.y() << ", " << c.z() << ")";
    return s.str();
}

} // namespace

namespace {

using LeafT = openvdb::FloatTree::LeafNodeType;
constexpr int kLeafDim = int(LeafT::DIM); // 8

/// A maximal run of consecutive leaves along one axis: the column (u, v) holds the other two
/// leaf indices (in axis order), the run covers leaf indices a0..a1 along the axis.
struct Run {
    int u, v, a0, a1;
};

/// Leaf origin of leaf index @a a along @a axis in column (u, v).
inline openvdb::Coord leafOrigin(int axis, int u, int v, int a)
{
    int c[3];
    c[axis] = a;
    c[axis == 0 ? 1 : 0] = u;
    c[axis == 2 ? 1 : 2] = v;
    return openvdb::Coord(c[0] * kLeafDim, c[1] * kLeafDim, c[2] * kLeafDim);
}

/// Runs along @a axis of a set of leaf indices (duplicates allowed), grouped by column:
/// columns[i] .. columns[i+1] index the runs of one column. Columns come sorted by (v, u):
/// for the x and y axes, v is z, so the runs of one z slab are consecutive.
void runsAlong(std::vector<openvdb::Coord> cells, int axis, std::vector<Run>& runs, std::vector<std::size_t>& columns)
{
    const int ua = axis == 0 ? 1 : 0, va = axis == 2 ? 1 : 2;
    tbb::parallel_sort(cells.begin(), cells.end(), [&](const openvdb::Coord& p, const openvdb::Coord& q) {
        if (p[va] != q[va]) return p[va] < q[va];
        if (p[ua] != q[ua]) return p[ua] < q[ua];
        return p[axis] < q[axis];
    });
    cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
    runs.clear();
    columns.clear();
    for (std::size_t i = 0; i < cells.size(); ++i) {
        const openvdb::Coord& c = cells[i];
        const bool sameColumn = !runs.empty() && runs.back().u == c[ua] && runs.back().v == c[va];
        if (sameColumn && runs.back().a1 + 1 == c[axis]) { runs.back().a1 = c[axis]; continue; }
        if (!sameColumn) columns.push_back(runs.size());
        runs.push_back(Run{c[ua], c[va], c[axis], c[axis]});
    }
    columns.push_back(runs.size());
}

/// Moves the plane at position @a p (0..7) along @a axis of a leaf buffer to or from 64 line
/// values, line[l] for the 64 lines of a leaf: along x l = y*8 + z, along y l = x*8 + z, along
/// z l = x*8 + y. From the leaf into @a line, or (ToLeaf) from @a line into the leaf.
template <bool ToLeaf>
inline void movePlane(int axis, int p, std::conditional_t<ToLeaf, float*, const float*> leaf,
                      std::conditional_t<ToLeaf, const float*, float*> line)
{
    auto move = [&](int leafAt, int lineAt, int count) {
        if constexpr (ToLeaf) std::memcpy(leaf + leafAt, line + lineAt, sizeof(float) * std::size_t(count));
        else std::memcpy(line + lineAt, leaf + leafAt, sizeof(float) * std::size_t(count));
    };
    switch (axis) {
    case 0: move(p << 6, 0, 64); break;
    case 1: for (int hi = 0; hi < 8; ++hi) move((hi << 6) | (p << 3), hi * 8, 8); break;
    default: for (int l = 0; l < 64; ++l) move((l << 3) | p, l, 1); break;
    }
}

/// Copies the 64 lines through the leaves of a run (and @a H voxels either side) into
/// buf[k*64 + l], k = 0 .. 8*(a1-a0+1) + 2H - 1 along the axis. @a leafData(origin, tile)
/// returns a leaf's buffer, or null and the constant value there in @a tile.
template <typename SourceT>
void gatherRun(const SourceT& leafData, int axis, const Run& r, int H, float* buf)
{
    const int start = r.a0 * kLeafDim - H, end = (r.a1 + 1) * kLeafDim + H;
    int leafIdx = std::numeric_limits<int>::min();
    const float* data = nullptr;
    float tile = 0.0f;
    for (int x = start; x < end; ++x) {
        const int li = x >> 3; // floor division (arithmetic shift)
        if (li != leafIdx) {
            leafIdx = li;
            data = leafData(leafOrigin(axis, r.u, r.v, li), tile);
        }
        float* dst = buf + std::size_t(x - start) * 64;
        if (data) movePlane<false>(axis, x & 7, data, dst);
        else std::fill(dst, dst + 64, tile);
    }
}

/// Writes the centre of a filtered run (its own leaves, not the halos) from buf into the
/// buffers @a leafOut(origin) returns; false if a written value is not finite (when checked).
template <typename DestT>
bool scatterRun(const DestT& leafOut, int axis, const Run& r, int H, const float* buf, bool checkFinite)
{
    bool ok = true;
    for (int a = r.a0; a <= r.a1; ++a) {
        float* out = leafOut(leafOrigin(axis, r.u, r.v, a));
        for (int p = 0; p < kLeafDim; ++p) {
            const float* s = buf + std::size_t((a - r.a0) * kLeafDim + p + H) * 64;
            movePlane<true>(axis, p, out, s);
            if (checkFinite)
                for (int l = 0; l < 64; ++l) ok &= std::isfinite(s[l]);
        }
    }
    return ok;
}

/// Leaves made in parallel (their buffers are first touched there, not in one thread), linked
/// into @a tree serially; each replaces a tile there. Cells are leaf indices.
void addLeaves(openvdb::FloatTree& tree, const std::vector<openvdb::Coord>& cells, float value, bool active)
{
    std::vector<LeafT*> made(cells.size(), nullptr);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cells.size(), 256), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i)
            made[i] = new LeafT(openvdb::Coord(cells[i].x() * kLeafDim, cells[i].y() * kLeafDim, cells[i].z() * kLeafDim),
                                value, active);
    });
    openvdb::tree::ValueAccessor<openvdb::FloatTree> acc(tree);
    for (LeafT* l : made) acc.addLeaf(l);
}

/// The output topology of a full build: @a data's inactive tiles, its leaves, and its active
/// voxels (active tiles voxelized) dilated by @a H in box distance, as leaves whose value masks
/// are that set. Leaf values are left at the background: the passes overwrite every one.
openvdb::FloatGrid::Ptr dilatedTopology(const openvdb::FloatGrid& data, int H)
{
    openvdb::FloatGrid::Ptr out = data.copyWithNewTree();
    out->setTransform(data.transform().copy());
    const float b = data.background();
    auto tile = data.tree().cbeginValueOff();
    tile.setMaxDepth(openvdb::FloatTree::ValueOffCIter::LEAF_DEPTH - 1);
    for (; tile; ++tile) out->tree().addTile(tile.getLevel(), tile.getCoord(), *tile, false);

    std::vector<detail::LeafMask> cells = detail::boxDilatedLeafMasks(data.tree(), H);
    std::vector<detail::LeafMask> idle; // leaves of the data with no active voxel beyond the dilation
    auto less = [](const detail::LeafMask& p, const openvdb::Coord& q) { return p.first < q; };
    for (auto leaf = data.tree().cbeginLeaf(); leaf; ++leaf) {
        const openvdb::Coord o = leaf->origin(), c(o.x() >> 3, o.y() >> 3, o.z() >> 3);
        auto it = std::lower_bound(cells.begin(), cells.end(), c, less);
        if (it == cells.end() || it->first != c) idle.emplace_back(c, openvdb::util::NodeMask<3>(false));
    }
    cells.insert(cells.end(), idle.begin(), idle.end());
    std::vector<LeafT*> made(cells.size(), nullptr);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cells.size(), 256), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const openvdb::Coord& c = cells[i].first;
            made[i] = new LeafT(openvdb::Coord(c.x() * kLeafDim, c.y() * kLeafDim, c.z() * kLeafDim), b, false);
            made[i]->setValueMask(cells[i].second);
        }
    });
    openvdb::tree::ValueAccessor<openvdb::FloatTree> acc(out->tree());
    for (LeafT* l : made) acc.addLeaf(l);
    return out;
}

/// The output topology of a region build: @a data's tiles, and every leaf of @a region (a leaf
/// with an active voxel, or a leaf-sized piece of an active tile) that has data within @a H
/// voxels (a data leaf, or a value other than the background, within ceil(H/8) leaves), all of
/// its voxels active. Leaf values are left at the background: the passes overwrite every one.
openvdb::FloatGrid::Ptr regionTopology(const openvdb::FloatGrid& data, const openvdb::MaskGrid& region, int H)
{
    openvdb::FloatGrid::Ptr out = data.copyWithNewTree();
    out->setTransform(data.transform().copy());
    const float b = data.background();
    auto tile = data.tree().cbeginValueAll();
    tile.setMaxDepth(openvdb::FloatTree::ValueAllCIter::LEAF_DEPTH - 1);
    for (; tile; ++tile) out->tree().addTile(tile.getLevel(), tile.getCoord(), *tile, tile.isValueOn());

    const int R = (H + kLeafDim - 1) / kLeafDim; // neighbour leaves within reach of the halo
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
                for (int z = bb.min().z(); z <= bb.max().z(); z += kLeafDim) want.emplace_back(x, y, z);
    }
    std::vector<char> near(want.size(), 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, want.size(), 256), [&](const tbb::blocked_range<std::size_t>& r) {
        auto acc = data.getConstAccessor();
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            bool any = false;
            for (int a = -R; a <= R && !any; ++a)
                for (int c = -R; c <= R && !any; ++c)
                    for (int e = -R; e <= R && !any; ++e) {
                        const openvdb::Coord q = want[i].offsetBy(a * kLeafDim, c * kLeafDim, e * kLeafDim);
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

} // namespace

double dataRange(const openvdb::FloatGrid& grid) { return scanValues(grid).maxDev; }

openvdb::FloatGrid::Ptr buildCoefficients(const openvdb::FloatGrid& data, const CoefficientOptions& opt,
                                          openvdb::util::NullInterrupter* interrupter)
{
    const RangeScan scan = scanValues(data);
    if (!scan.finite)
        throw Error("grid '" + data.getName() + "' holds a non-finite value (first at voxel "
                    + coordString(scan.firstBad) + ", or a non-finite background): B-spline coefficients "
                    "need finite data; convert with --nan zero|background");
    if (!(opt.relTolerance > 0.0) && opt.halo <= 0)
        throw Error("coefficient tolerance must be > 0 (got " + std::to_string(opt.relTolerance) + ")");
    const int H = opt.halo > 0 ? opt.halo : coefficientHalo(opt.relTolerance);
    const float b = data.background();

    if (interrupter) interrupter->start("B-spline coefficients");
    // Topology: the data's, with its active voxels dilated by H (box distance). With a region of
    // interest only the region's leaves that have data within H are made (all voxels active): the
    // coefficients elsewhere are never read, so the whole data is not dilated.
    openvdb::FloatGrid::Ptr out;
    if (!opt.region) {
        out = dilatedTopology(data, H);
    } else {
        out = regionTopology(data, *opt.region, H);
    }
    out->setName(coefficientGridName(data.getName()));
    out->setGridClass(openvdb::GRID_UNKNOWN);

    PrefilterOptions lineOpt;
    lineOpt.boundary = Boundary::Constant;
    lineOpt.background = b;

    // The separable transform by runs of leaves: x, then y, then z. Each pass filters 64 lines
    // side by side through a run of consecutive leaves and H voxels beyond either end (the
    // constant-extension recursion on that segment). The z pass writes the output leaves O; it
    // reads the xy-filtered field within H along z of them: on O dilated by R = ceil(H/8) leaves
    // along z (Sz). The y pass makes that and reads the x-filtered field on Sz dilated by R
    // along y (Syz), which the x pass makes from the data. Work per output voxel is a few line
    // steps per pass instead of the (8+2H)^3 / 512 of a block per leaf.
    //
    // The x and y passes stay within a z slab of leaves: they run slab by slab, the x-filtered
    // slab in a scratch store of the thread, and the y pass writes the xy-filtered field into
    // the output leaves (O) and a side tree (Sz minus O). The z pass then works in place on the
    // output. Memory beyond the output: Sz minus O, and a slab per thread.
    std::vector<openvdb::Coord> outCells;
    for (auto leaf = out->tree().cbeginLeaf(); leaf; ++leaf) {
        const openvdb::Coord o = leaf->origin();
        outCells.emplace_back(o.x() >> 3, o.y() >> 3, o.z() >> 3);
    }
    std::sort(outCells.begin(), outCells.end());
    const int R = (H + kLeafDim - 1) / kLeafDim;
    // outCells dilated by R along z (and y), sorted: through a byte per leaf of their bounding box
    // when that is small (a dense scan in sorted order), else by sorting the copies.
    auto dilated = [&](bool alongY) {
        std::vector<openvdb::Coord> cells;
        if (outCells.empty()) return cells;
        const int ry = alongY ? R : 0;
        openvdb::CoordBBox bb;
        for (const openvdb::Coord& c : outCells) bb.expand(c);
        bb.min().offset(0, -ry, -R);
        bb.max().offset(0, ry, R);
        const openvdb::Coord d = bb.dim();
        const std::uint64_t nx = std::uint64_t(d.x()), ny = std::uint64_t(d.y()), nz = std::uint64_t(d.z());
        if (nx * ny * nz <= (std::uint64_t(1) << 24)) {
            std::vector<unsigned char> on(std::size_t(nx * ny * nz), 0);
            for (const openvdb::Coord& c : outCells) {
                const openvdb::Coord l = c - bb.min();
                for (int dy = -ry; dy <= ry; ++dy) {
                    unsigned char* row = on.data() + (std::size_t(l.x()) * ny + std::size_t(l.y() + dy)) * nz + std::size_t(l.z());
                    for (int dz = -R; dz <= R; ++dz) row[dz] = 1;
                }
            }
            for (std::size_t i = 0; i < on.size(); ++i)
                if (on[i])
                    cells.emplace_back(bb.min().x() + int(i / (ny * nz)), bb.min().y() + int((i / nz) % ny),
                                       bb.min().z() + int(i % nz));
            return cells;
        }
        cells.reserve(outCells.size() * std::size_t(2 * R + 1) * std::size_t(2 * ry + 1));
        for (const openvdb::Coord& c : outCells)
            for (int dy = -ry; dy <= ry; ++dy)
                for (int dz = -R; dz <= R; ++dz) cells.push_back(c.offsetBy(0, dy, dz));
        tbb::parallel_sort(cells.begin(), cells.end());
        cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
        return cells;
    };
    const std::vector<openvdb::Coord> syz = dilated(true), sz = dilated(false);
    openvdb::FloatTree side(b);
    {
        std::vector<openvdb::Coord> extra;
        std::set_difference(sz.begin(), sz.end(), outCells.begin(), outCells.end(), std::back_inserter(extra));
        addLeaves(side, extra, b, false);
    }

    struct Scratch {
        std::vector<float> buf, slab;
        std::vector<openvdb::Coord> slabCells; // (y, x) of the slab's leaves, sorted
        std::vector<double> run = std::vector<double>(64), prev = std::vector<double>(64);
        std::vector<std::size_t> offsets;
    };
    tbb::enumerable_thread_specific<Scratch> scratch;
    std::atomic<std::size_t> done{0};
    std::atomic<bool> cancelled{false}, finite{true};
    std::vector<Run> runs[3];
    std::vector<std::size_t> cols[3];
    runsAlong(syz, 0, runs[0], cols[0]);
    runsAlong(sz, 1, runs[1], cols[1]);
    runsAlong(outCells, 2, runs[2], cols[2]);
    const std::size_t totalColumns = cols[0].size() + cols[1].size() + cols[2].size() - 3;
    auto progress = [&](std::size_t columns) {
        const std::size_t n = done += columns;
        if (interrupter && interrupter->wasInterrupted(int(100 * n / std::max<std::size_t>(1, totalColumns))))
            cancelled = true;
    };

    // Filters the columns [c0, c1) of a pass: every run of a column is read before any is written.
    auto filterColumns = [&](Scratch& s, int axis, std::size_t c0, std::size_t c1, const auto& source, const auto& dest,
                             bool checkFinite) {
        const std::vector<Run>& rs = runs[axis];
        const std::vector<std::size_t>& cs = cols[axis];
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
                detail::filterLines(line, n, 64, 64, lineOpt, s.run.data(), s.prev.data(), std::size_t(H));
            }
            for (std::size_t i = cs[c]; i < cs[c + 1]; ++i)
                ok &= scatterRun(dest, axis, rs[i], H, s.buf.data() + s.offsets[i - cs[c]], checkFinite);
        }
        return ok;
    };

    // Slabs: ranges of x-pass and y-pass columns with the same z (columns are sorted by z first).
    struct Slab { std::size_t x0, x1, y0, y1; };
    std::vector<Slab> slabs;
    {
        std::size_t cx = 0, cy = 0;
        const std::size_t nx = cols[0].size() - 1, ny = cols[1].size() - 1;
        while (cx < nx || cy < ny) {
            const int zx = cx < nx ? runs[0][cols[0][cx]].v : std::numeric_limits<int>::max();
            const int zy = cy < ny ? runs[1][cols[1][cy]].v : std::numeric_limits<int>::max();
            const int z = std::min(zx, zy);
            Slab sl{cx, cx, cy, cy};
            while (sl.x1 < nx && runs[0][cols[0][sl.x1]].v == z) ++sl.x1;
            while (sl.y1 < ny && runs[1][cols[1][sl.y1]].v == z) ++sl.y1;
            cx = sl.x1;
            cy = sl.y1;
            slabs.push_back(sl);
        }
    }

    const openvdb::FloatTree& outTree = out->tree();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, slabs.size(), 1), [&](const tbb::blocked_range<std::size_t>& range) {
        Scratch& s = scratch.local();
        openvdb::tree::ValueAccessor<const openvdb::FloatTree> dacc(data.tree());
        openvdb::tree::ValueAccessor<openvdb::FloatTree> oacc(out->tree()), sacc(side);
        for (std::size_t si = range.begin(); si != range.end() && !cancelled; ++si) {
            const Slab& sl = slabs[si];
            // the slab's x-pass leaves, in (y, x) order (the x runs come sorted so)
            s.slabCells.clear();
            for (std::size_t c = sl.x0; c < sl.x1; ++c)
                for (std::size_t i = cols[0][c]; i < cols[0][c + 1]; ++i)
                    for (int a = runs[0][i].a0; a <= runs[0][i].a1; ++a) s.slabCells.emplace_back(a, runs[0][i].u, 0);
            if (s.slab.size() < s.slabCells.size() * 512) s.slab.resize(s.slabCells.size() * 512);
            auto slot = [&](const openvdb::Coord& o) -> float* { // o: leaf origin in the slab
                const openvdb::Coord key(o.x() >> 3, o.y() >> 3, 0);
                auto it = std::lower_bound(s.slabCells.begin(), s.slabCells.end(), key, [](const openvdb::Coord& p, const openvdb::Coord& q) {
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
            if (!ok) finite = false;
            progress((sl.x1 - sl.x0) + (sl.y1 - sl.y0));
        }
    });
    if (!cancelled)
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cols[2].size() - 1, 4), [&](const tbb::blocked_range<std::size_t>& range) {
            if (cancelled) return;
            Scratch& s = scratch.local();
            openvdb::tree::ValueAccessor<const openvdb::FloatTree> oc(outTree), sc(side);
            openvdb::tree::ValueAccessor<openvdb::FloatTree> oacc(out->tree());
            auto fromXY = [&](const openvdb::Coord& o, float& tile) -> const float* {
                if (const LeafT* l = oc.probeConstLeaf(o)) return l->buffer().data();
                if (const LeafT* l = sc.probeConstLeaf(o)) return l->buffer().data();
                tile = oc.getValue(o);
                return nullptr;
            };
            auto toOut = [&](const openvdb::Coord& o) { return oacc.probeLeaf(o)->buffer().data(); };
            if (!filterColumns(s, 2, range.begin(), range.end(), fromXY, toOut, true)) finite = false;
            progress(range.size());
        });
    if (interrupter) interrupter->end();
    if (cancelled) throw Error("B-spline coefficient computation was cancelled");
    if (!finite)
        throw Error("B-spline coefficients of grid '" + data.getName() + "' overflowed float (|f - background| "
                    "must stay below about FLT_MAX/27)");

    out->insertMeta(coeffmeta::kSource, openvdb::StringMetadata(data.getName()));
    out->insertMeta(coeffmeta::kKind, openvdb::StringMetadata("bspline-interp"));
    out->insertMeta(coeffmeta::kTolerance, openvdb::DoubleMetadata(opt.halo > 0 ? 0.0 : opt.relTolerance));
    out->insertMeta(coeffmeta::kHalo, openvdb::Int32Metadata(H));
    out->insertMeta(coeffmeta::kRange, openvdb::DoubleMetadata(scan.maxDev));
    if (opt.region) out->insertMeta(coeffmeta::kPartial, openvdb::BoolMetadata(true));
    return out;
}

bool coefficientInfo(const openvdb::GridBase& grid, CoefficientInfo& info)
{
    const auto src = grid.getMetadata<openvdb::StringMetadata>(coeffmeta::kSource);
    const auto kind = grid.getMetadata<openvdb::StringMetadata>(coeffmeta::kKind);
    if (!src || !kind) return false;
    info.sourceGrid = src->value();
    info.kind = kind->value();
    if (auto t = grid.getMetadata<openvdb::DoubleMetadata>(coeffmeta::kTolerance)) info.relTolerance = t->value();
    if (auto h = grid.getMetadata<openvdb::Int32Metadata>(coeffmeta::kHalo)) info.halo = h->value();
    if (auto r = grid.getMetadata<openvdb::DoubleMetadata>(coeffmeta::kRange)) info.dataRange = r->value();
    if (auto q = grid.getMetadata<openvdb::BoolMetadata>(coeffmeta::kPartial)) info.partial = q->value();
    return true;
}

openvdb::FloatGrid::Ptr findCoefficients(const openvdb::GridPtrVec& grids, const std::string& sourceName,
                                         double maxRelTolerance)
{
    for (const auto& g : grids) {
        CoefficientInfo info;
        if (!g || !coefficientInfo(*g, info)) continue;
        if (info.sourceGrid != sourceName || info.kind != "bspline-interp" || info.partial) continue;
        const double achieved = info.relTolerance > 0.0 ? info.relTolerance : 21.3 * std::pow(-kBSplinePole, info.halo);
        if (achieved > maxRelTolerance * (1.0 + 1e-12)) continue;
        if (auto fg = openvdb::gridPtrCast<openvdb::FloatGrid>(g)) return fg;
    }
    return nullptr;
}

} // namespace splinevdb
