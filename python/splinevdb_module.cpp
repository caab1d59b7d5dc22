// The Python module `splinevdb`: numpy arrays to sparse grids and back, .vdb files, and cubic
// B-spline sampling of values, gradients and Hessians at arrays of points. The API is described in
// docs/python.md. Everything heavy runs without the GIL, on TBB.
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/grid/GridFromDense.h>
#include <splinevdb/march/Render.h>
#include <splinevdb/sample/BatchSampler.h>
#include <splinevdb/sample/Filter.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/util/Heap.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/pipeline/Convert.h>
#include <splinevdb/write/GridFile.h>
#include <splinevdb/Version.h>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace py = pybind11;
using namespace splinevdb;

namespace {

// ---------------------------------------------------------------- errors

/// Raised from C++ to become ValueError (bad arguments).
struct ArgumentError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

[[noreturn]] void badArgument(const std::string& what) { throw ArgumentError(what); }

/// Sets the Python error of a splinevdb::Error: OSError when it names a file, else ValueError.
/// (The message already names the file; OSError.filename would make Python print it again.)
void raiseLibraryError(const Error& e)
{
    PyErr_SetString(e.file().empty() ? PyExc_ValueError : PyExc_OSError, e.what());
}

std::string numText(double x)
{
    std::ostringstream s;
    s.precision(9);
    s << x;
    return s.str();
}

std::string pointText(const double* p)
{
    return "(" + numText(p[0]) + ", " + numText(p[1]) + ", " + numText(p[2]) + ")";
}

// ---------------------------------------------------------------- wrapped objects

/// A FloatGrid shared with Python.
struct PyGrid {
    openvdb::FloatGrid::Ptr grid;
};

/// A grid's index-to-world transform (shared with the grid).
struct PyTransform {
    openvdb::math::Transform::Ptr xform;
};

/// Axis order of a numpy array: which numpy axis holds x, y and z.
std::array<int, 3> numpyAxesOf(const std::string& axes)
{
    if (axes == "zyx") return {{2, 1, 0}};
    if (axes == "xyz") return {{0, 1, 2}};
    badArgument("unknown axes '" + axes + "': expected \"zyx\" (array[z, y, x], numpy's default) or \"xyz\" "
                "(array[x, y, z], as nibabel's get_fdata())");
}

/// The points of an (N, 3) array as doubles: the array's own buffer when it is C-contiguous
/// native float64 (three doubles per row, a Vec3d), else a converted copy.
struct Points {
    py::array array;                    ///< keeps the buffer alive
    std::unique_ptr<LargeBuffer> copy;  ///< the converted copy, if any
    const openvdb::Vec3d* data = nullptr;
    std::size_t size = 0;
};

/// An uninitialised float32 array of @a shape on a LargeBuffer (huge pages for big results).
py::array_t<float> newFloatArray(const std::vector<py::ssize_t>& shape)
{
    std::size_t n = 1;
    for (py::ssize_t d : shape) n *= std::size_t(d);
    auto* buf = new LargeBuffer(std::max<std::size_t>(n, 1) * sizeof(float));
    py::capsule owner(buf, [](void* p) { delete static_cast<LargeBuffer*>(p); });
    return py::array_t<float>(shape, buf->as<float>(), owner);
}

/// The points of an (N, 3) array; refuses anything else and non-finite coordinates.
Points pointsOf(py::handle obj, const char* what)
{
    py::array arr = py::array::ensure(obj);
    if (!arr) badArgument(std::string(what) + ": expected an (N, 3) array of numbers");
    const char kind = arr.dtype().kind();
    if (!((kind == 'f' && (arr.itemsize() == 4 || arr.itemsize() == 8)) || kind == 'i' || kind == 'u'))
        badArgument(std::string(what) + " of dtype " + std::string(py::str(arr.dtype()))
                    + ": expected float32, float64 or integer coordinates");
    if (!(kind == 'f' && arr.dtype().attr("isnative").cast<bool>()))
        arr = py::array_t<double, py::array::forcecast>::ensure(arr); // to native float64
    if (!arr) badArgument(std::string(what) + ": cannot convert to float64");
    if (arr.ndim() != 2 || arr.shape(1) != 3) {
        std::string shape = "(";
        for (py::ssize_t d = 0; d < arr.ndim(); ++d) shape += (d ? ", " : "") + std::to_string(arr.shape(d));
        shape += arr.ndim() == 1 ? ",)" : ")";
        badArgument(std::string(what) + " of shape " + shape + ": expected shape (N, 3), one point x, y, z per row");
    }
    Points out;
    out.size = std::size_t(arr.shape(0));
    const std::size_t n = out.size;
    const py::ssize_t s0 = arr.strides(0), s1 = arr.strides(1);
    const char* base = static_cast<const char*>(arr.data());
    const bool f32 = arr.dtype().kind() == 'f' && arr.itemsize() == 4;
    const bool inPlace = !f32 && s1 == 8 && (n <= 1 || s0 == 24);
    if (inPlace) {
        out.data = reinterpret_cast<const openvdb::Vec3d*>(base);
    } else {
        out.copy = std::make_unique<LargeBuffer>(std::max<std::size_t>(n, 1) * sizeof(openvdb::Vec3d));
        out.data = out.copy->as<openvdb::Vec3d>();
    }
    openvdb::Vec3d* dst = inPlace ? nullptr : out.copy->as<openvdb::Vec3d>();
    std::size_t bad = n;
    {
        py::gil_scoped_release nogil;
        bad = tbb::parallel_reduce(
            tbb::blocked_range<std::size_t>(0, n, 1 << 14), n,
            [&](const tbb::blocked_range<std::size_t>& r, std::size_t firstBad) {
                for (std::size_t i = r.begin(); i != r.end(); ++i) {
                    openvdb::Vec3d p;
                    if (inPlace) {
                        p = out.data[i];
                    } else {
                        const char* row = base + py::ssize_t(i) * s0;
                        for (int c = 0; c < 3; ++c) {
                            if (f32) {
                                float f;
                                std::memcpy(&f, row + c * s1, 4);
                                p[c] = f;
                            } else {
                                std::memcpy(&p[c], row + c * s1, 8);
                            }
                        }
                        dst[i] = p;
                    }
                    if (firstBad == n && !(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2])))
                        firstBad = i;
                }
                return firstBad;
            },
            [](std::size_t a, std::size_t b) { return std::min(a, b); });
    }
    if (bad < n)
        badArgument(std::string(what) + "[" + std::to_string(bad) + "] = " + pointText(out.data[bad].asPointer())
                    + " is not finite: expected finite coordinates");
    out.array = arr;
    return out;
}

// ---------------------------------------------------------------- from_numpy

/// Copies a strided 3-D array of T into the x-fastest float buffer @a out.
template <typename T>
void gather(const char* base, const std::array<py::ssize_t, 3>& stride, const std::array<std::size_t, 3>& n,
            float* out)
{
    const std::size_t nx = n[0], ny = n[1];
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n[2] * ny), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t kj = r.begin(); kj != r.end(); ++kj) {
            const std::size_t k = kj / ny, j = kj % ny;
            const char* row = base + py::ssize_t(k) * stride[2] + py::ssize_t(j) * stride[1];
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

openvdb::Vec3d tripleOf(py::handle obj, const char* what)
{
    std::vector<double> v;
    try {
        v = obj.cast<std::vector<double>>();
    } catch (const py::cast_error&) {
        badArgument(std::string(what) + ": expected three numbers");
    }
    if (v.size() != 3) badArgument(std::string(what) + ": expected three numbers, got " + std::to_string(v.size()));
    return openvdb::Vec3d(v[0], v[1], v[2]);
}

/// The geometry of an affine (4x4, column vectors, index order @a ax of the numpy axes) mapping index to world.
VolumeGeometry geometryOfAffine(py::handle obj, const std::array<int, 3>& ax)
{
    py::array_t<double, py::array::forcecast> a;
    try {
        a = py::array_t<double, py::array::forcecast>::ensure(obj);
    } catch (const py::error_already_set&) {
    }
    if (!a || a.ndim() != 2 || a.shape(0) != 4 || a.shape(1) != 4)
        badArgument("affine: expected a 4x4 matrix mapping (i, j, k, 1) of the array's indices to world (x, y, z, 1)");
    auto m = a.unchecked<2>();
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c)
            if (!std::isfinite(m(r, c))) badArgument("affine: expected finite entries");
    if (m(3, 0) != 0.0 || m(3, 1) != 0.0 || m(3, 2) != 0.0 || m(3, 3) != 1.0)
        badArgument("affine: last row is (" + numText(m(3, 0)) + ", " + numText(m(3, 1)) + ", " + numText(m(3, 2))
                    + ", " + numText(m(3, 3)) + "): expected (0, 0, 0, 1)");
    VolumeGeometry g;
    for (int c = 0; c < 3; ++c) { // VDB axis c (x, y, z) is numpy axis ax[c]
        const openvdb::Vec3d col(m(0, ax[c]), m(1, ax[c]), m(2, ax[c]));
        const double len = col.length();
        if (!(len > 0.0)) badArgument("affine: column " + std::to_string(ax[c]) + " is zero: expected a voxel size");
        g.spacing[c] = len;
        for (int r = 0; r < 3; ++r) g.direction(r, c) = col[r] / len;
        g.origin[c] = m(c, 3);
    }
    return g;
}

PyGrid fromNumpy(py::handle obj, std::optional<py::object> spacing, std::optional<py::object> origin,
                 const std::string& axes, std::optional<float> background, float tolerance, const std::string& name,
                 std::optional<py::object> affine)
{
    const std::array<int, 3> ax = numpyAxesOf(axes);
    py::array arr = py::array::ensure(obj);
    if (!arr) badArgument("from_numpy: expected a 3-D numpy array");
    if (arr.ndim() != 3) badArgument("from_numpy: array has " + std::to_string(arr.ndim()) + " dimensions: expected 3");
    const char kind = arr.dtype().kind();
    const std::size_t size = std::size_t(arr.itemsize());
    if (!(kind == 'b' || kind == 'i' || kind == 'u' || (kind == 'f' && (size == 2 || size == 4 || size == 8))))
        badArgument("from_numpy: array of dtype " + std::string(py::str(arr.dtype()))
                    + ": expected an integer, bool, float16, float32 or float64 array");
    if (kind == 'f' && size == 2) arr = arr.attr("astype")("float32"); // exact
    else if (!arr.dtype().attr("isnative").cast<bool>())
        arr = arr.attr("astype")(arr.dtype().attr("newbyteorder")("="));

    DenseVolumeView view;
    for (int c = 0; c < 3; ++c) view.dims[c] = std::size_t(arr.shape(ax[c]));
    const std::array<py::ssize_t, 3> stride{{arr.strides(ax[0]), arr.strides(ax[1]), arr.strides(ax[2])}};
    if (affine && !affine->is_none()) {
        if ((spacing && !spacing->is_none()) || (origin && !origin->is_none()))
            badArgument("from_numpy: affine gives the spacing and origin: expected affine alone, or spacing and origin");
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
    const bool f32 = kind == 'f' && arr.itemsize() == 4;
    const bool xFastest = (nx <= 1 || stride[0] == 4) && (ny <= 1 || stride[1] == py::ssize_t(4 * nx))
                          && (nz <= 1 || stride[2] == py::ssize_t(4 * nx * ny));
    std::vector<float> copy;
    PyGrid out;
    {
        py::gil_scoped_release nogil;
        if (f32 && xFastest) {
            view.values = reinterpret_cast<const float*>(base); // read in place
        } else if (nx * ny * nz > 0) {
            if (kind == 'f' && size == 8) {
                const std::size_t bad = firstOutOfFloatRange(base, stride, view.dims);
                if (bad != std::numeric_limits<std::size_t>::max()) {
                    double v;
                    const std::size_t i = bad % nx, j = (bad / nx) % ny, k = bad / (nx * ny);
                    std::memcpy(&v, base + py::ssize_t(i) * stride[0] + py::ssize_t(j) * stride[1]
                                        + py::ssize_t(k) * stride[2], 8);
                    throw Error("from_numpy: value " + numText(v) + " at voxel (" + std::to_string(i) + ","
                                + std::to_string(j) + "," + std::to_string(k)
                                + ") lies beyond the float range: expected magnitudes below 3.4e38");
                }
            }
            copy.resize(nx * ny * nz);
            switch (kind) {
            case 'b': gather<bool>(base, stride, view.dims, copy.data()); break;
            case 'f':
                if (size == 4) gather<float>(base, stride, view.dims, copy.data());
                else gather<double>(base, stride, view.dims, copy.data());
                break;
            case 'i':
                if (size == 1) gather<std::int8_t>(base, stride, view.dims, copy.data());
                else if (size == 2) gather<std::int16_t>(base, stride, view.dims, copy.data());
                else if (size == 4) gather<std::int32_t>(base, stride, view.dims, copy.data());
                else gather<std::int64_t>(base, stride, view.dims, copy.data());
                break;
            default:
                if (size == 1) gather<std::uint8_t>(base, stride, view.dims, copy.data());
                else if (size == 2) gather<std::uint16_t>(base, stride, view.dims, copy.data());
                else if (size == 4) gather<std::uint32_t>(base, stride, view.dims, copy.data());
                else gather<std::uint64_t>(base, stride, view.dims, copy.data());
            }
            view.values = copy.data();
        }
        if (background) {
            opt.background = *background;
        } else {
            // The rule of `splinevdb convert` without --background (defaultBackground()).
            const float* v = view.values;
            const std::size_t n = nx * ny * nz;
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
                forEachFaceVoxel(view.dims, [&](std::size_t i, std::size_t j, std::size_t k) {
                    faces.push_back(v[i + nx * (j + ny * k)]);
                });
            opt.background = defaultBackground(lo, std::move(faces)).value;
        }
        out.grid = gridFromDense(view, opt);
    }
    return out;
}

// ---------------------------------------------------------------- grids

py::tuple bboxOf(const openvdb::FloatGrid& g)
{
    const openvdb::CoordBBox b = g.evalActiveVoxelBoundingBox();
    return py::make_tuple(py::make_tuple(b.min()[0], b.min()[1], b.min()[2]),
                          py::make_tuple(b.max()[0], b.max()[1], b.max()[2]));
}

/// The values over the index box [lo, hi] (inclusive) as a float32 array in the axis order @a axes, without a copy.
py::array toNumpy(const PyGrid& g, const std::string& axes, std::optional<py::object> bbox)
{
    const std::array<int, 3> ax = numpyAxesOf(axes);
    openvdb::Coord lo, hi;
    if (bbox && !bbox->is_none()) {
        std::vector<std::vector<long long>> b;
        try {
            b = bbox->cast<std::vector<std::vector<long long>>>();
        } catch (const py::cast_error&) {
            badArgument("bbox: expected ((xmin, ymin, zmin), (xmax, ymax, zmax)) in index space");
        }
        if (b.size() != 2 || b[0].size() != 3 || b[1].size() != 3)
            badArgument("bbox: expected ((xmin, ymin, zmin), (xmax, ymax, zmax)) in index space");
        for (int c = 0; c < 3; ++c) {
            for (int e = 0; e < 2; ++e)
                if (b[e][c] < std::numeric_limits<std::int32_t>::min() || b[e][c] > std::numeric_limits<std::int32_t>::max())
                    badArgument("bbox: corner outside the VDB index range");
            if (b[1][c] < b[0][c]) badArgument("bbox: max below min on axis " + std::to_string(c) + ": expected min <= max");
            lo[c] = int(b[0][c]);
            hi[c] = int(b[1][c]);
        }
    } else {
        if (g.grid->activeVoxelCount() == 0)
            badArgument("grid '" + g.grid->getName() + "' has no active voxels: give the bbox to read");
        const openvdb::CoordBBox b = g.grid->evalActiveVoxelBoundingBox();
        lo = b.min();
        hi = b.max();
    }
    const openvdb::Coord dims = hi - lo + openvdb::Coord(1);
    auto* values = new std::vector<float>();
    py::capsule owner(values, [](void* p) { delete static_cast<std::vector<float>*>(p); });
    {
        py::gil_scoped_release nogil;
        *values = denseFromGrid(*g.grid, lo, dims);
    }
    std::array<py::ssize_t, 3> shape{}, strides{};
    const std::array<py::ssize_t, 3> xyzStride{{4, 4 * py::ssize_t(dims[0]), 4 * py::ssize_t(dims[0]) * dims[1]}};
    for (int c = 0; c < 3; ++c) {
        shape[ax[c]] = dims[c];
        strides[ax[c]] = xyzStride[c];
    }
    return py::array(py::dtype::of<float>(), shape, strides, values->data(), owner);
}

PyGrid coefficientsOf(const PyGrid& g, double tolerance)
{
    if (!(tolerance > 0.0 && tolerance < 1.0))
        badArgument("coefficient tolerance " + numText(tolerance)
                    + " is invalid: expected a relative tolerance between 0 and 1, e.g. 1e-6");
    CoefficientOptions co;
    co.relTolerance = tolerance;
    PyGrid out;
    py::gil_scoped_release nogil;
    out.grid = buildCoefficients(*g.grid, co);
    return out;
}

std::string gridClassName(const openvdb::FloatGrid& g)
{
    return openvdb::GridBase::gridClassToString(g.getGridClass());
}

// ---------------------------------------------------------------- transforms

py::array_t<double> mapPoints(const PyTransform& t, py::handle pts, bool toWorld)
{
    const Points p = pointsOf(pts, "points");
    py::array_t<double> out({py::ssize_t(p.size), py::ssize_t(3)});
    double* o = out.mutable_data();
    {
        py::gil_scoped_release nogil;
        const openvdb::math::Transform& x = *t.xform;
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, p.size, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                const openvdb::Vec3d q = toWorld ? x.indexToWorld(p.data[i]) : x.worldToIndex(p.data[i]);
                o[3 * i] = q[0], o[3 * i + 1] = q[1], o[3 * i + 2] = q[2];
            }
        });
    }
    return out;
}

/// The 4x4 matrix M with world = M @ (i, j, k, 1) (column vectors), when the map is affine.
py::array_t<double> transformMatrix(const PyTransform& t)
{
    const openvdb::math::MapBase::ConstPtr map = t.xform->baseMap();
    if (!map->isLinear()) badArgument("the transform is not affine (" + map->type() + "): it has no matrix");
    const openvdb::Mat4d m = map->getAffineMap()->getMat4(); // row-vector form: world = ijk * m
    py::array_t<double> out({py::ssize_t(4), py::ssize_t(4)});
    auto o = out.mutable_unchecked<2>();
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) o(r, c) = m(c, r);
    return out;
}

// ---------------------------------------------------------------- sampling

/// A Sampler of a grid, with the grids it reads kept alive.
struct PySampler {
    openvdb::FloatGrid::Ptr data;
    openvdb::FloatGrid::Ptr coefficients; ///< null for the filters that read the samples
    std::unique_ptr<Sampler> proto;       ///< copied per task, never evaluated itself
};

Precision parsePrecision(const std::string& p)
{
    if (p == "float") return Precision::Float;
    if (p == "double") return Precision::Double;
    badArgument("unknown precision '" + p + "': expected float or double");
}

bool worldSpace(const std::string& space)
{
    if (space == "world") return true;
    if (space == "index") return false;
    badArgument("unknown space '" + space + "': expected world or index");
}

std::shared_ptr<PySampler> makeSampler(const PyGrid& grid, const std::string& filter, const std::string& gradient,
                                       std::optional<PyGrid> coefficients, const std::string& precision)
{
    auto s = std::make_shared<PySampler>();
    s->data = grid.grid;
    const Filter f = parseFilter(filter);
    const Gradient g = parseGradient(gradient);
    const Precision p = parsePrecision(precision);
    if (!isValidPair(f, g))
        badArgument("gradient '" + gradient + "' is not defined for filter '" + filter
                    + "': expected another gradient (e.g. central)");
    if (needsCoefficients(f)) {
        if (coefficients) {
            CoefficientInfo info;
            const openvdb::FloatGrid& c = *coefficients->grid;
            if (!coefficientInfo(c, info))
                badArgument("coefficients: grid '" + c.getName() + "' is not a B-spline coefficient grid: expected "
                            "the result of Grid.coefficients()");
            if (info.sourceGrid != grid.grid->getName())
                badArgument("coefficients: grid '" + c.getName() + "' holds the coefficients of '" + info.sourceGrid
                            + "': expected those of '" + grid.grid->getName() + "'");
            if (info.partial)
                badArgument("coefficients: grid '" + c.getName() + "' was built for a region only: expected a complete one");
            if (c.transform() != grid.grid->transform())
                badArgument("coefficients: grid '" + c.getName() + "' has another transform than '"
                            + grid.grid->getName() + "'");
            s->coefficients = coefficients->grid;
        } else {
            py::gil_scoped_release nogil;
            s->coefficients = buildCoefficients(*grid.grid, CoefficientOptions());
        }
    }
    s->proto = std::make_unique<Sampler>(*s->data, s->coefficients.get(), f, g, p);
    return s;
}

enum class What { Values, Gradients, Hessians };

/// Samples @a points with a BatchSampler of the prototype (leaf by leaf on TBB), the GIL released.
py::object samplePoints(const PySampler& s, py::handle points, const std::string& space, What what)
{
    const bool world = worldSpace(space);
    if (what == What::Gradients && s.proto->gradient() == Gradient::None)
        badArgument("this Sampler has gradient='none': use values(), or a Sampler with a gradient estimator");
    if (what == What::Hessians && !hasHessian(s.proto->filter()))
        badArgument(std::string("filter '") + filterName(s.proto->filter()) + "' has no second derivatives");
    const Points p = pointsOf(points, "points");
    const py::ssize_t n = py::ssize_t(p.size);
    py::array_t<float> values = newFloatArray({n});
    py::array_t<float> grads = newFloatArray(what == What::Values ? std::vector<py::ssize_t>{0} : std::vector<py::ssize_t>{n, 3});
    py::array_t<float> hess = newFloatArray(what == What::Hessians ? std::vector<py::ssize_t>{n, 3, 3} : std::vector<py::ssize_t>{0});
    float* v = values.mutable_data();
    float* g = what == What::Values ? nullptr : grads.mutable_data();
    float* h = what == What::Hessians ? hess.mutable_data() : nullptr;
    try {
        py::gil_scoped_release nogil;
        BatchSampler(*s.proto).evaluate(p.data, p.size, world, v, g, h);
    } catch (const Error& e) {
        badArgument(std::string("points: ") + e.what()); // names the point, in the caller's order
    }
    if (what == What::Values) return std::move(values);
    if (what == What::Gradients) return py::make_tuple(values, grads);
    return py::make_tuple(values, grads, hess);
}

// ---------------------------------------------------------------- files

py::object readFile(const std::string& path, std::optional<std::string> name)
{
    VdbFileContents contents;
    {
        py::gil_scoped_release nogil;
        initialize();
        contents = readVdbFile(path);
    }
    if (name) {
        openvdb::FloatGrid::Ptr g;
        try {
            g = selectFloatGrid(contents.grids, *name, path);
        } catch (const Error& e) {
            badArgument(e.what()); // a grid name the file does not hold is a bad argument
        }
        return py::cast(PyGrid{g});
    }
    py::list out;
    std::string skipped;
    for (const auto& b : contents.grids) {
        if (auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(b)) out.append(PyGrid{g});
        else skipped += (skipped.empty() ? "" : ", ") + ("'" + b->getName() + "' (" + b->valueType() + ")");
    }
    if (out.size() == 0) selectFloatGrid(contents.grids, "", path); // throws: says what the file holds
    if (!skipped.empty())
        PyErr_WarnEx(PyExc_UserWarning, (path + ": skipped the grids that do not hold float values: " + skipped).c_str(), 1);
    return std::move(out);
}

void writeFile(const std::string& path, py::handle grids)
{
    openvdb::GridCPtrVec vec;
    if (py::isinstance<PyGrid>(grids)) {
        vec.push_back(grids.cast<const PyGrid&>().grid);
    } else {
        if (!py::isinstance<py::sequence>(grids) || py::isinstance<py::str>(grids))
            badArgument("write: expected a Grid or a sequence of Grids");
        for (py::handle g : grids.cast<py::sequence>()) {
            if (!py::isinstance<PyGrid>(g)) badArgument("write: expected a Grid or a sequence of Grids");
            vec.push_back(g.cast<const PyGrid&>().grid);
        }
    }
    if (vec.empty()) badArgument("write: no grids given: expected at least one Grid");
    py::gil_scoped_release nogil;
    initialize();
    writeGridsAtomic(path, vec);
}

// ---------------------------------------------------------------- render and convert

std::optional<openvdb::Vec3d> optionalTriple(const std::optional<py::object>& o, const char* what)
{
    if (!o || o->is_none()) return std::nullopt;
    return tripleOf(*o, what);
}

py::array_t<float> renderGrid(const PyGrid& g, std::optional<std::string> mode, std::optional<float> iso, int width,
                              int height, std::optional<py::object> eye, std::optional<py::object> lookat,
                              py::object up, double fov, const std::string& projection, const std::string& filter,
                              const std::string& gradient, const std::string& tf, double step,
                              std::optional<PyGrid> coefficients)
{
    RenderOptions opt;
    if (mode) opt.mode = parseRenderMode(*mode);
    opt.iso = iso;
    opt.filter = parseFilter(filter);
    opt.gradient = parseGradient(gradient);
    opt.tf = tf;
    opt.step = step;
    if (width <= 0 || height <= 0 || width > 16384 || height > 16384)
        badArgument("image size " + std::to_string(width) + " x " + std::to_string(height)
                    + ": expected 1 to 16384 pixels each way");
    opt.camera.width = width;
    opt.camera.height = height;
    opt.camera.eye = optionalTriple(eye, "eye");
    opt.camera.lookat = optionalTriple(lookat, "lookat");
    opt.camera.up = tripleOf(up, "up");
    opt.camera.fovY = fov;
    if (projection == "perspective") opt.camera.projection = Projection::Perspective;
    else if (projection == "orthographic") opt.camera.projection = Projection::Orthographic;
    else badArgument("unknown projection '" + projection + "': expected perspective or orthographic");
    const openvdb::FloatGrid* coeff = coefficients ? coefficients->grid.get() : nullptr;
    if (coeff) {
        CoefficientInfo info;
        if (!coefficientInfo(*coeff, info) || info.sourceGrid != g.grid->getName())
            badArgument("coefficients: expected the coefficient grid of '" + g.grid->getName() + "' (Grid.coefficients())");
    }
    RenderImage img;
    {
        py::gil_scoped_release nogil;
        img = render(*g.grid, coeff, opt);
    }
    auto* rgba = new std::vector<float>(std::move(img.rgba));
    py::capsule owner(rgba, [](void* p) { delete static_cast<std::vector<float>*>(p); });
    return py::array_t<float>({py::ssize_t(img.height), py::ssize_t(img.width), py::ssize_t(4)}, rgba->data(), owner);
}

py::dict convertFile(const std::string& input, const std::string& output, py::kwargs kw)
{
    ConvertOptions opt;
    for (auto item : kw) {
        const std::string key = py::str(item.first);
        py::handle v = item.second;
        if (key == "axes") opt.read.axes = parseAxes(v.cast<std::string>());
        else if (key == "spacing") opt.read.spacing = tripleOf(v, "spacing");
        else if (key == "origin") opt.read.origin = tripleOf(v, "origin");
        else if (key == "format") opt.read.format = v.cast<std::string>();
        else if (key == "background") opt.background = v.cast<float>();
        else if (key == "tolerance") opt.grid.tolerance = v.cast<float>();
        else if (key == "name") opt.grid.name = v.cast<std::string>();
        else if (key == "coefficients") opt.coefficients = v.cast<bool>();
        else if (key == "coefficient_tolerance") opt.coeff.relTolerance = v.cast<double>();
        else if (key == "half") opt.output.half = v.cast<bool>();
        else if (key == "compression") opt.output.compression = v.cast<std::string>();
        else if (key == "nan") {
            const std::string n = v.cast<std::string>();
            if (n == "error") opt.grid.nonFinite = NonFinitePolicy::Error;
            else if (n == "zero") opt.grid.nonFinite = NonFinitePolicy::Zero;
            else if (n == "background") opt.grid.nonFinite = NonFinitePolicy::Background;
            else badArgument("nan='" + n + "': expected error, zero or background");
        } else {
            badArgument("convert: unknown option '" + key + "': expected axes, spacing, origin, format, background, "
                        "tolerance, name, coefficients, coefficient_tolerance, nan, half or compression");
        }
    }
    ConvertResult r;
    {
        py::gil_scoped_release nogil;
        r = convertToVdb(input, output, opt);
    }
    py::dict d;
    d["dims"] = py::make_tuple(r.dims[0], r.dims[1], r.dims[2]);
    d["source_format"] = r.sourceFormat;
    d["source_type"] = r.sourceType;
    d["world"] = r.world;
    d["min"] = r.minValue;
    d["max"] = r.maxValue;
    d["background"] = r.background;
    d["background_rule"] = r.backgroundRule;
    d["active_voxels"] = r.activeVoxels;
    d["coefficient_voxels"] = r.coefficientVoxels;
    return d;
}

} // namespace

PYBIND11_MODULE(splinevdb, m)
{
    m.doc() = "Sparse volumes on OpenVDB with exact cubic B-spline reconstruction (see docs/python.md).";
    m.attr("__version__") = SPLINEVDB_VERSION;
    initialize();

    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const ArgumentError& e) {
            PyErr_SetString(PyExc_ValueError, e.what());
        } catch (const Error& e) {
            raiseLibraryError(e);
        } catch (const py::cast_error& e) {
            PyErr_SetString(PyExc_ValueError, (std::string("wrong argument type: ") + e.what()).c_str());
        }
    });

    py::class_<PyTransform>(m, "Transform", py::module_local(),
                            "Index-to-world map of a grid: voxel centres at integer index coordinates.")
        .def("index_to_world", [](const PyTransform& t, py::handle p) { return mapPoints(t, p, true); }, py::arg("points"),
             "World positions (N, 3) float64 of index-space points (N, 3).")
        .def("world_to_index", [](const PyTransform& t, py::handle p) { return mapPoints(t, p, false); }, py::arg("points"),
             "Index-space positions (N, 3) float64 of world points (N, 3).")
        .def_property_readonly("matrix", &transformMatrix,
                               "4x4 float64 M with world = M @ (x, y, z, 1), (x, y, z) the VDB index.")
        .def_property_readonly("voxel_size", [](const PyTransform& t) {
            const openvdb::Vec3d v = t.xform->voxelSize();
            return py::make_tuple(v[0], v[1], v[2]);
        }, "World length of a voxel's edges along index x, y, z.")
        .def("__repr__", [](const PyTransform& t) {
            std::ostringstream s;
            s << "<splinevdb.Transform " << t.xform->mapType() << " voxel size " << t.xform->voxelSize() << ">";
            return s.str();
        });

    py::class_<PyGrid>(m, "Grid", py::module_local(), "A sparse float grid (OpenVDB FloatGrid).")
        .def_property("name", [](const PyGrid& g) { return g.grid->getName(); },
                      [](PyGrid& g, const std::string& n) {
                          if (n.empty()) badArgument("empty grid name: expected a name such as \"density\"");
                          g.grid->setName(n);
                      })
        .def_property_readonly("transform", [](const PyGrid& g) { return PyTransform{g.grid->transformPtr()}; })
        .def_property_readonly("background", [](const PyGrid& g) { return g.grid->background(); })
        .def_property_readonly("active_voxel_count", [](const PyGrid& g) { return g.grid->activeVoxelCount(); })
        .def_property_readonly("bbox", [](const PyGrid& g) -> py::object {
            if (g.grid->activeVoxelCount() == 0) return py::none();
            return bboxOf(*g.grid);
        }, "Index bounding box of the active voxels ((xmin, ymin, zmin), (xmax, ymax, zmax)), inclusive; None if empty.")
        .def_property_readonly("grid_class", [](const PyGrid& g) { return gridClassName(*g.grid); })
        .def_property_readonly("is_coefficients", [](const PyGrid& g) {
            CoefficientInfo info;
            return coefficientInfo(*g.grid, info);
        }, "True for a B-spline coefficient grid (Grid.coefficients()).")
        .def("to_numpy", &toNumpy, py::arg("axes") = "zyx", py::arg("bbox") = py::none(),
             "Values over the index box bbox (default: the active voxels' bbox) as float32, indexed as axes says.")
        .def("coefficients", &coefficientsOf, py::arg("tolerance") = 1e-6,
             "The sparse interpolating cubic B-spline coefficients of this grid, as a new Grid.")
        .def("__repr__", [](const PyGrid& g) {
            std::ostringstream s;
            s << "<splinevdb.Grid '" << g.grid->getName() << "' " << g.grid->activeVoxelCount() << " active voxels>";
            return s.str();
        });

    m.def("from_numpy", &fromNumpy, py::arg("array"), py::arg("spacing") = py::none(), py::arg("origin") = py::none(),
          py::arg("axes") = "zyx", py::arg("background") = 0.0f, py::arg("tolerance") = 0.0f,
          py::arg("name") = "density", py::arg("affine") = py::none(),
          "A Grid from a 3-D array; see docs/python.md.");
    m.def("read", &readFile, py::arg("path"), py::arg("grid") = py::none(),
          "The float grids of a .vdb file (a list), or the one named grid.");
    m.def("write", &writeFile, py::arg("path"), py::arg("grids"),
          "Writes a Grid or a sequence of Grids to a .vdb file atomically.");

    m.def("render", &renderGrid, py::arg("grid"), py::kw_only(), py::arg("mode") = "iso", py::arg("iso") = py::none(),
          py::arg("width") = 512, py::arg("height") = 512, py::arg("eye") = py::none(), py::arg("lookat") = py::none(),
          py::arg("up") = py::make_tuple(0.0, 1.0, 0.0), py::arg("fov") = 40.0, py::arg("projection") = "perspective",
          py::arg("filter") = "bspline-interp", py::arg("gradient") = "analytic", py::arg("tf") = "fog",
          py::arg("step") = 0.5, py::arg("coefficients") = py::none(),
          "An (height, width, 4) float32 image of the grid (premultiplied RGBA, row 0 at the top).");
    m.def("convert", &convertFile, py::arg("input"), py::arg("output"),
          "`splinevdb convert INPUT OUTPUT` with keyword options; returns a summary dict.");

    py::class_<PySampler, std::shared_ptr<PySampler>>(m, "Sampler", py::module_local(),
                                                      "Reconstructs a grid's field at arrays of points.")
        .def(py::init(&makeSampler), py::arg("grid"), py::arg("filter") = "bspline-interp",
             py::arg("gradient") = "analytic", py::arg("coefficients") = py::none(), py::arg("precision") = "float")
        .def("sample", [](const PySampler& s, py::handle p, const std::string& space) {
            return samplePoints(s, p, space, What::Gradients);
        }, py::arg("points"), py::arg("space") = "world", "(values (N,), gradients (N, 3)) float32.")
        .def("values", [](const PySampler& s, py::handle p, const std::string& space) {
            return samplePoints(s, p, space, What::Values);
        }, py::arg("points"), py::arg("space") = "world", "values (N,) float32.")
        .def("hessian", [](const PySampler& s, py::handle p, const std::string& space) {
            return samplePoints(s, p, space, What::Hessians);
        }, py::arg("points"), py::arg("space") = "world", "(values (N,), gradients (N, 3), hessians (N, 3, 3)) float32.")
        .def_property_readonly("grid", [](const PySampler& s) { return PyGrid{s.data}; })
        .def_property_readonly("coefficients", [](const PySampler& s) -> py::object {
            if (!s.coefficients) return py::none();
            return py::cast(PyGrid{s.coefficients});
        })
        .def_property_readonly("filter", [](const PySampler& s) { return std::string(filterName(s.proto->filter())); })
        .def_property_readonly("gradient", [](const PySampler& s) { return std::string(gradientName(s.proto->gradient())); })
        .def_property_readonly("precision", [](const PySampler& s) {
            return std::string(s.proto->precision() == Precision::Double ? "double" : "float");
        });
}
