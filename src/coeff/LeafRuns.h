// Private to coeff/: runs of consecutive leaves along an axis, and the moves of their 64 lines
// between leaf buffers and a line buffer (the layout the separable line passes filter).
#pragma once

#include <openvdb/openvdb.h>

#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <type_traits>
#include <vector>

namespace splinevdb {
namespace detail {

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
inline void runsAlong(std::vector<openvdb::Coord> cells, int axis, std::vector<Run>& runs,
                      std::vector<std::size_t>& columns)
{
    const int ua = axis == 0 ? 1 : 0, va = axis == 2 ? 1 : 2;
    tbb::parallel_sort(cells.begin(), cells.end(),
                       [&](const openvdb::Coord& p, const openvdb::Coord& q) {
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
        if (sameColumn && runs.back().a1 + 1 == c[axis]) {
            runs.back().a1 = c[axis];
            continue;
        }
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
        if constexpr (ToLeaf)
            std::memcpy(leaf + leafAt, line + lineAt, sizeof(float) * std::size_t(count));
        else
            std::memcpy(line + lineAt, leaf + leafAt, sizeof(float) * std::size_t(count));
    };
    switch (axis) {
    case 0:
        move(p << 6, 0, 64);
        break;
    case 1:
        for (int hi = 0; hi < 8; ++hi) move((hi << 6) | (p << 3), hi * 8, 8);
        break;
    default:
        for (int l = 0; l < 64; ++l) move((l << 3) | p, l, 1);
        break;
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
        if (data)
            movePlane<false>(axis, x & 7, data, dst);
        else
            std::fill(dst, dst + 64, tile);
    }
}

/// Writes the centre of a filtered run (its own leaves, not the halos) from buf into the
/// buffers @a leafOut(origin) returns; false if a written value is not finite (when checked).
template <typename DestT>
bool scatterRun(const DestT& leafOut, int axis, const Run& r, int H, const float* buf,
                bool checkFinite)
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

} // namespace detail
} // namespace splinevdb
