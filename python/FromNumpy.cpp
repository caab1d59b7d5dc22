// from_numpy: a Grid from a 3-D numpy array (read in place when it is x-fastest float32).
#include "Bindings.h"

#include <splinevdb/grid/GridFromDense.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>

namespace py = pybind11;

namespace splinevdb {
namespace pymodule {

namespace {

/// Copies a strided 3-D array of T into the x-fastest float buffer @a out.
template <typename T>
void gather(const char* base, const std::array<py::ssize_t, 3>& stride,
            const std::array<std::size_t, 3>& n, float* out)
{
    const std::size_t nx = n[0], ny = n[1];
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n[2] * ny),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t kj = r.begin(); kj != r.end(); ++kj) {
                              const std::size_t k = kj / ny, j = kj % ny;
                              const char* row =
                                  base + py::ssize_t(k) * stride[2] + py::ssize_t(j) * stride[1];
                              float* o = out + kj * nx;
                              for (std::size_t i = 0; i < nx; ++i) {
                                  T v;
                                  std::memcpy(&v, row + py::ssize_t(i) * stride[0], sizeof(T));
                                  o[i] = float(v);
                              }
                          }
                      });
}

/// The first float64 sample beyond the float range (x-fastest linear index), or npos.
std::size_t firstOutOfFloatRange(const char* base, const std::array<py::ssize_t, 3>& stride,
                                 const std::array<std::size_t, 3>& n)
{
    const std::size_t none = std::numeric_limits<std::size_t>::max();
    const double lim = double(std::numeric_limits<float>::max());
    return tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, n[2] * n[1]), none,
        [&](const tbb::blocked_range<std::size_t>& r, std::size_t first) {
            for (std::size_t kj = r.begin(); kj != r.end(); ++kj) {
                const std::size_t k = kj / n[1], j = kj % n[1];
                const char* row = base + py::ssize_t(k) * stride[2] + py::ssize_t(j) * stride[1];
                for (std::size_t i = 0; i < n[0]; ++i) {
                    double v;
                    std::memcpy(&v, row + py::ssize_t(i) * stride[0], 8);
                    if (std::isfinite(v) && std::abs(v) > lim) {
                        first = std::min(first, kj * n[0] + i);
                        break;
                    }
                }
            }
            return first;
        },
        [](std::size_t a, std::size_t b) { return std::min(a, b); });
}

/// The geometry of an affine (4x4, column vectors, index order @a ax of the numpy axes) mapping
/// index to world.
VolumeGeometry geometryOfAffine(py::handle obj, const std::array<int, 3>& ax)
{
    py::array_t<double, py::array::forcecast> a;
    try {
        a = py::array_t<double, py::array::forcecast>::ensure(obj);
    } catch (const py::error_already_set&) {}
    if (!a || a.ndim() != 2 || a.shape(0) != 4 || a.shape(1) != 4)
        badArgument("affine: expected a 4x4 matrix mapping (i, j, k, 1) of the array's indices to "
                    "world (x, y, z, 1)");
    auto m = a.unchecked<2>();
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c)
            if (!std::isfinite(m(r, c))) badArgument("affine: expected finite entries");
    if (m(3, 0) != 0.0 || m(3, 1) != 0.0 || m(3, 2) != 0.0 || m(3, 3) != 1.0)
        badArgument("affine: last row is (" + numText(m(3, 0)) + ", " + numText(m(3, 1)) + ", "
                    + numText(m(3, 2)) + ", " + numText(m(3, 3)) + "): expected (0, 0, 0, 1)");
    VolumeGeometry g;
    for (int c = 0; c < 3; ++c) { // VDB axis c (x, y, z) is numpy axis ax[c]
        const openvdb::Vec3d col(m(0, ax[c]), m(1, ax[c]), m(2, ax[c]));
        const double len = col.length();
        if (!(len > 0.0))
            badArgument("affine: column " + std::to_string(ax[c])
                        + " is zero: expected a voxel size");
        g.spacing[c] = len;
        for (int r = 0; r < 3; ++r) g.direction(r, c) = col[r] / len;
        g.origin[c] = m(c, 3);
    }
    return g;
}

/// The samples of a strided array of dtype @a kind / @a size as x-fastest floats (every kind but
/// bool-free checks done).
void copyToFloat(char kind, std::size_t size, const char* base,
                 const std::array<py::ssize_t, 3>& stride, const std::array<std::size_t, 3>& dims,
                 float* out)
{
    switch (kind) {
    case 'b':
        gather<bool>(base, stride, dims, out);
        break;
    case 'f':
        if (size == 4)
            gather<float>(base, stride, dims, out);
        else
            gather<double>(base, stride, dims, out);
        break;
    case 'i':
        if (size == 1)
            gather<std::int8_t>(base, stride, dims, out);
        else if (size == 2)
            gather<std::int16_t>(base, stride, dims, out);
        else if (size == 4)
            gather<std::int32_t>(base, stride, dims, out);
        else
            gather<std::int64_t>(base, stride, dims, out);
        break;
    default:
        if (size == 1)
            gather<std::uint8_t>(base, stride, dims, out);
        else if (size == 2)
            gather<std::uint16_t>(base, stride, dims, out);
        else if (size == 4)
            gather<std::uint32_t>(base, stride, dims, out);
        else
            gather<std::uint64_t>(base, stride, dims, out);
    }
}

/// Refuses a float64 array with a finite sample beyond the float range, naming the voxel.
void checkFloatRange(const char* base, const std::array<py::ssize_t, 3>& stride,
                     const std::array<std::size_t, 3>& dims)
{
    const std::size_t bad = firstOutOfFloatRange(base, stride, dims);
    if (bad == std::numeric_limits<std::size_t>::max()) return;
    const std::size_t nx = dims[0], ny = dims[1];
    double v;
    const std::size_t i = bad % nx, j = (bad / nx) % ny, k = bad / (nx * ny);
    std::memcpy(&v,
                base + py::ssize_t(i) * stride[0] + py::ssize_t(j) * stride[1]
                    + py::ssize_t(k) * stride[2],
                8);
    throw Error("from_numpy: value " + numText(v) + " at voxel (" + std::to_string(i) + ","
                + std::to_string(j) + "," + std::to_string(k)
                + ") lies beyond the float range: expected magnitudes below 3.4e38");
}

/// The rule of `splinevdb convert` without --background (defaultBackground()) on x-fastest values.
float defaultBackgroundOf(const float* v, const std::array<std::size_t, 3>& dims)
{
    const std::size_t nx = dims[0], ny = dims[1], n = dims[0] * dims[1] * dims[2];
    const float lo = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, n, 1 << 16), std::numeric_limits<float>::infinity(),
        [v](const tbb::blocked_range<std::size_t>& r, float m) {
            for (std::size_t q = r.begin(); q != r.end(); ++q)
                if (std::isfinite(v[q])) m = std::min(m, v[q]);
            return m;
        },
        [](float a, float b) { return std::min(a, b); });
    std::vector<float> faces;
    if (lo < 0.0f)
        forEachFaceVoxel(dims, [&](std::size_t i, std::size_t j, std::size_t k) {
            faces.push_back(v[i + nx * (j + ny * k)]);
        });
    return defaultBackground(lo, std::move(faces)).value;
}

/// The array as a native-endian one of a dtype from_numpy takes (float16 widened to float32,
/// exactly).
py::array acceptedArray(py::handle obj)
{
    py::array arr = py::array::ensure(obj);
    if (!arr) badArgument("from_numpy: expected a 3-D numpy array");
    if (arr.ndim() != 3)
        badArgument("from_numpy: array has " + std::to_string(arr.ndim())
                    + " dimensions: expected 3");
    const char kind = arr.dtype().kind();
    const std::size_t size = std::size_t(arr.itemsize());
    if (!(kind == 'b' || kind == 'i' || kind == 'u'
          || (kind == 'f' && (size == 2 || size == 4 || size == 8))))
        badArgument("from_numpy: array of dtype " + std::string(py::str(arr.dtype()))
                    + ": expected an integer, bool, float16, float32 or float64 array");
    if (kind == 'f' && size == 2)
        arr = arr.attr("astype")("float32"); // exact
    else if (!arr.dtype().attr("isnative").cast<bool>())
        arr = arr.attr("astype")(arr.dtype().attr("newbyteorder")("="));
    return arr;
}

} // namespace

PyGrid fromNumpy(py::handle obj, std::optional<py::object> spacing,
                 std::optional<py::object> origin, const std::string& axes,
                 std::optional<float> background, float tolerance, const std::string& name,
                 std::optional<py::object> affine)
{
    const std::array<int, 3> ax = numpyAxesOf(axes);
    const py::array arr = acceptedArray(obj);
    const char kind = arr.dtype().kind();
    const std::size_t size = std::size_t(arr.itemsize());
    DenseVolumeView view;
    for (int c = 0; c < 3; ++c) view.dims[c] = std::size_t(arr.shape(ax[c]));
    const std::array<py::ssize_t, 3> stride{
        {arr.strides(ax[0]), arr.strides(ax[1]), arr.strides(ax[2])}};
    if (affine && !affine->is_none()) {
        if ((spacing && !spacing->is_none()) || (origin && !origin->is_none()))
            badArgument("from_numpy: affine gives the spacing and origin: expected affine alone, "
                        "or spacing and origin");
        view.geometry = geometryOfAffine(*affine, ax);
    } else {
        if (spacing && !spacing->is_none()) view.geometry.spacing = tripleOf(*spacing, "spacing");
        if (origin && !origin->is_none()) view.geometry.origin = tripleOf(*origin, "origin");
    }
    GridOptions opt;
    opt.name = name;
    opt.tolerance = tolerance;

    const char* base = static_cast<const char*>(arr.data());
    const std::size_t nx = view.dims[0], ny = view.dims[1], nz = view.dims[2];
    const bool f32 = kind == 'f' && size == 4;
    const bool xFastest = (nx <= 1 || stride[0] == 4)
                          && (ny <= 1 || stride[1] == py::ssize_t(4 * nx))
                          && (nz <= 1 || stride[2] == py::ssize_t(4 * nx * ny));
    std::vector<float> copy;
    PyGrid out;
    py::gil_scoped_release nogil;
    if (f32 && xFastest) {
        view.values = reinterpret_cast<const float*>(base); // read in place
    } else if (nx * ny * nz > 0) {
        if (kind == 'f' && size == 8) checkFloatRange(base, stride, view.dims);
        copy.resize(nx * ny * nz);
        copyToFloat(kind, size, base, stride, view.dims, copy.data());
        view.values = copy.data();
    }
    opt.background = background ? *background : defaultBackgroundOf(view.values, view.dims);
    out.grid = gridFromDense(view, opt);
    return out;
}

} // namespace pymodule
} // namespace splinevdb
