// Index-to-world transforms of dense volumes.
#include <splinevdb/grid/DenseVolume.h>
#include <splinevdb/util/Error.h>

#include <openvdb/math/Maps.h>

#include <cmath>
#include <sstream>

namespace splinevdb {

namespace {

std::string vecText(const openvdb::Vec3d& v)
{
    std::ostringstream s;
    s.precision(9);
    s << v[0] << "," << v[1] << "," << v[2];
    return s.str();
}

} // namespace

openvdb::math::Transform::Ptr makeTransform(const VolumeGeometry& g)
{
    for (int a = 0; a < 3; ++a) {
        if (!std::isfinite(g.spacing[a]) || !(g.spacing[a] > 0.0))
            throw Error("invalid voxel spacing " + vecText(g.spacing)
                        + ": expected three finite values greater than 0");
        if (!std::isfinite(g.origin[a]))
            throw Error("invalid origin " + vecText(g.origin) + ": expected three finite values");
    }
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
            if (!std::isfinite(g.direction(r, c)))
                throw Error("invalid direction matrix: expected finite entries");
    // OpenVDB 10 refuses maps whose determinant is below 3e-15 (math::Tolerance<double>),
    // e.g. 1e-6 voxels given in metres: say so instead of failing inside OpenVDB.
    const double volume = g.spacing[0] * g.spacing[1] * g.spacing[2];
    if (volume < 3.0 * openvdb::math::Tolerance<double>::value())
        throw Error("voxel size " + vecText(g.spacing) + " is too small for OpenVDB (voxel volume "
                    + std::to_string(volume)
                    + " below its limit 3e-15): express the spacing in smaller units, "
                      "e.g. micrometres instead of metres");

    if (g.direction.eq(openvdb::Mat3d::identity())) {
        openvdb::math::MapBase::Ptr map(new openvdb::math::ScaleTranslateMap(g.spacing, g.origin));
        return openvdb::math::Transform::Ptr(new openvdb::math::Transform(map));
    }

    // Singularity test relative to the column lengths, so it does not depend on the units.
    double norms = 1.0;
    for (int c = 0; c < 3; ++c) {
        const double n =
            openvdb::Vec3d(g.direction(0, c), g.direction(1, c), g.direction(2, c)).length();
        norms *= n;
    }
    const double det = g.direction.det();
    if (!(norms > 0.0) || !(std::abs(det) > 1e-12 * norms))
        throw Error("singular direction matrix (determinant " + std::to_string(det)
                    + "): expected three linearly independent axis directions");

    // Column-vector form: world = origin + D * diag(spacing) * ijk.  OpenVDB multiplies
    // row vectors on the left (world = ijk * M), so M holds the transpose.
    openvdb::Mat3d a;
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) a(r, c) = g.direction(r, c) * g.spacing[c];
    openvdb::Mat4d m = openvdb::Mat4d::identity();
    m.setMat3(a.transpose());
    m.setTranslation(g.origin);
    openvdb::math::MapBase::Ptr map(new openvdb::math::AffineMap(m));
    return openvdb::math::Transform::Ptr(new openvdb::math::Transform(map));
}

} // namespace splinevdb
