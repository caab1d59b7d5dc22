// Grid and Transform bindings, and .vdb files: the module's grid side.
#include "Bindings.h"

#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/grid/GridFromDense.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/write/GridFile.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cstdint>
#include <limits>
#include <optional>
#include <sstream>

namespace py = pybind11;

namespace splinevdb {
namespace pymodule {

/// from_numpy (FromNumpy.cpp).
PyGrid fromNumpy(py::handle obj, std::optional<py::object> spacing,
                 std::optional<py::object> origin, const std::string& axes,
                 std::optional<float> background, float tolerance, const std::string& name,
                 std::optional<py::object> affine);

namespace {

py::tuple bboxOf(const openvdb::FloatGrid& g)
{
    const openvdb::CoordBBox b = g.evalActiveVoxelBoundingBox();
    return py::make_tuple(py::make_tuple(b.min()[0], b.min()[1], b.min()[2]),
                          py::make_tuple(b.max()[0], b.max()[1], b.max()[2]));
}

/// The values over the index box [lo, hi] (inclusive) as a float32 array in the axis order @a axes,
/// without a copy.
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
                if (b[e][c] < std::numeric_limits<std::int32_t>::min()
                    || b[e][c] > std::numeric_limits<std::int32_t>::max())
                    badArgument("bbox: corner outside the VDB index range");
            if (b[1][c] < b[0][c])
                badArgument("bbox: max below min on axis " + std::to_string(c)
                            + ": expected min <= max");
            lo[c] = int(b[0][c]);
            hi[c] = int(b[1][c]);
        }
    } else {
        if (g.grid->activeVoxelCount() == 0)
            badArgument("grid '" + g.grid->getName()
                        + "' has no active voxels: give the bbox to read");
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
    const std::array<py::ssize_t, 3> xyzStride{
        {4, 4 * py::ssize_t(dims[0]), 4 * py::ssize_t(dims[0]) * dims[1]}};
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
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, p.size, 4096),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                              for (std::size_t i = r.begin(); i != r.end(); ++i) {
                                  const openvdb::Vec3d q = toWorld ? x.indexToWorld(p.data[i])
                                                                   : x.worldToIndex(p.data[i]);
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
    if (!map->isLinear())
        badArgument("the transform is not affine (" + map->type() + "): it has no matrix");
    const openvdb::Mat4d m = map->getAffineMap()->getMat4(); // row-vector form: world = ijk * m
    py::array_t<double> out({py::ssize_t(4), py::ssize_t(4)});
    auto o = out.mutable_unchecked<2>();
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) o(r, c) = m(c, r);
    return out;
}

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
        if (auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(b))
            out.append(PyGrid{g});
        else
            skipped +=
                (skipped.empty() ? "" : ", ") + ("'" + b->getName() + "' (" + b->valueType() + ")");
    }
    if (out.size() == 0)
        selectFloatGrid(contents.grids, "", path); // throws: says what the file holds
    if (!skipped.empty())
        PyErr_WarnEx(
            PyExc_UserWarning,
            (path + ": skipped the grids that do not hold float values: " + skipped).c_str(), 1);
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
            if (!py::isinstance<PyGrid>(g))
                badArgument("write: expected a Grid or a sequence of Grids");
            vec.push_back(g.cast<const PyGrid&>().grid);
        }
    }
    if (vec.empty()) badArgument("write: no grids given: expected at least one Grid");
    py::gil_scoped_release nogil;
    initialize();
    writeGridsAtomic(path, vec);
}

} // namespace

void bindGrids(py::module_& m)
{
    py::class_<PyTransform>(
        m, "Transform", py::module_local(),
        "Index-to-world map of a grid: voxel centres at integer index coordinates.")
        .def(
            "index_to_world",
            [](const PyTransform& t, py::handle p) { return mapPoints(t, p, true); },
            py::arg("points"), "World positions (N, 3) float64 of index-space points (N, 3).")
        .def(
            "world_to_index",
            [](const PyTransform& t, py::handle p) { return mapPoints(t, p, false); },
            py::arg("points"), "Index-space positions (N, 3) float64 of world points (N, 3).")
        .def_property_readonly(
            "matrix", &transformMatrix,
            "4x4 float64 M with world = M @ (x, y, z, 1), (x, y, z) the VDB index.")
        .def_property_readonly(
            "voxel_size",
            [](const PyTransform& t) {
                const openvdb::Vec3d v = t.xform->voxelSize();
                return py::make_tuple(v[0], v[1], v[2]);
            },
            "World length of a voxel's edges along index x, y, z.")
        .def("__repr__", [](const PyTransform& t) {
            std::ostringstream s;
            s << "<splinevdb.Transform " << t.xform->mapType() << " voxel size "
              << t.xform->voxelSize() << ">";
            return s.str();
        });

    py::class_<PyGrid>(m, "Grid", py::module_local(), "A sparse float grid (OpenVDB FloatGrid).")
        .def_property(
            "name", [](const PyGrid& g) { return g.grid->getName(); },
            [](PyGrid& g, const std::string& n) {
                if (n.empty()) badArgument("empty grid name: expected a name such as \"density\"");
                g.grid->setName(n);
            })
        .def_property_readonly("transform",
                               [](const PyGrid& g) { return PyTransform{g.grid->transformPtr()}; })
        .def_property_readonly("background", [](const PyGrid& g) { return g.grid->background(); })
        .def_property_readonly("active_voxel_count",
                               [](const PyGrid& g) { return g.grid->activeVoxelCount(); })
        .def_property_readonly(
            "bbox",
            [](const PyGrid& g) -> py::object {
                if (g.grid->activeVoxelCount() == 0) return py::none();
                return bboxOf(*g.grid);
            },
            "Index bounding box of the active voxels ((xmin, ymin, zmin), (xmax, ymax, zmax)), "
            "inclusive; None if empty.")
        .def_property_readonly("grid_class", [](const PyGrid& g) { return gridClassName(*g.grid); })
        .def_property_readonly(
            "is_coefficients",
            [](const PyGrid& g) {
                CoefficientInfo info;
                return coefficientInfo(*g.grid, info);
            },
            "True for a B-spline coefficient grid (Grid.coefficients()).")
        .def("to_numpy", &toNumpy, py::arg("axes") = "zyx", py::arg("bbox") = py::none(),
             "Values over the index box bbox (default: the active voxels' bbox) as float32, "
             "indexed as axes says.")
        .def("coefficients", &coefficientsOf, py::arg("tolerance") = 1e-6,
             "The sparse interpolating cubic B-spline coefficients of this grid, as a new Grid.")
        .def("__repr__", [](const PyGrid& g) {
            std::ostringstream s;
            s << "<splinevdb.Grid '" << g.grid->getName() << "' " << g.grid->activeVoxelCount()
              << " active voxels>";
            return s.str();
        });

    m.def("from_numpy", &fromNumpy, py::arg("array"), py::arg("spacing") = py::none(),
          py::arg("origin") = py::none(), py::arg("axes") = "zyx", py::arg("background") = 0.0f,
          py::arg("tolerance") = 0.0f, py::arg("name") = "density", py::arg("affine") = py::none(),
          "A Grid from a 3-D array; see docs/python.md.");
    m.def("read", &readFile, py::arg("path"), py::arg("grid") = py::none(),
          "The float grids of a .vdb file (a list), or the one named grid.");
    m.def("write", &writeFile, py::arg("path"), py::arg("grids"),
          "Writes a Grid or a sequence of Grids to a .vdb file atomically.");
}

} // namespace pymodule
} // namespace splinevdb
