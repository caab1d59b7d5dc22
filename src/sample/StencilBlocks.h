// Private to sample/ (included by Sampler.cpp): the gather of a sampler's S^3 stencil of
// coefficients out of the tree, through a cache of the leaf buffers (or tile values) around it.
#pragma once

#include <openvdb/openvdb.h>

#include <algorithm>
#include <cstring>
#include <limits>

namespace splinevdb {
namespace stencil {

/// The 2x2x2 leaf-sized blocks a stencil (S <= 8) can touch, with their data:
/// a leaf buffer, or a row of the tile value addressed with the x/y offset masked
/// out. Slots are probed lazily and kept while the stencil stays in the same
/// 2x2x2 block neighbourhood, so ray-coherent samples rarely touch the tree.
struct BlockCache {
    using LeafT = openvdb::FloatTree::LeafNodeType;
    static constexpr int kDim = int(LeafT::DIM), kMask = kDim - 1, kLog = int(LeafT::LOG2DIM);
    openvdb::Coord base{std::numeric_limits<int>::min()}; // leaf origin of slot (0,0,0)
    const float* data[8];
    int xyMask[8];
    bool valid[8];
    float tileRow[8][kDim];

    void reset(const openvdb::Coord& b)
    {
        base = b;
        for (bool& v : valid) v = false;
    }
    template <typename AccT> void fetch(AccT& acc, int slot)
    {
        const openvdb::Coord c =
            base.offsetBy(slot & 4 ? kDim : 0, slot & 2 ? kDim : 0, slot & 1 ? kDim : 0);
        if (const LeafT* leaf = acc.probeConstLeaf(c)) {
            data[slot] = leaf->buffer().data();
            xyMask[slot] = ~0;
        } else {
            std::fill(tileRow[slot], tileRow[slot] + kDim, acc.getValue(c));
            data[slot] = tileRow[slot];
            xyMask[slot] = 0;
        }
        valid[slot] = true;
    }

    /// Pointers to the S*S z rows of the S^3 stencil at origin o, row[i*S + j] (i along x):
    /// into the leaf buffers (or tile rows) where a row lies in one block, else into
    /// spill + (i*S + j)*S, where the rows that cross a z block boundary are copied.
    /// @return true when rows were copied into @a spill (the stencil crosses a z block boundary).
    /// Forced inline: it is the sampler's hot path, and as one function shared by the four
    /// stencil sizes GCC left it out of line (tracing 4% slower).
    template <int S, typename AccT>
    __attribute__((always_inline)) inline bool rows(AccT& acc, const openvdb::Coord& o,
                                                    const float** row, float* spill)
    {
        static_assert(S <= kDim, "a stencil spans at most two blocks per axis");
        const openvdb::Coord b(o.x() & ~kMask, o.y() & ~kMask, o.z() & ~kMask);
        if (b != base) reset(b);
        const int lx0 = o.x() & kMask, ly0 = o.y() & kMask, lz = o.z() & kMask;
        const int nz0 = std::min(S, kDim - lz); // taps in the first z block
        const bool splitX = lx0 + S > kDim, splitY = ly0 + S > kDim, splitZ = nz0 < S;
        // make sure every slot this stencil touches is fetched
        for (int sx = 0; sx <= int(splitX); ++sx)
            for (int sy = 0; sy <= int(splitY); ++sy)
                for (int sz = 0; sz <= int(splitZ); ++sz) {
                    const int slot = (sx << 2) | (sy << 1) | sz;
                    if (!valid[slot]) fetch(acc, slot);
                }
        for (int i = 0; i < S; ++i) {
            const int xi = lx0 + i, sX = (xi >> kLog) << 2, oX = (xi & kMask) << (2 * kLog);
            for (int j = 0; j < S; ++j) {
                const int yj = ly0 + j, slot = sX | ((yj >> kLog) << 1),
                          xy = oX | ((yj & kMask) << kLog);
                const float* p0 = data[slot] + (xy & xyMask[slot]) + lz;
                if (!splitZ) {
                    row[i * S + j] = p0;
                } else {
                    float* dst = spill + (i * S + j) * S;
                    const float* p1 = data[slot | 1] + (xy & xyMask[slot | 1]);
                    for (int k = 0; k < S; ++k) dst[k] = k < nz0 ? p0[k] : p1[k - nz0];
                    row[i * S + j] = dst;
                }
            }
        }
        return splitZ;
    }

    /// Copies the S^3 stencil at origin o into st[(i*S + j)*S + k] (z fastest, as in a leaf).
    template <int S, typename AccT> void gather(AccT& acc, const openvdb::Coord& o, float* st)
    {
        const float* row[S * S];
        if (rows<S>(acc, o, row, st)) return; // every row was copied into place
        for (int r = 0; r < S * S; ++r)
            std::memcpy(st + r * S, row[r], sizeof(float) * S); // constant size: a few moves
    }
};

} // namespace stencil
} // namespace splinevdb
