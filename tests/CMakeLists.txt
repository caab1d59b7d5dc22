find_package(GTest REQUIRED)
include(GoogleTest)

# Python with Debian's scipy/numpy (the pyenv python3 on PATH lacks them).
find_program(SPLINEVDB_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)

# One test program per module directory, mirroring src/.
file(GLOB TEST_MODULE_DIRS LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(mod ${TEST_MODULE_DIRS})
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${mod} AND NOT mod STREQUAL "bench" AND NOT mod STREQUAL "data"
     AND NOT mod STREQUAL "consumer" AND NOT mod STREQUAL "fuzz")
    file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${mod}/*.cpp)
    if(SPLINEVDB_SANITIZE)
      # Nine grid types' trees take 7 minutes to compile under ASan (see the file's header); the
      # walk it tests runs under ASan in test_vdb_structure.cpp and fuzz_vdb.
      list(FILTER srcs EXCLUDE REGEX "/io/test_vdb_structure_types\\.cpp$")
    endif()
    if(srcs)
      add_executable(test_${mod} ${srcs} ${CMAKE_CURRENT_SOURCE_DIR}/TestSupport.cpp)
      # src/ too: a private header is tested where its contract is not visible through the public API
      target_include_directories(test_${mod} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
      target_compile_options(test_${mod} PRIVATE ${SPLINEVDB_WARNINGS})
      target_compile_definitions(test_${mod} PRIVATE
        SPLINEVDB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
        SPLINEVDB_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
        SPLINEVDB_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
        SPLINEVDB_CLI="$<$<TARGET_EXISTS:splinevdb_cli>:$<TARGET_FILE:splinevdb_cli>>"
        SPLINEVDB_PYTHON="${SPLINEVDB_SYSTEM_PYTHON}")
      target_link_libraries(test_${mod} PRIVATE splinevdb GTest::gtest GTest::gtest_main)
      if(mod STREQUAL "bench_checks")
        target_link_libraries(test_${mod} PRIVATE splinevdb_bench)
      endif()
      if(mod STREQUAL "robust")
        target_link_libraries(test_${mod} PRIVATE ZLIB::ZLIB) # writes gzip streams cut short
      endif()
      if(TARGET splinevdb_cli)
        add_dependencies(test_${mod} splinevdb_cli)
      endif()
      get_property(plugins GLOBAL PROPERTY SPLINEVDB_PLUGIN_TARGETS)
      if(plugins)
        add_dependencies(test_${mod} ${plugins})
      endif()
      gtest_discover_tests(test_${mod} TEST_PREFIX "${mod}." DISCOVERY_TIMEOUT 60
        PROPERTIES ENVIRONMENT "SPLINEVDB_TMP=${CMAKE_CURRENT_BINARY_DIR}/tmp")
    endif()
  endif()
endforeach()

# The distributed renderer's end-to-end tests run splinevdb-mpi under mpirun (skipped without MPI).
if(TARGET test_distrib)
  target_compile_definitions(test_distrib PRIVATE
    SPLINEVDB_MPI_TOOL="$<$<TARGET_EXISTS:splinevdb_mpi>:$<TARGET_FILE:splinevdb_mpi>>"
    SPLINEVDB_MPIEXEC="${SPLINEVDB_MPIEXEC}")
  if(TARGET splinevdb_mpi)
    add_dependencies(test_distrib splinevdb_mpi)
  endif()
endif()

# A user's project built against the installed package (find_package(splinevdb)).
add_test(NAME install.consumer_project
  COMMAND ${CMAKE_COMMAND}
    -DSRC=${PROJECT_SOURCE_DIR} -DBIN=${PROJECT_BINARY_DIR}
    -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer_work
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)
set_tests_properties(install.consumer_project PROPERTIES TIMEOUT 600)

if(SPLINEVDB_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
  foreach(b ${bench_srcs})
    get_filename_component(bn ${b} NAME_WE)
    add_executable(${bn} ${b})
    target_compile_options(${bn} PRIVATE ${SPLINEVDB_WARNINGS})
    target_include_directories(${bn} PRIVATE ${PROJECT_SOURCE_DIR}/src) # private headers of what they measure
    target_link_libraries(${bn} PRIVATE splinevdb benchmark::benchmark)
  endforeach()
endif()

# The #include lines of include/ and src/ follow the stage order (tools/check_stage_order.py).
if(SPLINEVDB_SYSTEM_PYTHON)
  add_test(NAME layout.stage_order COMMAND ${SPLINEVDB_SYSTEM_PYTHON} ${PROJECT_SOURCE_DIR}/tools/check_stage_order.py ${PROJECT_SOURCE_DIR})
  add_test(NAME layout.sizes COMMAND ${SPLINEVDB_SYSTEM_PYTHON} ${PROJECT_SOURCE_DIR}/tools/check_sizes.py ${PROJECT_SOURCE_DIR})
endif()
