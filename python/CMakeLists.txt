# The Python module `splinevdb` (pybind11), built when pybind11 and the Python headers are found.
# Debian's interpreter by default: it is the one with numpy, scipy and pyopenvdb.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter the module is built for")
endif()
find_package(Python 3 COMPONENTS Interpreter Development.Module QUIET)
if(NOT Python_Development.Module_FOUND)
  message(STATUS "Python headers not found (Debian: python3-dev): the Python module is not built")
  return()
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "pybind11 not found (Debian: pybind11-dev): the Python module is not built")
  return()
endif()
message(STATUS "Python module: pybind11 ${pybind11_VERSION} for ${Python_EXECUTABLE} (${Python_VERSION})")

# build/python/splinevdb.cpython-*.so: importable with PYTHONPATH=build/python.
pybind11_add_module(splinevdb_python MODULE NO_EXTRAS module.cpp GridBindings.cpp FromNumpy.cpp SamplerBindings.cpp
  RenderBindings.cpp Numpy.cpp Bindings.h)
set_target_properties(splinevdb_python PROPERTIES OUTPUT_NAME splinevdb
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} CXX_VISIBILITY_PRESET hidden)
target_compile_options(splinevdb_python PRIVATE ${SPLINEVDB_WARNINGS})
target_link_libraries(splinevdb_python PRIVATE splinevdb)
# The module exports PyInit_splinevdb alone. Python dlopens it RTLD_LOCAL, so the module comes
# first in its own symbol scope: had it exported its instances of OpenVDB's template statics (the
# tree type names openvdb::initialize() sets once), OpenVDB would have bound its references to
# them, and the import crashed in openvdb::initialize().
target_link_options(splinevdb_python PRIVATE "LINKER:--version-script=${CMAKE_CURRENT_SOURCE_DIR}/module.map")
set_property(TARGET splinevdb_python APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/module.map)
get_property(SPLINEVDB_PLUGIN_TARGETS GLOBAL PROPERTY SPLINEVDB_PLUGIN_TARGETS)
if(SPLINEVDB_PLUGIN_TARGETS)
  add_dependencies(splinevdb_python ${SPLINEVDB_PLUGIN_TARGETS})
endif()
set(SPLINEVDB_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING
    "Where cmake --install puts the Python module, relative to the prefix")
install(TARGETS splinevdb_python LIBRARY DESTINATION ${SPLINEVDB_PYTHON_INSTALL_DIR})
# The installed module finds libsplinevdb in the same prefix, wherever the prefix is.
file(RELATIVE_PATH SPLINEVDB_PYTHON_TO_LIB /${SPLINEVDB_PYTHON_INSTALL_DIR} /${CMAKE_INSTALL_LIBDIR})
set_target_properties(splinevdb_python PROPERTIES INSTALL_RPATH "$ORIGIN/${SPLINEVDB_PYTHON_TO_LIB}")

# pytest, one CTest entry per test file.
if(SPLINEVDB_BUILD_TESTS)
  execute_process(COMMAND ${Python_EXECUTABLE} -c "import pytest, numpy" RESULT_VARIABLE SPLINEVDB_PYTEST_MISSING
                  OUTPUT_QUIET ERROR_QUIET)
  if(SPLINEVDB_PYTEST_MISSING)
    message(STATUS "pytest or numpy missing for ${Python_EXECUTABLE}: the Python tests are not registered")
  else()
    file(GLOB SPLINEVDB_PYTHON_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.py)
    foreach(t ${SPLINEVDB_PYTHON_TESTS})
      get_filename_component(tn ${t} NAME_WE)
      add_test(NAME python.${tn}
        COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${t}
        WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
      set_tests_properties(python.${tn} PROPERTIES
        ENVIRONMENT "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1;SPLINEVDB_TMP=${CMAKE_CURRENT_BINARY_DIR}/tmp;SPLINEVDB_CLI=$<$<TARGET_EXISTS:splinevdb_cli>:$<TARGET_FILE:splinevdb_cli>>"
        TIMEOUT 600)
    endforeach()
    # cmake --install puts an importable module in PREFIX/lib/python3/dist-packages.
    add_test(NAME python.install
      COMMAND ${CMAKE_COMMAND} -DBIN=${PROJECT_BINARY_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/install_work
        -DPYTHON=${Python_EXECUTABLE} -DMODULE_DIR=${SPLINEVDB_PYTHON_INSTALL_DIR}
        -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/run_install_test.cmake)
    set_tests_properties(python.install PROPERTIES TIMEOUT 300)
  endif()
endif()
