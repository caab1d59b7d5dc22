// Private (used by the sparse coefficient build, the renderer's ranges and the skip mask; the
// Sampler has its own leaf-block cache): walks a box of a FloatGrid's values (active or not,
// tiles included) piece by piece, a piece being the part of the box inside one leaf-sized
// block: one probe per piece, the leaf buffer when there is a leaf, else the constant value.
#pragma once

#include <openvdb/openvdb.h>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

#include <algorithm>
#include <cstring>
#include <limits>

namespace splinevdb {
namespace detail {

/// Calls fn(data, value, x0, x1, y0, y1, z0, z1) for each piece of the box [o, o + (nx, ny, nz)):
/// the piece covers [x0, x1) x [y0, y1) x [z0, z1); @a data is its leaf's buffer (indexed by
/// LeafNode offset), or null when there is no leaf and @a value holds the tile or background value.
template <typename AccessorT, typename Fn>
inline void forEachLeafPiece(AccessorT& acc, const openvdb::Coord& o, int nx, int ny, int nz,
                             Fn&& fn)
{
    using LeafT = openvdb::FloatTree::LeafNodeType;
    constexpr int kDim = int(LeafT::DIM), kMask = kDim - 1;
    const int n[3] = {nx, ny, nz};
    for (int x0 = o[0]; x0 < o[0] + n[0];) {
        const int x1 = std::min(o[0] + n[0], (x0 & ~kMask) + kDim);
        for (int y0 = o[1]; y0 < o[1] + n[1];) {
            const int y1 = std::min(o[1] + n[1], (y0 & ~kMask) + kDim);
            for (int z0 = o[2]; z0 < o[2] + n[2];) {
                const int z1 = std::min(o[2] + n[2], (z0 & ~kMask) + kDim);
                const openvdb::Coord c(x0, y0, z0);
                if (const LeafT* leaf = acc.probeConstLeaf(c))
                    fn(leaf->buffer().data(), 0.0f, x0, x1, y0, y1, z0, z1);
                else
                    fn(static_cast<const float*>(nullptr), float(acc.getValue(c)), x0, x1, y0, y1,
                       z0, z1);
                z0 = z1;
            }
            y0 = y1;
        }
        x0 = x1;
    }
}

/// Copies the box [o, o + (nx, ny, nz)) into a dense array, z fastest: out[(x*ny + y)*nz + z].
template <typename AccessorT>
inline void gatherBox(AccessorT& acc, const openvdb::Coord& o, int nx, int ny, int nz, float* out)
{
    constexpr int kMask = int(openvdb::FloatTree::LeafNodeType::DIM) - 1;
    constexpr int kLog = int(openvdb::FloatTree::LeafNodeType::LOG2DIM);
    forEachLeafPiece(
        acc, o, nx, ny, nz,
        [&](const float* buf, float v, int x0, int x1, int y0, int y1, int z0, int z1) {
            const std::size_t run = std::size_t(z1 - z0);
            for (int x = x0; x < x1; ++x)
                for (int y = y0; y < y1; ++y) {
                    float* dst = out + (std::size_t(x - o[0]) * ny + std::size_t(y - o[1])) * nz
                                 + (z0 - o[2]);
                    if (buf)
                        std::memcpy(dst,
                                    buf + ((x & kMask) << (2 * kLog)) + ((y & kMask) << kLog)
                                        + (z0 & kMask),
                                    sizeof(float) * run);
                    else
                        std::fill(dst, dst + run, v);
                }
        });
}

/// Running range [lo, hi] of float values, whole runs of 8 in SSE2 vectors where available.
/// NaNs are skipped, as std::min(lo, v) / std::max(hi, v) skip them: min(v, lo) keeps lo for a NaN
/// v.
struct RangeFold {
    float lo, hi;
#ifdef __SSE2__
    __m128 vlo, vhi;
    RangeFold(float l, float h) : lo(l), hi(h), vlo(_mm_set1_ps(l)), vhi(_mm_set1_ps(h)) {}
#else
    RangeFold(float l, float h) : lo(l), hi(h) {}
#endif
    void add(float v)
    {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
    }
    /// The 8 values at @a p.
    void add8(const float* p)
    {
#ifdef __SSE2__
        const __m128 a = _mm_loadu_ps(p), b = _mm_loadu_ps(p + 4);
        vlo = _mm_min_ps(a, vlo);
        vlo = _mm_min_ps(b, vlo);
        vhi = _mm_max_ps(a, vhi);
        vhi = _mm_max_ps(b, vhi);
#else
        for (int i = 0; i < 8; ++i) add(p[i]);
#endif
    }
    /// The range of everything added.
    void result(float& l, float& h)
    {
#ifdef __SSE2__
        alignas(16) float l4[4], h4[4];
        _mm_store_ps(l4, vlo);
        _mm_store_ps(h4, vhi);
        for (int i = 0; i < 4; ++i) {
            lo = std::min(lo, l4[i]);
            hi = std::max(hi, h4[i]);
        }
        vlo = _mm_set1_ps(lo);
        vhi = _mm_set1_ps(hi);
#endif
        l = lo;
        h = hi;
    }
};

/// Folds the @a n values at @a p into [lo, hi] (NaNs skipped, as std::min(lo, v) / std::max(hi, v)
/// do).
inline void foldRange(const float* p, std::size_t n, float& lo, float& hi)
{
    RangeFold f(lo, hi);
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8) f.add8(p + i);
    for (; i < n; ++i) f.add(p[i]);
    f.result(lo, hi);
}

/// Smallest and largest value over the inclusive box @a box (lo > hi when it is empty).
template <typename AccessorT>
inline void rangeOfBox(AccessorT& acc, const openvdb::CoordBBox& box, float& lo, float& hi)
{
    constexpr float inf = std::numeric_limits<float>::infinity();
    RangeFold f(inf, -inf);
    if (!box.empty()) {
        constexpr int kMask = int(openvdb::FloatTree::LeafNodeType::DIM) - 1;
        constexpr int kLog = int(openvdb::FloatTree::LeafNodeType::LOG2DIM);
        const openvdb::Coord d = box.dim();
        forEachLeafPiece(
            acc, box.min(), d.x(), d.y(), d.z(),
            [&](const float* buf, float v, int x0, int x1, int y0, int y1, int z0, int z1) {
                if (!buf) {
                    f.add(v);
                    return;
                }
                for (int x = x0; x < x1; ++x)
                    for (int y = y0; y < y1; ++y) {
                        const float* row =
                            buf + ((x & kMask) << (2 * kLog)) + ((y & kMask) << kLog);
                        if (z1 - z0 == kMask + 1)
                            f.add8(row); // a whole leaf row
                        else
                            for (int z = z0; z < z1; ++z) f.add(row[z & kMask]);
                    }
            });
    }
    f.result(lo, hi);
}

} // namespace detail
} // namespace splinevdb
