// Private (used by the sparse coefficient build; the Sampler has its own
// leaf-block cache): copies a box of a FloatGrid's values (active or not, tiles included)
// into a dense array, z fastest: out[(x*ny + y)*nz + z] for x in [0,nx), ...
// The box is cut at leaf boundaries; each piece is copied from its leaf buffer
// with one probe, or filled with the tile value when there is no leaf.
#pragma once

#include <openvdb/openvdb.h>

#include <algorithm>
#include <cstring>

namespace splinevdb {
namespace detail {

template <typename AccessorT>
inline void gatherBox(AccessorT& acc, const openvdb::Coord& o, int nx, int ny, int nz, float* out)
{
    using LeafT = openvdb::FloatTree::LeafNodeType;
    constexpr int kDim = int(LeafT::DIM), kMask = kDim - 1, kLog = int(LeafT::LOG2DIM);
    const int n[3] = {nx, ny, nz};
    for (int x0 = o[0]; x0 < o[0] + n[0];) {
        const int x1 = std::min(o[0] + n[0], (x0 & ~kMask) + kDim);
        for (int y0 = o[1]; y0 < o[1] + n[1];) {
            const int y1 = std::min(o[1] + n[1], (y0 & ~kMask) + kDim);
            for (int z0 = o[2]; z0 < o[2] + n[2];) {
                const int z1 = std::min(o[2] + n[2], (z0 & ~kMask) + kDim);
                const openvdb::Coord c(x0, y0, z0);
                const std::size_t run = std::size_t(z1 - z0);
                if (const LeafT* leaf = acc.probeConstLeaf(c)) {
                    const float* buf = leaf->buffer().data();
                    for (int x = x0; x < x1; ++x)
                        for (int y = y0; y < y1; ++y) {
                            float* dst = out + (std::size_t(x - o[0]) * ny + std::size_t(y - o[1])) * nz + (z0 - o[2]);
                            const float* src = buf + ((x & kMask) << (2 * kLog)) + ((y & kMask) << kLog) + (z0 & kMask);
                            std::memcpy(dst, src, sizeof(float) * run);
                        }
                } else {
                    const float v = acc.getValue(c); // tile or background: constant over this piece
                    for (int x = x0; x < x1; ++x)
                        for (int y = y0; y < y1; ++y) {
                            float* dst = out + (std::size_t(x - o[0]) * ny + std::size_t(y - o[1])) * nz + (z0 - o[2]);
                            std::fill(dst, dst + run, v);
                        }
                }
                z0 = z1;
            }
            y0 = y1;
        }
        x0 = x1;
    }
}

} // namespace detail
} // namespace splinevdb
