// Grids made from functions for the tests (header-only).
#pragma once

#include <openvdb/openvdb.h>

#include <functional>
#include <random>
#include <vector>

namespace fixtures {

/// A FloatGrid with voxel (i,j,k) = f(i,j,k) over [lo, hi] (inclusive), background b, unit voxels.
inline openvdb::FloatGrid::Ptr gridFromFunction(const std::function<double(int, int, int)>& f,
                                                const openvdb::Coord& lo, const openvdb::Coord& hi,
                                                float background = 0.0f)
{
    openvdb::initialize();
    auto grid = openvdb::FloatGrid::create(background);
    auto acc = grid->getAccessor();
    for (int i = lo.x(); i <= hi.x(); ++i)
        for (int j = lo.y(); j <= hi.y(); ++j)
            for (int k = lo.z(); k <= hi.z(); ++k)
                acc.setValue(openvdb::Coord(i, j, k), float(f(i, j, k)));
    return grid;
}

/// Uniform random points in the index box [lo, hi]^3.
inline std::vector<openvdb::Vec3d> randomPoints(std::size_t n, const openvdb::Vec3d& lo,
                                                const openvdb::Vec3d& hi, unsigned seed = 1)
{
    std::mt19937_64 rng(seed);
    std::vector<openvdb::Vec3d> p(n);
    for (auto& q : p)
        for (int a = 0; a < 3; ++a)
            q[a] = std::uniform_real_distribution<double>(lo[a], hi[a])(rng);
    return p;
}

} // namespace fixtures
