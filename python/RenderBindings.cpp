// render and convert: the library's renderer and convert pipeline from Python.
#include "Bindings.h"

#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/march/Render.h>
#include <splinevdb/pipeline/Convert.h>
#include <splinevdb/sample/Filter.h>

#include <optional>

namespace py = pybind11;

namespace splinevdb {
namespace pymodule {

namespace {

std::optional<openvdb::Vec3d> optionalTriple(const std::optional<py::object>& o, const char* what)
{
    if (!o || o->is_none()) return std::nullopt;
    return tripleOf(*o, what);
}

py::array_t<float> renderGrid(const PyGrid& g, std::optional<std::string> mode,
                              std::optional<float> iso, int width, int height,
                              std::optional<py::object> eye, std::optional<py::object> lookat,
                              py::object up, double fov, const std::string& projection,
                              const std::string& filter, const std::string& gradient,
                              const std::string& tf, double step,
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
    if (projection == "perspective")
        opt.camera.projection = Projection::Perspective;
    else if (projection == "orthographic")
        opt.camera.projection = Projection::Orthographic;
    else
        badArgument("unknown projection '" + projection
                    + "': expected perspective or orthographic");
    const openvdb::FloatGrid* coeff = coefficients ? coefficients->grid.get() : nullptr;
    if (coeff) {
        CoefficientInfo info;
        if (!coefficientInfo(*coeff, info) || info.sourceGrid != g.grid->getName())
            badArgument("coefficients: expected the coefficient grid of '" + g.grid->getName()
                        + "' (Grid.coefficients())");
    }
    RenderImage img;
    {
        py::gil_scoped_release nogil;
        img = render(*g.grid, coeff, opt);
    }
    auto* rgba = new std::vector<float>(std::move(img.rgba));
    py::capsule owner(rgba, [](void* p) { delete static_cast<std::vector<float>*>(p); });
    return py::array_t<float>({py::ssize_t(img.height), py::ssize_t(img.width), py::ssize_t(4)},
                              rgba->data(), owner);
}

py::dict convertFile(const std::string& input, const std::string& output, py::kwargs kw)
{
    ConvertOptions opt;
    for (auto item : kw) {
        const std::string key = py::str(item.first);
        py::handle v = item.second;
        if (key == "axes")
            opt.read.axes = parseAxes(v.cast<std::string>());
        else if (key == "spacing")
            opt.read.spacing = tripleOf(v, "spacing");
        else if (key == "origin")
            opt.read.origin = tripleOf(v, "origin");
        else if (key == "format")
            opt.read.format = v.cast<std::string>();
        else if (key == "background")
            opt.background = v.cast<float>();
        else if (key == "tolerance")
            opt.grid.tolerance = v.cast<float>();
        else if (key == "name")
            opt.grid.name = v.cast<std::string>();
        else if (key == "coefficients")
            opt.coefficients = v.cast<bool>();
        else if (key == "coefficient_tolerance")
            opt.coeff.relTolerance = v.cast<double>();
        else if (key == "half")
            opt.output.half = v.cast<bool>();
        else if (key == "compression")
            opt.output.compression = v.cast<std::string>();
        else if (key == "nan") {
            const std::string n = v.cast<std::string>();
            if (n == "error")
                opt.grid.nonFinite = NonFinitePolicy::Error;
            else if (n == "zero")
                opt.grid.nonFinite = NonFinitePolicy::Zero;
            else if (n == "background")
                opt.grid.nonFinite = NonFinitePolicy::Background;
            else
                badArgument("nan='" + n + "': expected error, zero or background");
        } else {
            badArgument(
                "convert: unknown option '" + key
                + "': expected axes, spacing, origin, format, background, "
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

void bindRender(py::module_& m)
{
    m.def(
        "render", &renderGrid, py::arg("grid"), py::kw_only(), py::arg("mode") = "iso",
        py::arg("iso") = py::none(), py::arg("width") = 512, py::arg("height") = 512,
        py::arg("eye") = py::none(), py::arg("lookat") = py::none(),
        py::arg("up") = py::make_tuple(0.0, 1.0, 0.0), py::arg("fov") = 40.0,
        py::arg("projection") = "perspective", py::arg("filter") = "bspline-interp",
        py::arg("gradient") = "analytic", py::arg("tf") = "fog", py::arg("step") = 0.5,
        py::arg("coefficients") = py::none(),
        "An (height, width, 4) float32 image of the grid (premultiplied RGBA, row 0 at the top).");
    m.def("convert", &convertFile, py::arg("input"), py::arg("output"),
          "`splinevdb convert INPUT OUTPUT` with keyword options; returns a summary dict.");
}

} // namespace pymodule
} // namespace splinevdb
