// numpy helpers of the Python module: argument errors, axis orders, point arrays, result arrays.
#include "Bindings.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

namespace py = pybind11;

namespace splinevdb {
namespace pymodule {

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

std::array<int, 3> numpyAxesOf(const std::string& axes)
{
    if (axes == "zyx") return {{2, 1, 0}};
    if (axes == "xyz") return {{0, 1, 2}};
    badArgument("unknown axes '" + axes
                + "': expected \"zyx\" (array[z, y, x], numpy's default) or \"xyz\" "
                  "(array[x, y, z], as nibabel's get_fdata())");
}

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
    if (!((kind == 'f' && (arr.itemsize() == 4 || arr.itemsize() == 8)) || kind == 'i'
          || kind == 'u'))
        badArgument(std::string(what) + " of dtype " + std::string(py::str(arr.dtype()))
                    + ": expected float32, float64 or integer coordinates");
    if (!(kind == 'f' && arr.dtype().attr("isnative").cast<bool>()))
        arr = py::array_t<double, py::array::forcecast>::ensure(arr); // to native float64
    if (!arr) badArgument(std::string(what) + ": cannot convert to float64");
    if (arr.ndim() != 2 || arr.shape(1) != 3) {
        std::string shape = "(";
        for (py::ssize_t d = 0; d < arr.ndim(); ++d)
            shape += (d ? ", " : "") + std::to_string(arr.shape(d));
        shape += arr.ndim() == 1 ? ",)" : ")";
        badArgument(std::string(what) + " of shape " + shape
                    + ": expected shape (N, 3), one point x, y, z per row");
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
        out.copy =
            std::make_unique<LargeBuffer>(std::max<std::size_t>(n, 1) * sizeof(openvdb::Vec3d));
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
                    if (firstBad == n
                        && !(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2])))
                        firstBad = i;
                }
                return firstBad;
            },
            [](std::size_t a, std::size_t b) { return std::min(a, b); });
    }
    if (bad < n)
        badArgument(std::string(what) + "[" + std::to_string(bad)
                    + "] = " + pointText(out.data[bad].asPointer())
                    + " is not finite: expected finite coordinates");
    out.array = arr;
    return out;
}

openvdb::Vec3d tripleOf(py::handle obj, const char* what)
{
    std::vector<double> v;
    try {
        v = obj.cast<std::vector<double>>();
    } catch (const py::cast_error&) {
        badArgument(std::string(what) + ": expected three numbers");
    }
    if (v.size() != 3)
        badArgument(std::string(what) + ": expected three numbers, got "
                    + std::to_string(v.size()));
    return openvdb::Vec3d(v[0], v[1], v[2]);
}

} // namespace pymodule
} // namespace splinevdb
