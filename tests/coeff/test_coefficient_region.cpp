// CoefficientRegion.h: the blocks a region build of the coefficients computes (coefficientRegion),
// the leaves a full build makes (fullBuildLeaves), and the data filled into the leaves a region
// build drops (fillDroppedLeaves).
#include "GridFixtures.h"
#include <splinevdb/coeff/CoefficientRegion.h>
#include <splinevdb/coeff/Prefilter.h>
#include <splinevdb/coeff/SparseCoefficients.h>

#include <gtest/gtest.h>

#include <cmath>

using openvdb::Coord;

namespace {

/// Two blobs 64 voxels apart on background 0: one with values up to 1 (crosses 0.5), one with
/// values up to 0.2 (stays below it).
openvdb::FloatGrid::Ptr twoBlobs()
{
    return fixtures::gridFromFunction(
        [](int i, int j, int k) {
            auto bump = [](double r, double peak) {
                return r < 6.0 ? peak * (1.0 - r / 6.0) : 0.0;
            };
            const double a =
                std::sqrt(double((i - 8) * (i - 8) + (j - 8) * (j - 8) + (k - 8) * (k - 8)));
            const double b =
                std::sqrt(double((i - 72) * (i - 72) + (j - 8) * (j - 8) + (k - 8) * (k - 8)));
            return bump(a, 1.0) + bump(b, 0.2);
        },
        Coord(0, 0, 0), Coord(80, 16, 16));
}

bool crossesHalf(float lo, float hi) { return lo <= 0.5f && 0.5f <= hi; }

} // namespace

TEST(CoefficientRegion, NullWhenTheBackgroundCanMatter)
{
    auto g = twoBlobs();
    std::size_t candidates = 7;
    EXPECT_EQ(splinevdb::coefficientRegion(
                  *g, [](float lo, float hi) { return lo <= 0.0f && 0.0f <= hi; }, candidates),
              nullptr);
    EXPECT_EQ(candidates, 0u);
}

TEST(CoefficientRegion, KeepsTheBlocksThatCanCrossAndTheirNeighbours)
{
    auto g = twoBlobs();
    std::size_t candidates = 0;
    const auto region = splinevdb::coefficientRegion(*g, crossesHalf, candidates);
    ASSERT_TRUE(region);
    EXPECT_GT(candidates, 0u);
    EXPECT_LT(candidates, g->tree().leafCount()); // the faint blob's leaves are not candidates
    const auto acc = region->getConstAccessor();
    // every voxel where the data crosses 0.5 within a cell is in the region, with 3 voxels around
    // it
    for (auto it = g->cbeginValueOn(); it; ++it) {
        if (std::abs(*it - 0.5f) > 0.1f) continue;
        for (int d = -3; d <= 3; d += 3)
            EXPECT_TRUE(acc.isValueOn(it.getCoord().offsetBy(d)))
                << it.getCoord() << " offset " << d;
    }
    // the faint blob, 64 voxels away, is not
    EXPECT_FALSE(acc.isValueOn(Coord(72, 8, 8)));
}

TEST(CoefficientRegion, FullBuildLeavesCoverTheDataDilatedByTheHalo)
{
    auto g = twoBlobs();
    const std::size_t data = g->tree().leafCount();
    EXPECT_EQ(splinevdb::fullBuildLeaves(*g, 0), data);
    EXPECT_GT(splinevdb::fullBuildLeaves(*g, 8), data);
    // a build without region makes exactly these leaves
    splinevdb::CoefficientOptions opt;
    const int H = splinevdb::coefficientHalo(opt.relTolerance);
    EXPECT_EQ(splinevdb::fullBuildLeaves(*g, H),
              splinevdb::buildCoefficients(*g, opt)->tree().leafCount())
        << "H " << H;
}

TEST(CoefficientRegion, DroppedLeavesReadAsTheData)
{
    auto g = twoBlobs();
    std::size_t candidates = 0;
    const auto region = splinevdb::coefficientRegion(*g, crossesHalf, candidates);
    ASSERT_TRUE(region);
    splinevdb::CoefficientOptions opt;
    opt.region = region.get();
    auto coeff = splinevdb::buildCoefficients(*g, opt);
    // before the fill, the faint blob reads as the background in the coefficients
    EXPECT_EQ(coeff->getConstAccessor().getValue(Coord(72, 8, 8)), 0.0f);
    const std::size_t replaced = splinevdb::fillDroppedLeaves(*coeff, *g);
    EXPECT_GT(replaced, 0u);
    const auto c = coeff->getConstAccessor();
    const auto d = g->getConstAccessor();
    for (int i = 66; i <= 78; ++i)
        for (int j = 2; j <= 14; ++j)
            for (int k = 2; k <= 14; ++k)
                ASSERT_EQ(c.getValue(Coord(i, j, k)), d.getValue(Coord(i, j, k))) << Coord(i, j, k);
    // the computed leaves keep their coefficients: at the bright blob's centre the interpolating
    // coefficient differs from the sample (the spline is prefiltered there)
    EXPECT_NE(c.getValue(Coord(8, 8, 8)), d.getValue(Coord(8, 8, 8)));
}
