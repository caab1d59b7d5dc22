// Shared by the march tests: small scenes (a level-set sphere, fog blobs, holes, crossing slabs),
// image comparisons, and the skip = no-skip check.
#pragma once

#include "TestSupport.h"

#include <splinevdb/io/VdbFile.h>
#include <splinevdb/march/Render.h>
#include <splinevdb/march/RayMarcher.h>

#include <gtest/gtest.h>
#include <openvdb/tools/LevelSetSphere.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace marchtest {

using namespace splinevdb;

inline openvdb::FloatGrid::Ptr sphere(float radius, float voxel = 1.0f, float halfWidth = 3.0f,
                                      openvdb::Vec3f centre = openvdb::Vec3f(0.0f))
{
    initialize();
    auto g =
        openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(radius, centre, voxel, halfWidth);
    g->setName("sphere");
    return g;
}

/// A Gaussian density blob plus, optionally, a constant 128^3 tile of density far from it.
inline openvdb::FloatGrid::Ptr fogBlob(bool withTile)
{
    initialize();
    auto g = openvdb::FloatGrid::create(0.0f);
    g->setName("density");
    g->setGridClass(openvdb::GRID_FOG_VOLUME);
    auto acc = g->getAccessor();
    for (int i = -20; i <= 20; ++i)
        for (int j = -20; j <= 20; ++j)
            for (int k = -20; k <= 20; ++k) {
                const double r2 = (i * i + 1.5 * j * j + k * k) / 100.0;
                const float v = float(std::exp(-r2)
                                      + 0.3 * std::exp(-((i - 8) * (i - 8) + j * j + k * k) / 9.0));
                if (v > 0.01f) acc.setValue(openvdb::Coord(i, j, k), v);
            }
    if (withTile) g->tree().addTile(2, openvdb::Coord(128, 0, 0), 0.4f, true); // 128^3
    return g;
}

/// Ones with 2^3 holes of zeros: where the inner 2^3 of a cubic stencil is a hole, a sample at a
/// voxel corner is 1 - (5/6)^3 = 0.42, exactly the cubic bound of bspline-approx there (the
/// corner's Bezier control point).
inline openvdb::FloatGrid::Ptr holesGrid()
{
    auto g = openvdb::FloatGrid::create(0.0f);
    auto acc = g->getAccessor();
    for (int i = -12; i < 12; ++i)
        for (int j = -12; j < 12; ++j)
            for (int k = -12; k < 12; ++k)
                if (!((i + 20) % 5 < 2 && (j + 20) % 5 < 2 && (k + 20) % 5 < 2))
                    acc.setValue(openvdb::Coord(i, j, k), 1.0f);
    return g;
}

/// 10 where at least two of the indices are outer ones of the stencils at multiples of 6, 0 on
/// their crosses: a corner sample there is 10 (3 (1/6)^2 (5/6) + (1/6)^3) = 0.74, exactly the
/// cubic bound (the greatest Bezier control point of the position's piece is that corner's).
inline openvdb::FloatGrid::Ptr crossesGrid()
{
    auto g = openvdb::FloatGrid::create(0.0f);
    auto acc = g->getAccessor();
    auto outer = [](int i) { return (i + 60) % 6 >= 2; };
    for (int i = -12; i < 12; ++i)
        for (int j = -12; j < 12; ++j)
            for (int k = -12; k < 12; ++k)
                if (int(outer(i)) + int(outer(j)) + int(outer(k)) >= 2)
                    acc.setValue(openvdb::Coord(i, j, k), 10.0f);
    return g;
}

inline bool allFinite(const RenderImage& img)
{
    for (float v : img.rgba) {
        if (!std::isfinite(v)) return false;
    }
    for (float v : img.normal) {
        if (!std::isfinite(v)) return false;
    }
    for (float v : img.depth) {
        if (std::isnan(v)) return false;
    }
    return true;
}

inline double maxDiff(const RenderImage& a, const RenderImage& b)
{
    EXPECT_EQ(a.rgba.size(), b.rgba.size());
    double m = 0.0;
    for (std::size_t i = 0; i < a.rgba.size() && i < b.rgba.size(); ++i)
        m = std::max(m, double(std::abs(a.rgba[i] - b.rgba[i])));
    return m;
}

inline double coverage(const RenderImage& img)
{
    double s = 0.0;
    for (std::size_t i = 3; i < img.rgba.size(); i += 4) s += img.rgba[i];
    return s / (img.rgba.size() / 4);
}

struct Scene {
    std::string name;
    openvdb::FloatGrid::Ptr grid;
    RenderOptions opt;
};

inline void expectSkipMatchesNoSkip(const Scene& s, bool expectSkipping = true)
{
    SCOPED_TRACE(s.name);
    RenderOptions a = s.opt, b = s.opt;
    a.skip = true;
    b.skip = false;
    RenderStats sa, sb;
    const RenderImage ia = render(*s.grid, nullptr, a, &sa);
    const RenderImage ib = render(*s.grid, nullptr, b, &sb);
    EXPECT_LE(maxDiff(ia, ib), 1e-6);
    EXPECT_TRUE(allFinite(ia));
    EXPECT_EQ(sa.nonFinitePixels, 0u);
    EXPECT_GT(coverage(ia), 0.001) << "the scene renders something";
    // The samples that add colour (non-zero opacity, iso hits) are all evaluated with skipping too.
    EXPECT_EQ(sa.rays.visible, sb.rays.visible);
    if (sa.mode != RenderMode::Mip) {
        EXPECT_GT(sb.rays.visible, 0u);
    }
    if (expectSkipping) {
        EXPECT_LT(sa.rays.samples, sb.rays.samples) << "skipping skipped samples";
    }
    EXPECT_LT(sa.rays.lengthMarched, sa.rays.lengthInBounds + 1e-9);
}

inline RenderOptions small(int res = 64)
{
    RenderOptions o;
    o.camera.width = o.camera.height = res;
    o.threads = 2;
    return o;
}

} // namespace marchtest
