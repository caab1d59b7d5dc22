# Installs the built splinevdb into a scratch prefix, then configures, builds and
# runs a tiny user project that does find_package(splinevdb) and links
# splinevdb::splinevdb. Variables: SRC, BIN, WORK.
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BIN} --prefix ${WORK}/prefix
  RESULT_VARIABLE rc OUTPUT_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install failed: ${rc}")
endif()
# The benchmark harness is not part of the installed package.
if(EXISTS ${WORK}/prefix/include/splinevdb/bench)
  message(FATAL_ERROR "the benchmark harness headers were installed (include/splinevdb/bench)")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SRC}/tests/consumer/project -B ${WORK}/build
  -DCMAKE_PREFIX_PATH=${WORK}/prefix -DCMAKE_BUILD_TYPE=Release
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "configuring the consumer project failed:\n${out}\n${err}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK}/build RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "building the consumer project failed:\n${out}\n${err}")
endif()
file(MAKE_DIRECTORY ${WORK}/no_dicom)
execute_process(COMMAND ${WORK}/build/consumer ${WORK}/consumer.png ${WORK}/no_dicom ${WORK}/consumer.vdb
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "interpolation ok" OR NOT out MATCHES "image ok" OR NOT out MATCHES "dicom ok"
   OR NOT out MATCHES "vdb ok")
  message(FATAL_ERROR "consumer program failed (${rc}):\n${out}\n${err}")
endif()
message(STATUS "consumer: ${out}")

# The installed command line, run from outside the source and build trees with no LD_LIBRARY_PATH:
# bin/splinevdb finds lib/libsplinevdb.so and its plugins through its RPATH ($ORIGIN/../lib), and
# `bench` finds share/splinevdb/plot_bench.py relative to itself.
set(P ${WORK}/prefix)
foreach(f bin/splinevdb share/splinevdb/plot_bench.py lib/libsplinevdb_hdf5.so)
  if(NOT EXISTS ${P}/${f})
    message(FATAL_ERROR "cmake --install did not install ${f}")
  endif()
endforeach()
set(ENV{LD_LIBRARY_PATH} "")
unset(ENV{SPLINEVDB_PLOT_SCRIPT})
set(run ${WORK}/run)
file(MAKE_DIRECTORY ${run})
# A 32^3 u8 volume: x ramps over 48..79 (ASCII '0'..'O'), the same in every row.
string(REPEAT "0123456789:;<=>?@ABCDEFGHIJKLMNO" 1024 ramp)
file(WRITE ${run}/ramp.raw "${ramp}")
function(run_installed name)
  execute_process(COMMAND ${P}/bin/splinevdb ${ARGN} WORKING_DIRECTORY ${run}
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "installed splinevdb ${name} failed (${rc}):\n${out}\n${err}")
  endif()
  set(out "${out}" PARENT_SCOPE)
  set(err "${err}" PARENT_SCOPE)
endfunction()
run_installed(convert convert ramp.raw ramp.vdb --dims 32,32,32 --type u8 --coefficients -q)
run_installed(info info ramp.vdb)
if(NOT out MATCHES "32" OR NOT out MATCHES "density")
  message(FATAL_ERROR "installed splinevdb info ramp.vdb shows no 32^3 density grid:\n${out}")
endif()
run_installed(render render ramp.vdb ramp.png --res 64x64 --mode mip -q)
if(NOT EXISTS ${run}/ramp.png)
  message(FATAL_ERROR "installed splinevdb render wrote no ramp.png")
endif()
run_installed(bench bench --quick --no-ct --out ${run}/bench -q)
foreach(png pareto.png convergence.png tolerance.png)
  if(NOT EXISTS ${run}/bench/${png})
    message(FATAL_ERROR "installed splinevdb bench --quick wrote no ${png} (plots):\n${err}")
  endif()
endforeach()
message(STATUS "installed splinevdb: convert, info, render and bench --quick with plots ok")
