// Exact box dilation on leaf masks: three separable passes (z, y, x), each one axis.
//
// A leaf mask holds 512 bits, bit (x << 6) | (y << 3) | z: word x, byte y, bit z of the byte.
// Dilating by H along one axis, the cell d leaves further along receives from a source bit at
// local coordinate c every local c' with |8d + c' - c| <= H, i.e. the source shifted by each
// s = c' - c in [-H - 8d, H - 8d] clipped to [-7, 7]. Dilation in box distance is the product of
// the three one-axis dilations.
#include "BoxDilation.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cstdint>

namespace splinevdb {
namespace detail {

namespace {

using Mask = openvdb::util::NodeMask<3>;
using Word = Mask::Word;
using openvdb::Index;
constexpr int kWords = int(Mask::WORD_COUNT); // 8

/// Per byte, the bits at positions >= s (shift up) and < 8 - s (shift down).
constexpr Word byteBits(unsigned char b) { return Word(b) * 0x0101010101010101ULL; }

/// Source @a in shifted by @a s along @a axis (0 = x, 1 = y, 2 = z), ORed into @a out.
inline void orShifted(int axis, int s, const Word* in, Word* out)
{
    if (axis == 0) {
        for (int x = std::max(0, s); x < kWords + std::min(0, s); ++x) out[x] |= in[x - s];
    } else if (axis == 1) {
        const int bits = 8 * (s < 0 ? -s : s);
        for (int x = 0; x < kWords; ++x) out[x] |= s >= 0 ? in[x] << bits : in[x] >> bits;
    } else {
        const Word keep =
            s >= 0 ? byteBits((unsigned char)(0xFFu << s)) : byteBits((unsigned char)(0xFFu >> -s));
        for (int x = 0; x < kWords; ++x) out[x] |= (s >= 0 ? in[x] << s : in[x] >> -s) & keep;
    }
}

/// One pass: @a cells (sorted, unique) dilated by @a H along @a axis.
std::vector<LeafMask> dilateAlong(const std::vector<LeafMask>& cells, int axis, int H)
{
    const int R = (H + 7) / 8;
    std::vector<openvdb::Coord> targets;
    targets.reserve(cells.size() * std::size_t(2 * R + 1));
    for (const LeafMask& c : cells)
        for (int d = -R; d <= R; ++d) {
            openvdb::Coord t = c.first;
            t[axis] += d;
            targets.push_back(t);
        }
    tbb::parallel_sort(targets.begin(), targets.end());
    targets.erase(std::unique(targets.begin(), targets.end()), targets.end());
    std::vector<LeafMask> out(targets.size());
    auto less = [](const LeafMask& a, const openvdb::Coord& b) { return a.first < b; };
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, targets.size(), 512),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                              Mask m(false);
                              // the mask's 8 words, in order
                              Word* w = &m.template getWord<Word>(0);
                              for (int d = -R; d <= R; ++d) {
                                  openvdb::Coord src = targets[i];
                                  src[axis] -= d;
                                  auto it = std::lower_bound(cells.begin(), cells.end(), src, less);
                                  if (it == cells.end() || it->first != src) continue;
                                  const int lo = std::max(-7, -H - 8 * d),
                                            hi = std::min(7, H - 8 * d);
                                  Word in[kWords];
                                  for (int x = 0; x < kWords; ++x)
                                      in[x] = it->second.template getWord<Word>(Index(x));
                                  for (int s = lo; s <= hi; ++s) orShifted(axis, s, in, w);
                              }
                              out[i] = LeafMask(targets[i], m);
                          }
                      });
    out.erase(
        std::remove_if(out.begin(), out.end(), [](const LeafMask& c) { return c.second.isOff(); }),
        out.end());
    return out;
}

} // namespace

std::vector<LeafMask> boxDilatedLeafMasks(const openvdb::FloatTree& tree, int H)
{
    std::vector<LeafMask> cells;
    for (auto leaf = tree.cbeginLeaf(); leaf; ++leaf) {
        if (leaf->isEmpty()) continue;
        const openvdb::Coord o = leaf->origin();
        cells.emplace_back(openvdb::Coord(o.x() >> 3, o.y() >> 3, o.z() >> 3),
                           leaf->getValueMask());
    }
    auto tile = tree.cbeginValueOn();
    tile.setMaxDepth(openvdb::FloatTree::ValueOnCIter::LEAF_DEPTH - 1);
    for (; tile; ++tile) {
        openvdb::CoordBBox bb;
        tile.getBoundingBox(bb);
        for (int x = bb.min().x(); x <= bb.max().x(); x += 8)
            for (int y = bb.min().y(); y <= bb.max().y(); y += 8)
                for (int z = bb.min().z(); z <= bb.max().z(); z += 8)
                    cells.emplace_back(openvdb::Coord(x >> 3, y >> 3, z >> 3), Mask(true));
    }
    tbb::parallel_sort(cells.begin(), cells.end(),
                       [](const LeafMask& a, const LeafMask& b) { return a.first < b.first; });
    if (H <= 0) return cells;
    for (int axis : {2, 1, 0}) cells = dilateAlong(cells, axis, H);
    return cells;
}

} // namespace detail
} // namespace splinevdb
