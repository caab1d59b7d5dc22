/// @file DenseVolume.h
/// @brief A dense scalar volume in memory (x fastest) with its world geometry.
///
/// Conventions used throughout splinevdb: voxel centres sit at integer index
/// coordinates; element (i,j,k) of a dense array is at i + nx*(j + ny*k) (x
/// fastest) and becomes VDB voxel (i,j,k); world = origin + direction * (index * spacing),
/// so the origin is the world position of the centre of voxel (0,0,0).
/// @par Example
/// @code
/// splinevdb::DenseVolume v;
/// v.dims = {{64, 64, 32}};
/// v.values.assign(v.size(), 0.0f);
/// v.at(10, 20, 5) = 1.0f;                            // element i + nx*(j + ny*k)
/// v.geometry.spacing = openvdb::Vec3d(0.5, 0.5, 2.0); // mm
/// openvdb::math::Transform::Ptr xform = splinevdb::makeTransform(v.geometry);
/// @endcode
#pragma once

#include <openvdb/math/Mat3.h>
#include <openvdb/math/Transform.h>
#include <openvdb/math/Vec3.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace splinevdb {

/// @brief Index-to-world geometry of a dense volume.
struct VolumeGeometry {
    openvdb::Vec3d spacing{1.0, 1.0, 1.0}; ///< voxel size along each index axis (world units)
    openvdb::Vec3d origin{0.0, 0.0, 0.0};  ///< world position of the centre of voxel (0,0,0)
    /// columns: world direction of the index axes i, j, k
    openvdb::Mat3d direction = openvdb::Mat3d::identity();
};

/// @brief Builds the OpenVDB transform of @a g: a scale-translate map, or an affine map when the
/// directions are not the identity.
/// @throws splinevdb::Error for zero, negative or non-finite spacing, or a singular direction
/// matrix.
openvdb::math::Transform::Ptr makeTransform(const VolumeGeometry& g);

/// @brief A dense float volume, x fastest, with the provenance of its values.
struct DenseVolume {
    std::array<std::size_t, 3> dims{{0, 0, 0}}; ///< number of samples along x, y, z
    std::vector<float> values;                  ///< nx*ny*nz samples, x fastest
    VolumeGeometry geometry;                    ///< index-to-world geometry
    std::string sourceFile;   ///< file the values came from (for messages and metadata)
    std::string sourceFormat; ///< e.g. "raw", "npy"
    std::string sourceType;   ///< element type in the file, e.g. "i16"
    std::string space;        ///< world convention of the geometry: "RAS", "LPS" or "" (unknown)
    std::string fileSpace;    ///< world convention the file stated ("RAS", "LPS", "LAS" or "")
    std::string units;        ///< world units stated by the file (e.g. "mm"), "" if none
    /// value scaling the reader applied (file value * slope + intercept)
    double rescaleSlope = 1.0;
    double rescaleIntercept = 0.0; ///< value offset the reader applied

    /// @brief Number of samples.
    std::size_t size() const { return dims[0] * dims[1] * dims[2]; }
    /// @brief Linear index of element (i,j,k).
    std::size_t index(std::size_t i, std::size_t j, std::size_t k) const
    {
        return i + dims[0] * (j + dims[1] * k);
    }
    /// @brief Element (i,j,k).
    float& at(std::size_t i, std::size_t j, std::size_t k) { return values[index(i, j, k)]; }
    /// @brief Element (i,j,k).
    float at(std::size_t i, std::size_t j, std::size_t k) const { return values[index(i, j, k)]; }
};

} // namespace splinevdb
