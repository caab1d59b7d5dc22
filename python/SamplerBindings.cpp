// Sampler bindings: reconstruction at arrays of points through the BatchSampler, without the GIL.
#include "Bindings.h"

#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/sample/BatchSampler.h>
#include <splinevdb/sample/Filter.h>
#include <splinevdb/sample/Sampler.h>

#include <optional>

namespace py = pybind11;

namespace splinevdb {
namespace pymodule {

namespace {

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

std::shared_ptr<PySampler> makeSampler(const PyGrid& grid, const std::string& filter,
                                       const std::string& gradient,
                                       std::optional<PyGrid> coefficients,
                                       const std::string& precision)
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
                badArgument("coefficients: grid '" + c.getName()
                            + "' is not a B-spline coefficient grid: expected "
                              "the result of Grid.coefficients()");
            if (info.sourceGrid != grid.grid->getName())
                badArgument("coefficients: grid '" + c.getName() + "' holds the coefficients of '"
                            + info.sourceGrid + "': expected those of '" + grid.grid->getName()
                            + "'");
            if (info.partial)
                badArgument("coefficients: grid '" + c.getName()
                            + "' was built for a region only: expected a complete one");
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
        badArgument("this Sampler has gradient='none': use values(), or a Sampler with a gradient "
                    "estimator");
    if (what == What::Hessians && !hasHessian(s.proto->filter()))
        badArgument(std::string("filter '") + filterName(s.proto->filter())
                    + "' has no second derivatives");
    const Points p = pointsOf(points, "points");
    const py::ssize_t n = py::ssize_t(p.size);
    py::array_t<float> values = newFloatArray({n});
    py::array_t<float> grads = newFloatArray(what == What::Values ? std::vector<py::ssize_t>{0}
                                                                  : std::vector<py::ssize_t>{n, 3});
    py::array_t<float> hess = newFloatArray(
        what == What::Hessians ? std::vector<py::ssize_t>{n, 3, 3} : std::vector<py::ssize_t>{0});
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

} // namespace

void bindSampler(py::module_& m)
{
    py::class_<PySampler, std::shared_ptr<PySampler>>(
        m, "Sampler", py::module_local(), "Reconstructs a grid's field at arrays of points.")
        .def(py::init(&makeSampler), py::arg("grid"), py::arg("filter") = "bspline-interp",
             py::arg("gradient") = "analytic", py::arg("coefficients") = py::none(),
             py::arg("precision") = "float")
        .def(
            "sample",
            [](const PySampler& s, py::handle p, const std::string& space) {
                return samplePoints(s, p, space, What::Gradients);
            },
            py::arg("points"), py::arg("space") = "world",
            "(values (N,), gradients (N, 3)) float32.")
        .def(
            "values",
            [](const PySampler& s, py::handle p, const std::string& space) {
                return samplePoints(s, p, space, What::Values);
            },
            py::arg("points"), py::arg("space") = "world", "values (N,) float32.")
        .def(
            "hessian",
            [](const PySampler& s, py::handle p, const std::string& space) {
                return samplePoints(s, p, space, What::Hessians);
            },
            py::arg("points"), py::arg("space") = "world",
            "(values (N,), gradients (N, 3), hessians (N, 3, 3)) float32.")
        .def_property_readonly("grid", [](const PySampler& s) { return PyGrid{s.data}; })
        .def_property_readonly("coefficients",
                               [](const PySampler& s) -> py::object {
                                   if (!s.coefficients) return py::none();
                                   return py::cast(PyGrid{s.coefficients});
                               })
        .def_property_readonly(
            "filter", [](const PySampler& s) { return std::string(filterName(s.proto->filter())); })
        .def_property_readonly(
            "gradient",
            [](const PySampler& s) { return std::string(gradientName(s.proto->gradient())); })
        .def_property_readonly("precision", [](const PySampler& s) {
            return std::string(s.proto->precision() == Precision::Double ? "double" : "float");
        });
}

} // namespace pymodule
} // namespace splinevdb
