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
