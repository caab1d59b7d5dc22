/// @file PointNpy.h
/// @brief NumPy arrays in and out of `splinevdb sample`: points from an (N, 3) .npy array, samples
/// to an (N, 4) float32 .npy array (value, gx, gy, gz per row), both converted in parallel.
///
/// @code
/// std::vector<openvdb::Vec3d> p = pointnpy::readPoints("pts.npy");
/// pointnpy::writeSamples("out.npy", values, gradients, p.size()); // atomic
/// @endcode
#pragma once

#include <openvdb/openvdb.h>

#include <cstddef>
#include <string>
#include <vector>

namespace splinevdb {
namespace pointnpy {

/// @brief True when @a path names a .npy file (by its extension, case-insensitively).
bool isNpyPath(const std::string& path);

/// @brief Row i of the (N, 3) array in @a path is point i (x, y, z); float32 or float64 in either
/// byte order, C or Fortran order; (3,) is one point.
/// @throws splinevdb::Error naming the file: not a .npy array, another dtype or shape, truncated.
std::vector<openvdb::Vec3d> readPoints(const std::string& path);

/// @brief Writes an (n, 4) float32 array in the host's byte order, row i = (values[i],
/// gradients[3i], gradients[3i+1], gradients[3i+2]), through a temporary file renamed at the end.
void writeSamples(const std::string& path, const float* values, const float* gradients,
                  std::size_t n);

} // namespace pointnpy
} // namespace splinevdb
