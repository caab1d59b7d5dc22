// The brick machinery on one process: the k-d split, the owned regions, brick coefficients
// against the full build (and a too-small halo as a negative control), the lattice box from the
// bricks' parts, and segments of rays composited against whole rays.
#include "TestSupport.h"

#include <splinevdb/coeff/Prefilter.h>
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/distrib/Bricks.h>
#include <splinevdb/distrib/Composite.h>
#include <splinevdb/march/Camera.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/shade/TransferFunction.h>
#include <splinevdb/util/Error.h>

#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetSphere.h>

#include <cmath>
#include <random>

using namespace splinevdb;

namespace {

openvdb::FloatGrid::Ptr sphere()
{
    openvdb::initialize();
    return openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(
        24.0f, openvdb::Vec3f(3.0f, -2.0f, 1.0f), 1.0f, 3.0f);
}

/// A dense smooth field (every voxel active) whose coefficients' support reaches far.
openvdb::FloatGrid::Ptr denseField()
{
    openvdb::initialize();
    auto g = openvdb::FloatGrid::create(0.0f);
    auto acc = g->getAccessor();
    for (int i = 0; i < 48; ++i)
        for (int j = 0; j < 40; ++j)
            for (int k = 0; k < 32; ++k)
                acc.setValue(openvdb::Coord(i, j, k),
                             float(1.0 + std::sin(0.9 * i) * std::cos(1.3 * j)
                                   + 0.5 * std::sin(2.1 * k + i)));
    return g;
}

std::uint64_t voxelsIn(const std::vector<BlockCount>& blocks, const openvdb::CoordBBox& b)
{
    std::uint64_t n = 0;
    for (const BlockCount& c : blocks) n += b.isInside(c.origin) ? c.voxels : 0;
    return n;
}

} // namespace

TEST(Bricks, SplitPartitionsTheAlignedBoxBalancedByActiveVoxels)
{
    const auto g = sphere();
    const openvdb::CoordBBox active = g->evalActiveVoxelBoundingBox();
    const std::vector<BlockCount> blocks = activeBlockCounts(*g, active);
    std::uint64_t total = 0;
    for (const BlockCount& b : blocks) total += b.voxels;
    EXPECT_EQ(total, g->activeVoxelCount());
    const openvdb::CoordBBox all = blockAligned(active);
    for (int n = 1; n <= 6; ++n) {
        const std::vector<openvdb::CoordBBox> bricks = splitBricks(blocks, active, n);
        ASSERT_EQ(int(bricks.size()), n);
        std::uint64_t volume = 0, counted = 0;
        for (int a = 0; a < n; ++a) {
            const openvdb::CoordBBox& b = bricks[std::size_t(a)];
            ASSERT_FALSE(b.empty());
            for (int c = 0; c < 3; ++c) {
                EXPECT_EQ(b.min()[c] & 7, 0);
                EXPECT_EQ(b.max()[c] & 7, 7);
            }
            EXPECT_TRUE(all.isInside(b));
            volume += b.volume();
            const std::uint64_t v = voxelsIn(blocks, b);
            counted += v;
            // balanced: within a third of the fair share (the cuts are on block planes of a
            // sphere's band)
            EXPECT_NEAR(double(v), double(total) / n, double(total) / n / 3.0)
                << n << " bricks, brick " << a;
            for (int o = a + 1; o < n; ++o) EXPECT_FALSE(b.hasOverlap(bricks[std::size_t(o)]));
        }
        EXPECT_EQ(volume, all.volume());
        EXPECT_EQ(counted, total);
        EXPECT_EQ(bricks, splitBricks(blocks, active, n)); // deterministic
    }
    EXPECT_THROW(splitBricks(blocks, active, 0), Error);
}

TEST(Bricks, OneBlockLeavesTheOtherBricksEmpty)
{
    openvdb::initialize();
    auto g = openvdb::FloatGrid::create(0.0f);
    g->tree().setValue(openvdb::Coord(9, 1, 2), 1.0f);
    const openvdb::CoordBBox active = g->evalActiveVoxelBoundingBox();
    const auto bricks = splitBricks(activeBlockCounts(*g, active), active, 4);
    EXPECT_EQ(bricks[0], openvdb::CoordBBox(openvdb::Coord(8, 0, 0), openvdb::Coord(15, 7, 7)));
    for (int r = 1; r < 4; ++r) {
        EXPECT_TRUE(bricks[std::size_t(r)].empty());
        const OwnedRegion o = ownedRegion(bricks[std::size_t(r)], active);
        EXPECT_TRUE(o.voxels.empty());
    }
}

TEST(Bricks, OwnedRegionsHoldEveryPositionOnce)
{
    const auto g = sphere();
    const openvdb::CoordBBox active = g->evalActiveVoxelBoundingBox();
    const auto bricks = splitBricks(activeBlockCounts(*g, active), active, 5);
    std::vector<OwnedRegion> owned;
    for (const auto& b : bricks) owned.push_back(ownedRegion(b, active));
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-80.0, 80.0);
    for (int s = 0; s < 20000; ++s) {
        openvdb::Vec3d p(u(rng), u(rng), u(rng));
        if (s % 4 == 0)
            p = openvdb::Vec3d(std::floor(p[0]), std::floor(p[1]), std::floor(p[2])); // on faces
        int owners = 0;
        for (const OwnedRegion& o : owned) {
            bool in = true;
            for (int a = 0; a < 3; ++a) in = in && p[a] >= o.min[a] && p[a] < o.max[a];
            owners += in;
        }
        EXPECT_EQ(owners, 1) << p;
    }
}

TEST(Bricks, BrickCoefficientsEqualTheFullBuildWithinTheTolerance)
{
    const auto g = denseField();
    const double tol = 1e-5;
    CoefficientOptions opt;
    opt.relTolerance = tol;
    const auto full = buildCoefficients(*g, opt);
    const double range = dataRange(*g);
    const openvdb::CoordBBox active = g->evalActiveVoxelBoundingBox();
    const auto bricks = splitBricks(activeBlockCounts(*g, active), active, 3);
    const int halo = brickHalo(tol, Filter::BSplineInterp, Gradient::Analytic);
    EXPECT_GE(halo, coefficientHalo(tol) + 3);
    auto worst = [&](const openvdb::CoordBBox& brick, int h) {
        const auto bc = buildBrickCoefficients(*g, brick, h, opt);
        openvdb::CoordBBox used = brick;
        used.expand(3); // the stencil (-1..2) and a lattice step around the brick
        double m = 0.0;
        auto fa = full->getConstAccessor();
        auto ba = bc->getConstAccessor();
        for (auto it = used.begin(); it; ++it)
            m = std::max(m, double(std::abs(fa.getValue(*it) - ba.getValue(*it))));
        return m;
    };
    for (const auto& b : bricks) {
        const double err = worst(b, halo);
        EXPECT_LE(err, 2.0 * tol * range) << b;
        // Negative control: a halo of 3 voxels truncates the prefilter's support well above the
        // tolerance.
        const double truncated = worst(b, 3);
        EXPECT_GT(truncated, 10.0 * tol * range) << b;
    }
}

TEST(Bricks, LatticeBoxFromTheBricksIsTheMarchersBounds)
{
    const auto g = sphere();
    CoefficientOptions co;
    co.relTolerance = 1e-4;
    const auto coeff = buildCoefficients(*g, co);
    for (Filter f : {Filter::BSplineInterp, Filter::Trilinear, Filter::Nearest}) {
        const openvdb::FloatGrid& stencil = needsCoefficients(f) ? *coeff : *g;
        const Sampler smp(*g, needsCoefficients(f) ? coeff.get() : nullptr, f, Gradient::None);
        MarchOptions mo;
        const RayMarcher m(smp, mo);
        const openvdb::CoordBBox active = g->evalActiveVoxelBoundingBox();
        for (int n : {1, 2, 4}) {
            openvdb::CoordBBox nodes;
            for (const auto& b : splitBricks(activeBlockCounts(*g, active), active, n)) {
                const openvdb::CoordBBox part =
                    stencilNodeBox(stencil, ownedRegion(b, active).voxels);
                if (!part.empty()) nodes.expand(part);
            }
            EXPECT_EQ(latticeBoxFromNodes(nodes, f), m.bounds())
                << filterName(f) << ", " << n << " bricks";
        }
    }
}

namespace {

/// Traces every pixel whole and by the segments of @a n bricks, composites the segments, and
/// returns the largest channel difference (and of depth for iso).
double segmentsAgainstWhole(RenderMode mode, int n, double earlyAlpha)
{
    const auto g = sphere();
    CoefficientOptions co;
    co.relTolerance = 1e-4;
    const auto coeff = buildCoefficients(*g, co);
    const Sampler smp(*g, coeff.get(), Filter::BSplineInterp, Gradient::Analytic);
    MarchOptions mo;
    mo.mode = mode;
    mo.earlyAlpha = earlyAlpha;
    mo.mipLo = -3.0f;
    mo.mipHi = 1.0f;
    mo.tf = TransferFunction::load("grey").rescaled(-3.0f, 3.0f);
    RayMarcher m(smp, mo);
    const openvdb::CoordBBox active = g->evalActiveVoxelBoundingBox();
    const auto bricks = splitBricks(activeBlockCounts(*g, active), active, n);
    CameraOptions camOpt;
    camOpt.width = camOpt.height = 40;
    camOpt.eye = openvdb::Vec3d(60.0, 45.0, 70.0);
    camOpt.lookat = openvdb::Vec3d(3.0, -2.0, 1.0);
    const Camera cam(camOpt, openvdb::BBoxd(openvdb::Vec3d(-30.0), openvdb::Vec3d(30.0)));
    const std::size_t px = std::size_t(cam.width()) * std::size_t(cam.height());
    RenderImage whole;
    whole.resize(cam.width(), cam.height(), false, true);
    std::vector<RenderImage> parts(bricks.size());
    for (auto& p : parts) p.resize(cam.width(), cam.height(), false, true);
    for (int y = 0; y < cam.height(); ++y)
        for (int x = 0; x < cam.width(); ++x) {
            openvdb::Vec3d o, d;
            cam.pixelRay(x, y, o, d);
            const std::size_t i = whole.pixel(x, y);
            const RayResult r = m.trace(o, d);
            for (int c = 0; c < 4; ++c) whole.rgba[4 * i + c] = r.rgba[c];
            whole.depth[i] = r.depth;
            for (std::size_t b = 0; b < bricks.size(); ++b) {
                const OwnedRegion own = ownedRegion(bricks[b], active);
                RaySegment seg;
                seg.latticeBox = m.bounds();
                seg.ownedMin = own.min;
                seg.ownedMax = own.max;
                const RayResult s = m.trace(o, d, seg);
                for (int c = 0; c < 4; ++c) parts[b].rgba[4 * i + c] = s.rgba[c];
                parts[b].depth[i] = s.depth;
            }
        }
    std::vector<PartialImage> views(bricks.size());
    for (std::size_t b = 0; b < bricks.size(); ++b) {
        views[b].rgba = parts[b].rgba.data();
        views[b].depth = parts[b].depth.data();
        if (mode == RenderMode::Dvr)
            views[b].order = rayOrderKeys(cam, g->transform(), ownedRegion(bricks[b], active));
    }
    const RenderImage comp = composite(mode, views, cam.width(), cam.height(), false, true);
    double worst = 0.0, visible = 0.0;
    for (std::size_t i = 0; i < 4 * px; ++i) {
        worst = std::max(worst, double(std::abs(comp.rgba[i] - whole.rgba[i])));
        visible += whole.rgba[i] > 0.0f;
    }
    EXPECT_GT(visible, 0.1 * double(px)) << "the view shows the field";
    if (mode == RenderMode::Iso)
        for (std::size_t i = 0; i < px; ++i)
            if (comp.depth[i] != whole.depth[i]) worst = std::max(worst, 1.0);
    return worst;
}

} // namespace

TEST(Segments, IsoAndMipSegmentsCompositeToTheWholeRayExactly)
{
    for (int n : {1, 2, 3, 4}) {
        EXPECT_EQ(segmentsAgainstWhole(RenderMode::Iso, n, 0.995), 0.0) << n << " bricks";
        EXPECT_EQ(segmentsAgainstWhole(RenderMode::Mip, n, 0.995), 0.0) << n << " bricks";
    }
}

TEST(Segments, DvrSegmentsCompositeToTheWholeRay)
{
    for (int n : {1, 2, 3, 4}) {
        // Without early termination: float rounding of the sums only.
        EXPECT_LE(segmentsAgainstWhole(RenderMode::Dvr, n, 2.0), 1e-5) << n << " bricks";
        // With it: a brick behind adds at most the transmittance left when the whole ray stopped.
        EXPECT_LE(segmentsAgainstWhole(RenderMode::Dvr, n, 0.9), 0.1 + 1e-5) << n << " bricks";
    }
}
