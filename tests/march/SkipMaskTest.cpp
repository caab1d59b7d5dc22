// The skip mask: stored ranges, reconstruction bounds, pruning and tiles, quiet sub-cells and
// positions, the cubic hull bounds.
#include "TestSupport.h"

#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/march/Camera.h>
#include <splinevdb/march/Render.h>
#include <splinevdb/march/RayMarcher.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/write/ImageWriter.h>

#include "march/SkipMaskLayout.h"

#include <openvdb/tools/LevelSetSphere.h>

#include <cmath>
#include <random>

using namespace splinevdb;

#include "MarchTestSupport.h"

using namespace marchtest;

TEST(SkipMask, StoredRangeMatchesBruteForce)
{
    auto g = fogBlob(true);
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> u(-40, 200);
    auto acc = g->getConstAccessor();
    for (int n = 0; n < 50; ++n) {
        openvdb::Coord a(u(rng), u(rng) / 4, u(rng) / 4),
            e(a.x() + 1 + n % 11, a.y() + 3, a.z() + 5);
        const openvdb::CoordBBox box(a, e);
        float lo = 1e30f, hi = -1e30f;
        for (auto it = box.begin(); it; ++it) {
            const float v = acc.getValue(*it);
            lo = std::min(lo, v);
            hi = std::max(hi, v);
        }
        const ValueRange r = storedRange(*g, box);
        EXPECT_EQ(r.lo, lo);
        EXPECT_EQ(r.hi, hi);
    }
}

TEST(SkipMask, ReconstructionBoundContainsSamplesForEveryFilter)
{
    auto g = fogBlob(false);
    auto c = buildCoefficients(*g);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(0.0, 8.0);
    for (Filter f : allFilters()) {
        SCOPED_TRACE(filterName(f));
        Sampler s(*g, c.get(), f, Gradient::None);
        for (int bx = -24; bx <= 16; bx += 8)
            for (int by = -24; by <= 16; by += 8) {
                const openvdb::Coord o(bx, by, 0);
                const ValueRange r =
                    reconstructionBound(s.stencilGrid(), f, openvdb::CoordBBox(o, o.offsetBy(7)));
                for (int n = 0; n < 40; ++n) {
                    const openvdb::Vec3d p(bx + u(rng), by + u(rng), u(rng));
                    const float v = s.value(p);
                    EXPECT_GE(v, r.lo) << p;
                    EXPECT_LE(v, r.hi) << p;
                }
            }
    }
    EXPECT_DOUBLE_EQ(boundsWidening(Filter::BSplineInterp), 1.0);
    // max sum|w| = 1.25 at t = 1/2
    EXPECT_NEAR(boundsWidening(Filter::CatmullRom), 1.25 * 1.25 * 1.25, 1e-4);
}

TEST(SkipMask, PrunesEmptySpaceAndUsesTiles)
{
    auto g = fogBlob(true);
    const SkipMask m(*g, Filter::Trilinear,
                     [](float lo, float hi) { return lo <= 0.35f && 0.35f <= hi; });
    EXPECT_GT(m.leafCount(), 0u);
    const SkipMask m2(*g, Filter::Trilinear, [](float, float hi) { return hi > 0.2f; });
    EXPECT_GT(m2.leafCount(), 0u);
    // The interior of the 128^3 tile of 0.4 is marked without visiting its blocks one by one.
    const openvdb::BoolTree& t = m2.mask()->tree();
    EXPECT_TRUE(t.isValueOn(openvdb::Coord(190, 60, 60)));
    EXPECT_EQ(t.probeConstLeaf(openvdb::Coord(190, 60, 60)), nullptr) << "a tile, not a leaf";
    EXPECT_FALSE(m.mask()->tree().isValueOn(openvdb::Coord(190, 60, 60)))
        << "0.35 is not in [0.4, 0.4]";
    EXPECT_GT(m2.tileCount(), 0u);
    const SkipMask none(*g, Filter::Trilinear, [](float, float) { return false; });
    EXPECT_EQ(none.leafCount() + none.tileCount(), 0u);
    EXPECT_FALSE(none.bounds().empty());
}

TEST(SkipMask, QuietSubCellsHoldNoInterestingSample)
{
    // For every filter: samples at random points of the 2^3 sub-cells and of the whole 8^3 blocks
    // the mask calls quiet, and at the 27 lattice points of a quiet sub-cell's closed box (the
    // marcher skips to its exit), never satisfy the predicate, and lie on the recorded side of the
    // reference value; on a smooth blob and on the grids where the cubic bounds are exact.
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(0.0, 2.0);
    const float iso = 0.3f;
    const std::vector<openvdb::FloatGrid::Ptr> grids{fogBlob(false), holesGrid(), crossesGrid()};
    for (std::size_t gi = 0; gi < grids.size(); ++gi) {
        auto c = buildCoefficients(*grids[gi]);
        for (Filter f : allFilters()) {
            SCOPED_TRACE(std::string(filterName(f)) + " on grid " + std::to_string(gi));
            Sampler s(*grids[gi], c.get(), f, Gradient::None);
            const SkipMask m(
                s.stencilGrid(), f, [iso](float lo, float hi) { return lo <= iso && iso <= hi; },
                iso);
            ASSERT_TRUE(m.cells());
            EXPECT_GT(m.quietSubCells(), 0u);
            std::size_t checked = 0, quietBlocks = 0;
            std::uniform_real_distribution<double> u8(0.0, 8.0);
            for (auto it = m.cells()->index->tree().cbeginValueOn(); it; ++it) {
                const openvdb::Coord o(it.getCoord().x() * 8, it.getCoord().y() * 8,
                                       it.getCoord().z() * 8);
                if (*it == skipmask::kQuietBlockAbove || *it == skipmask::kQuietBlockBelow) {
                    const bool below = *it == skipmask::kQuietBlockBelow;
                    for (int n = 0; n < 8; ++n) {
                        const float v = s.value(
                            o.asVec3d() + openvdb::Vec3d(u8(rng), u8(rng), u8(rng)) * 0.99999);
                        ASSERT_EQ(v < iso, below) << "quiet block " << o << ": value " << v;
                        ASSERT_NE(v, iso);
                    }
                    ++quietBlocks;
                    continue;
                }
                ASSERT_GE(*it, 0);
                const skipmask::SubCells& sc = m.cells()->subCells[std::size_t(*it)];
                for (int bit = 0; bit < 64; ++bit) {
                    if ((sc.interesting >> bit) & 1) continue;
                    const bool below = (sc.below >> bit) & 1;
                    const openvdb::Vec3d cell(o.x() + 2 * (bit >> 4), o.y() + 2 * ((bit >> 2) & 3),
                                              o.z() + 2 * (bit & 3));
                    for (int n = 0; n < 4 + 27; ++n) {
                        const openvdb::Vec3d p =
                            n < 4
                                ? cell + openvdb::Vec3d(u(rng), u(rng), u(rng)) * 0.99999
                                : cell + openvdb::Vec3d((n - 4) / 9, (n - 4) / 3 % 3, (n - 4) % 3);
                        const float v = s.value(p);
                        ASSERT_EQ(v < iso, below) << "sub-cell " << bit << " of block " << o
                                                  << ": value " << v << " at " << p;
                        ASSERT_NE(v, iso);
                        ++checked;
                    }
                }
            }
            EXPECT_GT(checked, 100u);
            if (gi == 0) {
                EXPECT_GT(quietBlocks, 10u);
            }
        }
    }
}

TEST(SkipMask, QuietPositionsHoldNoInterestingSample)
{
    // For every filter: samples whose floor is a position the per-position bounds call quiet never
    // satisfy the predicate (a DVR-like threshold), at random points and at the corners of the
    // voxel (where a cubic stencil's outer coefficients weigh most), on a smooth blob, on sparse
    // noise, on a block with holes and on one with holes shaped like the stencils' crosses; and a
    // position the bounds keep in a quiet sub-cell does not occur.
    auto noise = openvdb::FloatGrid::create(0.0f);
    {
        std::mt19937 rng(23);
        std::uniform_real_distribution<float> U(0.0f, 1.0f);
        auto acc = noise->getAccessor();
        for (int i = -12; i < 12; ++i)
            for (int j = -12; j < 12; ++j)
                for (int k = -12; k < 12; ++k)
                    if (U(rng) < 0.15f) acc.setValue(openvdb::Coord(i, j, k), U(rng));
    }
    // and ones with 2^3 holes of zeros (holesGrid), and crosses (crossesGrid)
    auto holes = holesGrid(), crosses = crossesGrid();
    const std::vector<openvdb::FloatGrid::Ptr> grids{fogBlob(false), noise, holes, crosses};
    std::mt19937 rng(17);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const float t = 0.3f;
    // A DVR-like threshold, and an iso value whose side the quiet positions record.
    const SkipMask::Predicate threshold = [t](float, float hi) { return hi > t; };
    const SkipMask::Predicate crossing = [t](float lo, float hi) { return lo <= t && t <= hi; };
    for (const auto& g : grids) {
        auto c = buildCoefficients(*g);
        for (Filter f : allFilters()) {
            for (int iso = 0; iso < 2; ++iso) {
                SCOPED_TRACE(std::string(filterName(f))
                             + (g == noise     ? " on noise"
                                : g == holes   ? " on holes"
                                : g == crosses ? " on crosses"
                                               : " on the blob")
                             + (iso ? ", iso" : ", threshold"));
                const SkipMask::Predicate& pred = iso ? crossing : threshold;
                Sampler s(*g, c.get(), f, Gradient::None);
                const SkipMask m(s.stencilGrid(), f, pred, t, true);
                ASSERT_TRUE(m.cells()->hasVoxels);
                ASSERT_EQ(m.cells()->voxels.size(), m.cells()->subCells.size());
                EXPECT_GT(m.quietVoxels(), 0u);
                std::size_t checked = 0, kept = 0;
                for (auto it = m.cells()->index->tree().cbeginValueOn(); it; ++it) {
                    if (*it < 0) continue;
                    const openvdb::Coord o(it.getCoord().x() * 8, it.getCoord().y() * 8,
                                           it.getCoord().z() * 8);
                    const skipmask::SubCells& sc = m.cells()->subCells[std::size_t(*it)];
                    const skipmask::VoxelBits& vb = m.cells()->voxels[std::size_t(*it)];
                    for (int x = 0; x < 8; ++x)
                        for (int y = 0; y < 8; ++y)
                            for (int z = 0; z < 8; ++z) {
                                const openvdb::Coord ip = o.offsetBy(x, y, z);
                                const int bit = ((x >> 1) << 4) | ((y >> 1) << 2) | (z >> 1);
                                if (vb.at(ip)) {
                                    ASSERT_TRUE((sc.interesting >> bit) & 1)
                                        << "position " << ip << " kept in a quiet sub-cell";
                                    ++kept;
                                    continue;
                                }
                                if (!((sc.interesting >> bit) & 1))
                                    continue; // quiet with its sub-cell (tested above)
                                for (int n = 0; n < 11; ++n) {
                                    openvdb::Vec3d d(u(rng), u(rng), u(rng));
                                    if (n < 8)
                                        d = openvdb::Vec3d(n & 4 ? 1 : 0, n & 2 ? 1 : 0,
                                                           n & 1 ? 1 : 0);
                                    const openvdb::Vec3d p = ip.asVec3d() + d * 0.99999;
                                    const float v = s.value(p);
                                    ASSERT_FALSE(pred(v, v)) << "quiet position " << ip
                                                             << ": value " << v << " at " << p;
                                    ASSERT_EQ(v < t, vb.belowAt(ip))
                                        << "side of quiet position " << ip << ": value " << v;
                                    ++checked;
                                }
                            }
                }
                EXPECT_GT(checked, 300u);
                EXPECT_GT(kept, 100u);
            }
        }
    }
}

TEST(SkipMask, CubicBoundsKeepTheirRoundingMargin)
{
    // On the grid with holes the cubic bound of a hole's position is exactly the value at its
    // corner, 1 - (5/6)^3 times the grid's scale: with a DVR threshold one float step below the
    // sampled corner value, the position must stay interesting. The bound's float arithmetic
    // differs from the sampler's, so for some scales it rounds below the sample: without the
    // rounding margin the position then turns quiet. 64 scales of the grid, each value
    // multiplied by the same float.
    auto holes = holesGrid();
    std::mt19937 rng(29);
    std::uniform_real_distribution<float> U(0.1f, 100.0f);
    const openvdb::Coord hole(0, 0, 0); // inner 2^3 = {0, 1}^3, a hole (i + 20) % 5 < 2
    const openvdb::Coord blk(hole.x() >> 3, hole.y() >> 3, hole.z() >> 3);
    for (int n = 0; n < 64; ++n) {
        const float scale = n == 0 ? 1.0f : U(rng);
        auto g = holes->deepCopy();
        for (auto it = g->tree().beginValueOn(); it; ++it) it.setValue(*it * scale);
        Sampler s(*g, nullptr, Filter::BSplineApprox, Gradient::None);
        const float corner = s.value(hole.asVec3d());
        SCOPED_TRACE("scale " + std::to_string(scale) + ", corner value " + std::to_string(corner));
        EXPECT_NEAR(corner, scale * (1.0 - 125.0 / 216.0), 1e-6 * scale);
        const float t = std::nextafter(corner, 0.0f);
        const SkipMask m(
            s.stencilGrid(), Filter::BSplineApprox, [t](float, float hi) { return hi > t; }, t,
            true);
        const int idx = m.cells()->index->tree().getValue(blk);
        ASSERT_TRUE(m.mask()->tree().isValueOn(hole)) << "the hole's block is marked";
        ASSERT_GE(idx, -1) << "and not a quiet block";
        if (idx >= 0) { // (-1: no bounds kept, every position interesting)
            ASSERT_TRUE(m.cells()->voxels[std::size_t(idx)].at(hole))
                << "the hole's position holds a sample above the threshold";
            ASSERT_TRUE(m.cells()->subCells[std::size_t(idx)].interesting & 1)
                << "and so does its sub-cell";
        }
        // A threshold well above the corner value makes the position quiet: the bound is not loose.
        const float t2 = corner * (1.0f + 1e-3f);
        const SkipMask m2(
            s.stencilGrid(), Filter::BSplineApprox, [t2](float, float hi) { return hi > t2; }, t2,
            true);
        const int idx2 = m2.cells()->index->tree().getValue(blk);
        ASSERT_GE(idx2, 0);
        EXPECT_FALSE(m2.cells()->voxels[std::size_t(idx2)].at(hole));
    }
}

TEST(SkipMask, CubicBoundsAreExactForLinearData)
{
    // On data linear along each axis the cubic B-splines reproduce the line, and a position's
    // bound (the hull of its piece's Bezier control points) is the cell's exact range, the
    // values at its corners: a threshold just above a cell's greatest corner value makes the
    // position quiet, one just below keeps it, and an iso value outside the cell's range
    // makes it quiet on the right side. (The stencil's range is wider on each side by
    // sum |grad_a| = 0.875 here.)
    initialize();
    const openvdb::Vec3d grad(0.25, 0.5, -0.125); // per voxel
    const double f0 = 3.0;
    auto f = [&](const openvdb::Vec3d& p) { return f0 + grad.dot(p); };
    auto g = openvdb::FloatGrid::create(0.0f);
    {
        auto acc = g->getAccessor();
        for (int i = -32; i < 32; ++i)
            for (int j = -32; j < 32; ++j)
                for (int k = -32; k < 32; ++k)
                    acc.setValue(openvdb::Coord(i, j, k), float(f(openvdb::Vec3d(i, j, k))));
    }
    auto c = buildCoefficients(*g);
    // a cell's range
    const double slope = std::abs(grad[0]) + std::abs(grad[1]) + std::abs(grad[2]);
    for (Filter flt : {Filter::BSplineApprox, Filter::BSplineInterp}) {
        Sampler s(*g, c.get(), flt, Gradient::None);
        // Positions far from the data's edge (where the background breaks the line), against
        // thresholds that cut through them.
        for (const float t : {2.0f, 3.3f, 5.1f}) {
            SCOPED_TRACE(std::string(filterName(flt)) + ", threshold " + std::to_string(t));
            const float eps = 2e-3f; // rounding margin (1.1e-5 of the stencil's magnitude) plus the
                                     // coefficients' tolerance
            for (int iso = 0; iso < 2; ++iso) {
                const SkipMask::Predicate pred =
                    iso ? SkipMask::Predicate(
                        [t](float lo, float hi) { return lo <= t && t <= hi; })
                        : SkipMask::Predicate([t](float, float hi) { return hi > t; });
                const SkipMask m(s.stencilGrid(), flt, pred, t, true);
                ASSERT_TRUE(m.cells()->hasVoxels);
                std::size_t quietNear = 0, keptNear = 0;
                for (int x = -16; x < 16; ++x)
                    for (int y = -16; y < 16; ++y)
                        for (int z = -16; z < 16; ++z) {
                            const openvdb::Coord ip(x, y, z);
                            // the cell's exact range: centre value -+ half the sum of |grad|
                            const double mid = f(ip.asVec3d() + openvdb::Vec3d(0.5));
                            const double cmin = mid - 0.5 * slope, cmax = mid + 0.5 * slope;
                            // quiet: its block unmarked (a quiet block), its sub-cell quiet, or its
                            // position
                            const openvdb::Coord blk(ip.x() >> 3, ip.y() >> 3, ip.z() >> 3);
                            const int idx = m.cells()->index->tree().getValue(blk);
                            bool quiet = idx == skipmask::kQuietBlockAbove
                                         || idx == skipmask::kQuietBlockBelow;
                            if (idx >= 0) {
                                const int bit = (((ip.x() & 7) >> 1) << 4)
                                                | (((ip.y() & 7) >> 1) << 2) | ((ip.z() & 7) >> 1);
                                quiet = !((m.cells()->subCells[std::size_t(idx)].interesting >> bit)
                                          & 1)
                                        || !m.cells()->voxels[std::size_t(idx)].at(ip);
                            }
                            const bool outside =
                                iso ? (cmax < t - eps || cmin > t + eps) : cmax < t - eps;
                            const bool inside =
                                iso ? (cmin < t - eps && cmax > t + eps) : cmax > t + eps;
                            if (outside) {
                                ASSERT_TRUE(quiet) << "position " << ip << " with range [" << cmin
                                                   << ", " << cmax << "] is marked";
                                if (cmax > t - 0.5 * slope || (iso && cmin < t + 0.5 * slope))
                                    ++quietNear;
                            }
                            if (inside) {
                                ASSERT_FALSE(quiet) << "position " << ip << " with range [" << cmin
                                                    << ", " << cmax << "] is quiet";
                                ++keptNear;
                            }
                        }
                EXPECT_GT(quietNear, 200u)
                    << "positions within half a cell's range of the threshold";
                EXPECT_GT(keptNear, 200u);
            }
        }
    }
}
