/// @file Bindings.h
/// @brief What the files of the Python module share: the wrapped objects, argument errors,
/// numpy point arrays, and the functions that register each part of the module.
///
/// @code
/// PYBIND11_MODULE(splinevdb, m)
/// {
///     splinevdb::pymodule::bindGrids(m);
///     splinevdb::pymodule::bindSampler(m);
/// }
/// @endcode
#pragma once

#include <splinevdb/util/Error.h>
#include <splinevdb/util/Heap.h>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h> // in every file of the module: the STL casters must be the same everywhere

#include <openvdb/openvdb.h>

#include <array>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace splinevdb {
namespace pymodule {

namespace py = pybind11;

/// Raised from C++ to become ValueError (bad arguments).
struct ArgumentError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

[[noreturn]] inline void badArgument(const std::string& what) { throw ArgumentError(what); }

/// Sets the Python error of a splinevdb::Error: OSError when it names a file, else ValueError.
void raiseLibraryError(const Error& e);
/// @a x with 9 significant digits.
std::string numText(double x);
/// "(x, y, z)" of three doubles.
std::string pointText(const double* p);

/// A FloatGrid shared with Python.
struct PyGrid {
    openvdb::FloatGrid::Ptr grid;
};

/// A grid's index-to-world transform (shared with the grid).
struct PyTransform {
    openvdb::math::Transform::Ptr xform;
};

/// Axis order of a numpy array: which numpy axis holds x, y and z.
std::array<int, 3> numpyAxesOf(const std::string& axes);

/// The points of an (N, 3) array as doubles: the array's own buffer when it is C-contiguous
/// native float64 (three doubles per row, a Vec3d), else a converted copy.
struct Points {
    py::array array;                   ///< keeps the buffer alive
    std::unique_ptr<LargeBuffer> copy; ///< the converted copy, if any
    const openvdb::Vec3d* data = nullptr;
    std::size_t size = 0;
};

/// An uninitialised float32 array of @a shape on a LargeBuffer (huge pages for big results).
py::array_t<float> newFloatArray(const std::vector<py::ssize_t>& shape);
/// The points of an (N, 3) array; refuses anything else and non-finite coordinates.
Points pointsOf(py::handle obj, const char* what);
/// Three numbers of a Python sequence.
openvdb::Vec3d tripleOf(py::handle obj, const char* what);

/// Registers Transform, Grid, from_numpy, read and write.
void bindGrids(py::module_& m);
/// Registers render and convert.
void bindRender(py::module_& m);
/// Registers Sampler.
void bindSampler(py::module_& m);

} // namespace pymodule
} // namespace splinevdb
