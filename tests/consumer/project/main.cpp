// A user's program: builds a grid, its B-spline coefficients, and checks that the
// interpolating spline returns the data at a voxel centre.
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/Version.h>

#include <cmath>
#include <cstdio>

int main()
{
    openvdb::initialize();
    auto grid = openvdb::FloatGrid::create(0.0f);
    auto acc = grid->getAccessor();
    for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j)
            for (int k = 0; k < 6; ++k) acc.setValue(openvdb::Coord(i, j, k), float(i * j + k));
    auto coeffs = splinevdb::buildCoefficients(*grid);
    splinevdb::Sampler s(*grid, coeffs.get(), splinevdb::Filter::BSplineInterp, splinevdb::Gradient::Analytic);
    const float v = s.value(openvdb::Vec3d(2, 3, 4));
    std::printf("splinevdb %s: value %g (expected 10)\n", SPLINEVDB_VERSION, v);
    if (std::abs(v - 10.0f) > 1e-4f) return 1;
    std::printf("interpolation ok\n");
    return 0;
}
