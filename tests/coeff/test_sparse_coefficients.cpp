// Sparse coefficient grids: equal to the global dense transform within the
// tolerance, topology bounded by the dilated data, tiles and level sets,
// metadata, non-finite data.
#include <splinevdb/coeff/Prefilter.h>
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/util/Error.h>

#include "GridFixtures.h"
#include "TestSupport.h"

#include <gtest/gtest.h>
#include <openvdb/tools/LevelSetSphere.h>

#include <cfloat>
#include <cmath>
#include <limits>
#include <set>
#include <tuple>

using namespace splinevdb;
using openvdb::Coord;

namespace {

/// A sparse blob: random values inside a ball of radius r around c, background elsewhere
/// (inactive).
openvdb::FloatGrid::Ptr blob(const Coord& c, int r, float background, unsigned seed)
{
    auto grid = openvdb::FloatGrid::create(background);
    auto acc = grid->getAccessor();
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> U(-1.0f, 2.0f);
    for (int i = -r; i <= r; ++i)
        for (int j = -r; j <= r; ++j)
            for (int k = -r; k <= r; ++k)
                if (i * i + j * j + k * k <= r * r) acc.setValue(c.offsetBy(i, j, k), U(rng));
    return grid;
}

struct DenseComparison {
    double maxError = 0;       ///< max |sparse - dense| over the box
    double maxCoefficient = 0; ///< max |dense coefficient - background|
    /// Allowed error: the truncation tolerance plus the rounding of float storage.
    double allowed(double tol, double range) const
    {
        return tol * range + 4 * FLT_EPSILON * maxCoefficient;
    }
};

/// Dense global transform (double) of a grid's field over box [lo, hi], the field
/// continued by its background outside the box (the box must contain all of the
/// field that differs from the background).
/// Only coefficients inside @a only (when given) are compared.
DenseComparison compareToDense(const openvdb::FloatGrid& data, const openvdb::FloatGrid& coeffs,
                               const Coord& lo, const Coord& hi,
                               const openvdb::CoordBBox* only = nullptr)
{
    const Coord dim = hi - lo + Coord(1);
    std::vector<double> vol(std::size_t(dim.x()) * dim.y() * dim.z());
    auto acc = data.getConstAccessor();
    for (int k = 0; k < dim.z(); ++k)
        for (int j = 0; j < dim.y(); ++j)
            for (int i = 0; i < dim.x(); ++i)
                vol[i + std::size_t(dim.x()) * (j + std::size_t(dim.y()) * k)] =
                    acc.getValue(lo.offsetBy(i, j, k));
    PrefilterOptions o;
    o.boundary = Boundary::Constant;
    o.background = data.background();
    prefilterVolume(vol.data(), std::size_t(dim.x()), std::size_t(dim.y()), std::size_t(dim.z()),
                    o);
    auto cacc = coeffs.getConstAccessor();
    DenseComparison r;
    for (int k = 0; k < dim.z(); ++k)
        for (int j = 0; j < dim.y(); ++j)
            for (int i = 0; i < dim.x(); ++i) {
                const double d = vol[i + std::size_t(dim.x()) * (j + std::size_t(dim.y()) * k)];
                if (only && !only->isInside(lo.offsetBy(i, j, k))) continue;
                r.maxError =
                    std::max(r.maxError, std::abs(double(cacc.getValue(lo.offsetBy(i, j, k))) - d));
                r.maxCoefficient = std::max(r.maxCoefficient, std::abs(d - data.background()));
            }
    return r;
}

} // namespace

TEST(SparseCoefficients, EqualToGlobalDenseTransformWithinTolerance)
{
    openvdb::initialize();
    auto data = blob(Coord(3, -5, 10), 9, 0.3f, 1);
    const double range = dataRange(*data);
    EXPECT_NEAR(range, 1.7, 0.05); // values in [-1, 2] around background 0.3
    for (double tol : {1e-3, 1e-4, 1e-6}) {
        CoefficientOptions o;
        o.relTolerance = tol;
        auto coeffs = buildCoefficients(*data, o);
        const int H = coefficientHalo(tol);
        // the dense box reaches 40 voxels beyond the data: beyond the halo the
        // dense coefficients are not stored, and must be within tolerance of b
        const DenseComparison c =
            compareToDense(*data, *coeffs, Coord(3 - 9 - 40, -5 - 9 - 40, 10 - 9 - 40),
                           Coord(3 + 9 + 40, -5 + 9 + 40, 10 + 9 + 40));
        EXPECT_LE(c.maxError, c.allowed(tol, range)) << "tolerance " << tol << " halo " << H;
        EXPECT_EQ(coeffs->background(), 0.3f);
        CoefficientInfo info;
        ASSERT_TRUE(coefficientInfo(*coeffs, info));
        EXPECT_EQ(info.halo, H);
        EXPECT_EQ(info.sourceGrid, data->getName());
        EXPECT_DOUBLE_EQ(info.relTolerance, tol);
    }
}

TEST(SparseCoefficients, SeparateBlobsGiveSeveralRunsPerLine)
{
    // Blobs apart along x, y and z (gaps of several leaves): lines through the output carry
    // several runs each, and slabs and columns hold runs of different lengths. Every
    // coefficient still equals the global dense transform within the tolerance.
    openvdb::initialize();
    auto data = blob(Coord(0, 0, 0), 6, -0.2f, 11);
    for (const Coord& c :
         {Coord(70, 3, -2), Coord(-4, 66, 5), Coord(2, -5, 71), Coord(64, 60, 0)}) {
        auto other = blob(c, 5, -0.2f, unsigned(c.x() + c.y() + c.z()));
        auto acc = data->getAccessor();
        for (auto v = other->cbeginValueOn(); v; ++v) acc.setValue(v.getCoord(), *v);
    }
    const double range = dataRange(*data);
    CoefficientOptions o;
    o.relTolerance = 1e-5;
    auto coeffs = buildCoefficients(*data, o);
    const DenseComparison c = compareToDense(*data, *coeffs, Coord(-30), Coord(100));
    EXPECT_LE(c.maxError, c.allowed(o.relTolerance, range));
    EXPECT_GT(c.maxCoefficient, 0.5); // the comparison saw the blobs
}

TEST(SparseCoefficients, TheHaloMeetsTheToleranceWhereTheDataIsCut)
{
    // A full build filters every line through all of the data, so the halo matters where a
    // region of interest cuts the lines short: the data continues beyond the region's blocks
    // and only H voxels of it are read. The error there meets the tolerance, and a halo two
    // voxels thinner does not: the halo is not wastefully wide. The data is the worst case
    // for the cut, a checkerboard (the transform's response alternates in sign).
    openvdb::initialize();
    auto data = openvdb::FloatGrid::create(0.3f);
    {
        auto acc = data->getAccessor();
        for (int i = -26; i <= 34; ++i)
            for (int j = -26; j <= 34; ++j)
                for (int k = -26; k <= 34; ++k)
                    acc.setValue(Coord(i, j, k), 0.3f + (((i + j + k) & 1) ? -1.0f : 1.0f));
    }
    const double range = dataRange(*data);
    const openvdb::CoordBBox leaf(Coord(0), Coord(7));
    auto region = openvdb::MaskGrid::create();
    region->tree().setValueOn(Coord(0));
    const Coord lo(4 - 30 - 30), hi(4 + 30 + 30);
    for (double tol : {1e-3, 1e-4}) {
        CoefficientOptions o;
        o.relTolerance = tol;
        o.region = region.get();
        auto part = buildCoefficients(*data, o);
        ASSERT_EQ(part->tree().leafCount(), 1u);
        const DenseComparison c = compareToDense(*data, *part, lo, hi, &leaf);
        EXPECT_LE(c.maxError, c.allowed(tol, range)) << "tolerance " << tol;
        o.halo = coefficientHalo(tol) - 2;
        auto thin = buildCoefficients(*data, o);
        const DenseComparison t = compareToDense(*data, *thin, lo, hi, &leaf);
        EXPECT_GT(t.maxError, c.allowed(tol, range)) << "tolerance " << tol;
    }
}

TEST(SparseCoefficients, ActiveTopologyIsTheBoxDilatedData)
{
    openvdb::initialize();
    auto data = blob(Coord(0, 0, 0), 3, 0.0f, 2);
    // plus a few isolated voxels far apart
    data->tree().setValue(Coord(40, 0, 0), 1.0f);
    data->tree().setValue(Coord(-33, 17, 90), -1.0f);
    CoefficientOptions o;
    o.relTolerance = 1e-3; // H = 8
    auto coeffs = buildCoefficients(*data, o);
    const int H = coefficientHalo(1e-3);
    std::set<std::tuple<int, int, int>> dilated; // brute force
    for (auto it = data->cbeginValueOn(); it; ++it) {
        const Coord c = it.getCoord();
        for (int i = -H; i <= H; ++i)
            for (int j = -H; j <= H; ++j)
                for (int k = -H; k <= H; ++k) dilated.emplace(c.x() + i, c.y() + j, c.z() + k);
    }
    EXPECT_EQ(coeffs->activeVoxelCount(), openvdb::Index64(dilated.size()));
    for (auto it = coeffs->cbeginValueOn(); it; ++it) {
        const Coord c = it.getCoord();
        ASSERT_TRUE(dilated.count({c.x(), c.y(), c.z()})) << c;
    }
}

TEST(SparseCoefficients, CostFollowsActiveVoxelsNotTheBoundingBox)
{
    openvdb::initialize();
    auto near = blob(Coord(0, 0, 0), 5, 0.0f, 3);
    auto far = blob(Coord(0, 0, 0), 5, 0.0f, 3);
    auto other = blob(Coord(4000, -3000, 2504), 5, 0.0f, 3);
    far->tree().merge(other->tree());
    auto cn = buildCoefficients(*near), cf = buildCoefficients(*far);
    EXPECT_EQ(cf->tree().leafCount(), 2 * cn->tree().leafCount());
    EXPECT_EQ(cf->activeVoxelCount(), 2 * cn->activeVoxelCount());
    EXPECT_LT(cf->memUsage(), 2.2 * cn->memUsage() + 1e6);
    // The far pair's leaf bounding box is too large for the dense dilation bitmap, so its build
    // takes the sorting path: the near blob's coefficients are the same bits either way.
    auto facc = cf->getConstAccessor();
    std::size_t compared = 0;
    for (auto v = cn->cbeginValueOn(); v; ++v, ++compared)
        ASSERT_EQ(facc.getValue(v.getCoord()), *v) << v.getCoord();
    EXPECT_EQ(compared, std::size_t(cn->activeVoxelCount()));
}

TEST(SparseCoefficients, InterpolatesTheDataThroughTheSampler)
{
    openvdb::initialize();
    auto data = blob(Coord(10, 10, 10), 7, -0.5f, 4);
    auto coeffs = buildCoefficients(*data);
    Sampler s(*data, coeffs.get(), Filter::BSplineInterp, Gradient::Analytic);
    auto acc = data->getConstAccessor();
    double err = 0;
    for (int i = 0; i <= 20; ++i)
        for (int j = 0; j <= 20; ++j)
            for (int k = 0; k <= 20; ++k)
                err = std::max(err, double(std::abs(s.value(openvdb::Vec3d(i, j, k))
                                                    - acc.getValue(Coord(i, j, k)))));
    EXPECT_LE(err, 3e-6);
}

TEST(SparseCoefficients, LevelSetWithInteriorTiles)
{
    openvdb::initialize();
    // a narrow-band level set: inside it is -background, held in inactive tiles
    auto ls = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(30.0f, openvdb::Vec3f(0),
                                                                       1.0f, 3.0f);
    CoefficientOptions o;
    o.relTolerance = 1e-4;
    auto coeffs = buildCoefficients(*ls, o);
    const double range = dataRange(*ls);
    EXPECT_NEAR(range, 2 * ls->background(), 1e-6);
    // equal to the dense transform of the field on a box through the centre
    const DenseComparison c = compareToDense(*ls, *coeffs, Coord(-46, -46, -46), Coord(46, 46, 46));
    EXPECT_LE(c.maxError, c.allowed(1e-4, range));
    // deep inside, the coefficients are the interior value, and the spline too
    Sampler s(*ls, coeffs.get(), Filter::BSplineInterp, Gradient::Analytic);
    EXPECT_NEAR(s.value(openvdb::Vec3d(0.3, -2.1, 1.7)), -ls->background(), 1e-5);
    EXPECT_TRUE(coeffs->tree().hasActiveTiles()
                || coeffs->tree().leafCount() < ls->tree().leafCount() * 20);
}

TEST(SparseCoefficients, NonFiniteDataIsRejectedWithTheVoxel)
{
    openvdb::initialize();
    auto data = blob(Coord(0, 0, 0), 3, 0.0f, 5);
    data->tree().setValue(Coord(1, 2, -1), std::numeric_limits<float>::quiet_NaN());
    try {
        buildCoefficients(*data);
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("(1, 2, -1)"), std::string::npos) << e.what();
    }
}

TEST(SparseCoefficients, StoredNextToTheSourceAndFoundAgain)
{
    openvdb::initialize();
    auto data = blob(Coord(0, 0, 0), 4, 0.0f, 6);
    data->setName("density");
    CoefficientOptions o;
    o.relTolerance = 1e-5;
    auto coeffs = buildCoefficients(*data, o);
    EXPECT_EQ(coeffs->getName(), coefficientGridName("density"));
    const std::string path = testsupport::tempDir("coeff_meta") + "/c.vdb";
    {
        openvdb::io::File f(path);
        f.write({data, coeffs});
    }
    openvdb::io::File f(path);
    f.open();
    openvdb::GridPtrVec grids = *f.getGrids();
    EXPECT_TRUE(findCoefficients(grids, "density", 1e-5));
    EXPECT_TRUE(findCoefficients(grids, "density", 1e-3));  // a tighter one serves a looser request
    EXPECT_FALSE(findCoefficients(grids, "density", 1e-7)); // too loose for this request
    EXPECT_FALSE(findCoefficients(grids, "other", 1e-3));
    auto found = findCoefficients(grids, "density", 1e-5);
    EXPECT_EQ(found->activeVoxelCount(), coeffs->activeVoxelCount());
}

TEST(SparseCoefficients, RegionOfInterestComputesOnlyWhatIsAsked)
{
    openvdb::initialize();
    auto data = blob(Coord(0, 0, 0), 12, 0.0f, 7);
    auto full = buildCoefficients(*data);
    // a region covering one 8^3 block only
    auto region = openvdb::MaskGrid::create();
    region->tree().setValueOn(Coord(3, 3, 3));
    CoefficientOptions o;
    o.region = region.get();
    auto part = buildCoefficients(*data, o);
    EXPECT_EQ(part->tree().leafCount(), 1u);
    EXPECT_LT(part->tree().leafCount(), full->tree().leafCount());
    auto pa = part->getConstAccessor();
    auto fa = full->getConstAccessor();
    for (int i = 0; i < 8; ++i)
        for (int j = 0; j < 8; ++j)
            for (int k = 0; k < 8; ++k)
                ASSERT_EQ(pa.getValue(Coord(i, j, k)), fa.getValue(Coord(i, j, k)));
    CoefficientInfo info;
    ASSERT_TRUE(coefficientInfo(*part, info));
    EXPECT_TRUE(info.partial);
    // a partial grid is never reused as the complete one
    EXPECT_FALSE(findCoefficients({part}, data->getName(), 1e-3));
    EXPECT_TRUE(findCoefficients({full}, data->getName(), 1e-3));
}
