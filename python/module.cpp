// The Python module `splinevdb`: numpy arrays to sparse grids and back, .vdb files, and cubic
// B-spline sampling of values, gradients and Hessians at arrays of points. The API is described in
// docs/python.md. Everything heavy runs without the GIL, on TBB. The parts: GridBindings.cpp
// (Transform, Grid, from_numpy in FromNumpy.cpp, read, write), RenderBindings.cpp (render,
// convert), SamplerBindings.cpp (Sampler), Numpy.cpp (the helpers they share, Bindings.h).
#include "Bindings.h"

#include <splinevdb/io/VdbFile.h>
#include <splinevdb/Version.h>

namespace py = pybind11;
using namespace splinevdb;
using namespace splinevdb::pymodule;

PYBIND11_MODULE(splinevdb, m)
{
    m.doc() =
        "Sparse volumes on OpenVDB with exact cubic B-spline reconstruction (see docs/python.md).";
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
            PyErr_SetString(PyExc_ValueError,
                            (std::string("wrong argument type: ") + e.what()).c_str());
        }
    });

    bindGrids(m);
    bindRender(m);
    bindSampler(m);
}
