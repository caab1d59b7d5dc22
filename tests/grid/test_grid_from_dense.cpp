// DenseVolume geometry (makeTransform) and the dense <-> sparse grid copies.
#include <splinevdb/grid/DenseVolume.h>
#include <splinevdb/grid/GridFromDense.h>
#include <splinevdb/util/Error.h>

#include <gtest/gtest.h>

#include <openvdb/math/Maps.h>

#include <cmath>
#include <limits>
#include <random>

using namespace splinevdb;

namespace {

DenseVolume rampVolume(std::size_t nx, std::size_t ny, std::size_t nz)
{
    DenseVolume v;
    v.dims = {{nx, ny, nz}};
    v.values.resize(nx * ny * nz);
    for (std::size_t k = 0; k < nz; ++k)
        for (std::size_t j = 0; j < ny; ++j)
            for (std::size_t i = 0; i < nx; ++i) v.at(i, j, k) = float(i + 10 * j + 100 * k);
    v.sourceFile = "ramp.raw";
    return v;
}

openvdb::Vec3d expectedWorld(const VolumeGeometry& g, const openvdb::Vec3d& ijk)
{
    const openvdb::Vec3d s(g.spacing[0] * ijk[0], g.spacing[1] * ijk[1], g.spacing[2] * ijk[2]);
    // column vectors: direction's columns are the axis directions
    return g.origin + g.direction * s;
}

struct StopAt : openvdb::util::NullInterrupter {
    int calls = 0;
    bool wasInterrupted(int) override { return ++calls > 1; }
};

} // namespace

TEST(MakeTransform, IdentityDirectionGivesScaleTranslateMap)
{
    VolumeGeometry g;
    g.spacing = {0.5, 2.0, 3.0};
    g.origin = {10.0, -20.0, 30.0};
    const auto xf = makeTransform(g);
    EXPECT_EQ(xf->mapType(), openvdb::math::ScaleTranslateMap::mapType());
    for (const openvdb::Vec3d ijk :
         {openvdb::Vec3d(0, 0, 0), openvdb::Vec3d(1, 2, 3), openvdb::Vec3d(-4, 7, 11)}) {
        const openvdb::Vec3d w = xf->indexToWorld(ijk), e = expectedWorld(g, ijk);
        for (int a = 0; a < 3; ++a) EXPECT_NEAR(w[a], e[a], 1e-12) << "axis " << a;
    }
    EXPECT_TRUE(xf->voxelSize().eq(g.spacing));
}

TEST(MakeTransform, RotatedDirectionGivesAffineMapWithColumnConvention)
{
    VolumeGeometry g;
    g.spacing = {2.0, 3.0, 4.0};
    g.origin = {1.0, -2.0, 5.0};
    // Rotation by 30 degrees about z, then a permutation, so that a transposition error shows.
    const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
    openvdb::Mat3d rot(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0); // row-major constructor
    openvdb::Mat3d perm(0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    g.direction = rot * perm;
    const auto xf = makeTransform(g);
    EXPECT_EQ(xf->mapType(), openvdb::math::AffineMap::mapType());
    for (const openvdb::Vec3d ijk : {openvdb::Vec3d(1, 0, 0), openvdb::Vec3d(0, 1, 0),
                                     openvdb::Vec3d(0, 0, 1), openvdb::Vec3d(3, -2, 7)}) {
        const openvdb::Vec3d w = xf->indexToWorld(ijk), e = expectedWorld(g, ijk);
        for (int a = 0; a < 3; ++a)
            EXPECT_NEAR(w[a], e[a], 1e-12) << "ijk " << ijk << " axis " << a;
        const openvdb::Vec3d back = xf->worldToIndex(w);
        for (int a = 0; a < 3; ++a) EXPECT_NEAR(back[a], ijk[a], 1e-12);
    }
    // Orthonormal directions: the voxel size is the spacing.
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(xf->voxelSize()[a], g.spacing[a], 1e-12);
}

TEST(MakeTransform, RejectsInvalidSpacingAndSingularDirections)
{
    const double bad[] = {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(),
                          std::numeric_limits<double>::infinity()};
    for (double b : bad) {
        VolumeGeometry g;
        g.spacing = {1.0, b, 1.0};
        EXPECT_THROW(makeTransform(g), Error) << "spacing " << b;
    }
    VolumeGeometry g;
    g.origin = {0.0, std::numeric_limits<double>::infinity(), 0.0};
    EXPECT_THROW(makeTransform(g), Error);
    VolumeGeometry singular;
    singular.direction = openvdb::Mat3d(1.0, 2.0, 0.0, 2.0, 4.0, 0.0, 0.0, 0.0, 1.0);
    try {
        makeTransform(singular);
        FAIL() << "a singular direction matrix was accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("singular"), std::string::npos) << e.what();
    }
    // Tiny but non-singular (scaled) directions are fine.
    VolumeGeometry tiny;
    tiny.direction = openvdb::Mat3d::identity() * 1e-3;
    tiny.direction(0, 1) = 1e-4;
    EXPECT_NO_THROW(makeTransform(tiny));
}

TEST(GridFromDense, VoxelIJKHoldsElementIJK)
{
    // nz = 50 spans several z slabs of the copy; odd sizes cross leaf boundaries.
    DenseVolume v = rampVolume(21, 13, 50);
    v.values[0] = 0.0f; // equals the background: inactive
    GridOptions opt;
    opt.name = "ramp";
    const auto grid = gridFromDense(v, opt);
    EXPECT_EQ(grid->getName(), "ramp");
    EXPECT_EQ(grid->getGridClass(), openvdb::GRID_FOG_VOLUME);
    EXPECT_EQ(grid->activeVoxelCount(), openvdb::Index64(v.size() - 1));
    auto acc = grid->getConstAccessor();
    for (std::size_t k = 0; k < 50; ++k)
        for (std::size_t j = 0; j < 13; ++j)
            for (std::size_t i = 0; i < 21; ++i)
                ASSERT_EQ(acc.getValue(openvdb::Coord(int(i), int(j), int(k))), v.at(i, j, k))
                    << i << "," << j << "," << k;
    EXPECT_FALSE(acc.isValueOn(openvdb::Coord(0, 0, 0)));
    EXPECT_EQ(acc.getValue(openvdb::Coord(21, 0, 0)), 0.0f);
    EXPECT_EQ(grid->evalActiveVoxelBoundingBox(),
              openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(20, 12, 49)));
}

TEST(GridFromDense, ToleranceBackgroundClassAndTransform)
{
    DenseVolume v;
    v.dims = {{4, 3, 2}};
    v.values = {5.0f, 5.05f, 4.9f, 7.0f, 5.0f, 5.0f, 5.0f, 5.0f, 5.0f, 5.0f, 5.0f, 5.0f,
                5.0f, 5.0f,  5.0f, 5.0f, 5.0f, 5.0f, 5.0f, 5.0f, 5.0f, 5.0f, 5.0f, -1.0f};
    v.geometry.spacing = {2.0, 2.0, 2.0};
    v.geometry.origin = {1.0, 2.0, 3.0};
    GridOptions opt;
    opt.background = 5.0f;
    opt.tolerance = 0.2f;
    opt.gridClass = openvdb::GRID_UNKNOWN;
    const auto grid = gridFromDense(v, opt);
    EXPECT_EQ(grid->background(), 5.0f);
    EXPECT_EQ(grid->getGridClass(), openvdb::GRID_UNKNOWN);
    EXPECT_EQ(grid->activeVoxelCount(), 2u); // 7 and -1; 5.05 and 4.9 are within 0.2
    auto acc = grid->getConstAccessor();
    EXPECT_TRUE(acc.isValueOn(openvdb::Coord(3, 0, 0)));
    EXPECT_TRUE(acc.isValueOn(openvdb::Coord(3, 2, 1)));
    EXPECT_EQ(acc.getValue(openvdb::Coord(1, 0, 0)), 5.0f);
    const openvdb::Vec3d w = grid->indexToWorld(openvdb::Vec3d(1, 2, 3));
    EXPECT_TRUE(w.eq(openvdb::Vec3d(3.0, 6.0, 9.0))) << w;
}

TEST(GridFromDense, NonFiniteSamplesFollowThePolicy)
{
    DenseVolume v = rampVolume(4, 3, 3);
    v.at(2, 1, 2) = std::numeric_limits<float>::quiet_NaN();
    v.at(1, 2, 1) = std::numeric_limits<float>::infinity();
    v.at(3, 0, 2) = -std::numeric_limits<float>::infinity();
    const NonFiniteReport rep = findNonFinite(v);
    EXPECT_EQ(rep.count, 3u);
    EXPECT_EQ(rep.first, (std::array<std::size_t, 3>{{1, 2, 1}})); // first in x-fastest order
    try {
        gridFromDense(v);
        FAIL() << "non-finite input accepted by default";
    } catch (const Error& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("ramp.raw"), std::string::npos) << m;
        EXPECT_NE(m.find("3 non-finite"), std::string::npos) << m;
        EXPECT_NE(m.find("(1,2,1)"), std::string::npos) << m;
    }
    GridOptions zero;
    zero.nonFinite = NonFinitePolicy::Zero;
    zero.background = -7.0f;
    auto g = gridFromDense(v, zero);
    EXPECT_EQ(g->tree().getValue(openvdb::Coord(2, 1, 2)), 0.0f);
    EXPECT_EQ(g->tree().getValue(openvdb::Coord(1, 1, 1)), v.at(1, 1, 1));
    GridOptions bg = zero;
    bg.nonFinite = NonFinitePolicy::Background;
    g = gridFromDense(v, bg);
    EXPECT_EQ(g->tree().getValue(openvdb::Coord(1, 2, 1)), -7.0f);
    EXPECT_FALSE(g->tree().isValueOn(openvdb::Coord(1, 2, 1)));
    EXPECT_TRUE(std::isinf(v.at(1, 2, 1))) << "the input must not be modified";
}

TEST(GridFromDense, RejectsEmptyAndInconsistentVolumes)
{
    DenseVolume empty;
    empty.sourceFile = "e.npy";
    EXPECT_THROW(gridFromDense(empty), Error);
    DenseVolume wrong = rampVolume(3, 3, 3);
    wrong.values.pop_back();
    EXPECT_THROW(gridFromDense(wrong), Error);
    DenseVolume v = rampVolume(2, 2, 2);
    v.geometry.spacing = {1.0, 0.0, 1.0};
    try {
        gridFromDense(v);
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(e.file(), "ramp.raw");
    }
}

TEST(GridFromDense, ViewOfOutsideBufferGivesTheGridOfTheVolume)
{
    DenseVolume v = rampVolume(9, 7, 20); // more than one leaf slab along z
    v.geometry.spacing = {0.5, 2.0, 1.5};
    v.geometry.origin = {1.0, -2.0, 3.0};
    v.at(4, 3, 11) = 0.0f;                      // background: inactive
    const std::vector<float> buffer = v.values; // held elsewhere, as a numpy array's buffer is
    DenseVolumeView view;
    view.values = buffer.data();
    view.dims = v.dims;
    view.geometry = v.geometry;
    GridOptions opt;
    opt.name = "viewed";
    const auto a = gridFromDense(v, opt), b = gridFromDense(view, opt);
    EXPECT_EQ(b->getName(), "viewed");
    EXPECT_EQ(b->transform(), a->transform());
    EXPECT_EQ(b->activeVoxelCount(), a->activeVoxelCount());
    EXPECT_EQ(b->activeVoxelCount(), v.size() - 2); // voxel (0,0,0) holds 0 too
    for (int k = -1; k <= 20; ++k)                  // the volume and one voxel around it
        for (int j = -1; j <= 7; ++j)
            for (int i = -1; i <= 9; ++i) {
                const openvdb::Coord c(i, j, k);
                ASSERT_EQ(b->tree().getValue(c), a->tree().getValue(c)) << c;
                ASSERT_EQ(b->tree().isValueOn(c), a->tree().isValueOn(c)) << c;
            }
    EXPECT_EQ(findNonFinite(view).count, 0u);
    std::vector<float> bad = buffer;
    bad[v.index(8, 6, 19)] = std::numeric_limits<float>::quiet_NaN();
    view.values = bad.data();
    view.sourceFile = "array";
    EXPECT_EQ(findNonFinite(view).first, (std::array<std::size_t, 3>{{8, 6, 19}}));
    try {
        gridFromDense(view);
        FAIL() << "non-finite view accepted";
    } catch (const Error& e) {
        EXPECT_EQ(e.file(), "array");
        EXPECT_NE(std::string(e.what()).find("(8,6,19)"), std::string::npos) << e.what();
    }
    view.dims = {{0, 7, 20}};
    EXPECT_THROW(gridFromDense(view), Error);
}

TEST(GridFromDense, InterrupterCancels)
{
    DenseVolume v = rampVolume(8, 8, 64);
    StopAt stop;
    EXPECT_THROW(gridFromDense(v, GridOptions(), &stop), Error);
    EXPECT_GE(stop.calls, 2);
}

TEST(DenseFromGrid, RoundTripsAndFillsOutsideWithBackground)
{
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    DenseVolume v;
    v.dims = {{17, 9, 20}};
    v.values.resize(v.size());
    for (float& x : v.values) x = u(rng);
    GridOptions opt;
    opt.background = 2.0f;
    const auto grid = gridFromDense(v, opt);
    EXPECT_EQ(denseFromGrid(*grid, openvdb::Coord(0), openvdb::Coord(17, 9, 20)), v.values);
    // A box shifted by (-1, 0, 0): column x = -1 is outside the data.
    const auto shifted = denseFromGrid(*grid, openvdb::Coord(-1, 0, 0), openvdb::Coord(3, 2, 1));
    ASSERT_EQ(shifted.size(), 6u);
    EXPECT_EQ(shifted[0], 2.0f);
    EXPECT_EQ(shifted[1], v.at(0, 0, 0));
    EXPECT_EQ(shifted[5], v.at(1, 1, 0));
    EXPECT_THROW(denseFromGrid(*grid, openvdb::Coord(0), openvdb::Coord(0, 1, 1)), Error);
}
