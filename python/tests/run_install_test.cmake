# Installs the build into a scratch prefix and imports the module from there alone (no build
# directory on PYTHONPATH nor as the working directory), checking it is the installed file and that it converts and samples.
# Variables: BIN, WORK, PYTHON, MODULE_DIR.
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BIN} --prefix ${WORK}/prefix RESULT_VARIABLE rc OUTPUT_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install failed: ${rc}")
endif()
set(script "import sys, numpy as np, splinevdb
assert splinevdb.__file__.startswith(sys.argv[1]), splinevdb.__file__
g = splinevdb.from_numpy(np.ones((4, 4, 4), np.float32))
v = splinevdb.Sampler(g).values(np.array([[1.0, 2.0, 1.0]]))  # a voxel centre: the interpolating spline gives the sample
assert abs(v[0] - 1.0) < 1e-5, v
print('installed module ok', splinevdb.__file__)")
execute_process(COMMAND ${CMAKE_COMMAND} -E env --unset=PYTHONPATH PYTHONPATH=${WORK}/prefix/${MODULE_DIR}
  ${PYTHON} -c "${script}" ${WORK}/prefix/${MODULE_DIR} WORKING_DIRECTORY ${WORK}
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "installed module ok")
  message(FATAL_ERROR "importing the installed module failed (${rc}):\n${out}\n${err}")
endif()
message(STATUS "${out}")
