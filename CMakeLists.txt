cmake_minimum_required(VERSION 3.20)
project(splinevdb VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SPLINEVDB_NATIVE "Optimise for this machine's CPU (-march=native); binaries are not portable" OFF)
option(SPLINEVDB_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SPLINEVDB_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(SPLINEVDB_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SPLINEVDB_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only; instruments everything for ASan+UBSan)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

include(GNUInstallDirs)
# Installed programs and plugins find libsplinevdb.so relative to themselves (bin/../lib, lib/../lib),
# wherever the prefix is; the build tree keeps CMake's absolute build RPATH.
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")

# OpenVDB 10 on Debian ships only FindOpenVDB.cmake (it needs boost-iostreams).
list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
find_package(OpenVDB REQUIRED)
find_package(TBB REQUIRED)
find_package(OpenImageIO REQUIRED)
include(${CMAKE_CURRENT_SOURCE_DIR}/tools/cmake/FixOpenImageIO.cmake)
find_package(glm REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(ZLIB REQUIRED)
find_package(EXPAT REQUIRED) # the XML part of VTK .vti files
find_package(Threads REQUIRED)

set(SPLINEVDB_WARNINGS -Wall -Wextra)
if(SPLINEVDB_NATIVE)
  add_compile_options(-march=native)
endif()
if(SPLINEVDB_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(SPLINEVDB_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SPLINEVDB_FUZZ needs clang (configure with CXX=clang++ CC=clang)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---------------------------------------------------------------- library
file(GLOB_RECURSE SPLINEVDB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
file(GLOB_RECURSE SPLINEVDB_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/include/splinevdb/*.h)
# The benchmark harness (include/splinevdb/bench, src/bench) is its own static library, splinevdb_bench,
# linked by the CLI's `bench` command and the tests; it is not part of the installed library.
file(GLOB SPLINEVDB_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/bench/*.cpp)
file(GLOB SPLINEVDB_BENCH_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/include/splinevdb/bench/*.h)
list(REMOVE_ITEM SPLINEVDB_SOURCES ${SPLINEVDB_BENCH_SOURCES})
list(REMOVE_ITEM SPLINEVDB_HEADERS ${SPLINEVDB_BENCH_HEADERS})
# Heavy dependencies live in plugins loaded on first use (splinevdb_add_plugin below), so a
# process pays only for the formats it touches:
# - OpenImageIO (src/plugin/ImagePlugin.h) links about 260 shared libraries, 0.34 s at every start;
# - GDCM (src/read/DicomPlugin.h), OpenSSL and its dictionaries cost about 30 ms at every start;
# - libhdf5 (src/read/Hdf5Plugin.h) links libcurl, OpenSSL, Kerberos and LDAP.
set(SPLINEVDB_IMAGE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/write/ImageWriterOiio.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/read/TiffStackReaderOiio.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/plugin/ImagePluginEntry.cpp)
set(SPLINEVDB_DICOM_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/read/DicomReaderGdcm.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/read/DicomHeaderGdcm.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/read/DicomPluginEntry.cpp)
set(SPLINEVDB_HDF5_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/read/Hdf5ReaderHdf5.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/read/Hdf5PluginEntry.cpp)
list(REMOVE_ITEM SPLINEVDB_SOURCES ${SPLINEVDB_IMAGE_SOURCES} ${SPLINEVDB_DICOM_SOURCES} ${SPLINEVDB_HDF5_SOURCES})
add_library(splinevdb ${SPLINEVDB_SOURCES} ${SPLINEVDB_HEADERS})
add_library(splinevdb::splinevdb ALIAS splinevdb)
target_include_directories(splinevdb PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_options(splinevdb PRIVATE ${SPLINEVDB_WARNINGS})
target_link_libraries(splinevdb
  PUBLIC OpenVDB::openvdb TBB::tbb
  PRIVATE glm::glm nlohmann_json::nlohmann_json ZLIB::ZLIB EXPAT::EXPAT Threads::Threads ${CMAKE_DL_LIBS})
get_target_property(SPLINEVDB_LIBRARY_TYPE splinevdb TYPE)
# splinevdb_add_plugin(NAME BUILTIN_DEFINE D SOURCES ... [INCLUDES ...] [LIBRARIES ...]): a shared
# library build makes the module libsplinevdb_NAME.so beside libsplinevdb.so (built with whatever
# links the library, installed beside it, listed in the global property SPLINEVDB_PLUGIN_TARGETS
# for the programs that load it); a static build compiles the sources into the library with D
# defined.
function(splinevdb_add_plugin name)
  cmake_parse_arguments(P "" "BUILTIN_DEFINE" "SOURCES;INCLUDES;LIBRARIES" ${ARGN})
  if(SPLINEVDB_LIBRARY_TYPE STREQUAL "SHARED_LIBRARY")
    set(t splinevdb_${name})
    add_library(${t} MODULE ${P_SOURCES})
    set_target_properties(${t} PROPERTIES PREFIX "lib" OUTPUT_NAME ${t}
      LIBRARY_OUTPUT_DIRECTORY $<TARGET_FILE_DIR:splinevdb>)
    target_compile_options(${t} PRIVATE ${SPLINEVDB_WARNINGS})
    target_include_directories(${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${P_INCLUDES})
    target_link_libraries(${t} PRIVATE splinevdb ${P_LIBRARIES})
    add_custom_target(${t}_plugin ALL DEPENDS ${t})
    install(TARGETS ${t} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
    set_property(GLOBAL APPEND PROPERTY SPLINEVDB_PLUGIN_TARGETS ${t})
  else()
    target_sources(splinevdb PRIVATE ${P_SOURCES})
    target_compile_definitions(splinevdb PRIVATE ${P_BUILTIN_DEFINE})
    if(P_INCLUDES)
      target_include_directories(splinevdb PRIVATE ${P_INCLUDES})
    endif()
    target_link_libraries(splinevdb PRIVATE ${P_LIBRARIES})
  endif()
endfunction()
splinevdb_add_plugin(image BUILTIN_DEFINE SPLINEVDB_IMAGE_BUILTIN SOURCES ${SPLINEVDB_IMAGE_SOURCES}
  LIBRARIES OpenImageIO::OpenImageIO)
# Medical formats. Debian's teem and NIfTI CMake configs are broken: find the files directly.
find_path(TEEM_INCLUDE_DIR teem/nrrd.h REQUIRED)
find_library(TEEM_LIBRARY teem REQUIRED)
find_path(NIFTI_INCLUDE_DIR nifti/nifti2_io.h REQUIRED)
find_library(NIFTI2_LIBRARY nifti2 REQUIRED)
find_library(ZNZ_LIBRARY znz REQUIRED)
target_include_directories(splinevdb PRIVATE ${TEEM_INCLUDE_DIR} ${NIFTI_INCLUDE_DIR} ${NIFTI_INCLUDE_DIR}/nifti)
find_path(GDCM_INCLUDE_DIR gdcmImageReader.h PATH_SUFFIXES gdcm-3.0 REQUIRED)
find_library(GDCM_MSFF_LIBRARY gdcmMSFF REQUIRED)
find_library(GDCM_DSED_LIBRARY gdcmDSED REQUIRED)
find_library(GDCM_COMMON_LIBRARY gdcmCommon REQUIRED)
target_link_libraries(splinevdb PRIVATE ${TEEM_LIBRARY} ${NIFTI2_LIBRARY} ${ZNZ_LIBRARY})
# NanoVDB output (header-only, libnanovdb-dev): src/write/NanoVdbWriter.cpp.
find_path(NANOVDB_INCLUDE_DIR nanovdb/util/OpenToNanoVDB.h REQUIRED)
target_include_directories(splinevdb PRIVATE ${NANOVDB_INCLUDE_DIR})
set(SPLINEVDB_GDCM_LIBRARIES ${GDCM_MSFF_LIBRARY} ${GDCM_DSED_LIBRARY} ${GDCM_COMMON_LIBRARY})
splinevdb_add_plugin(dicom BUILTIN_DEFINE SPLINEVDB_DICOM_BUILTIN SOURCES ${SPLINEVDB_DICOM_SOURCES}
  INCLUDES ${GDCM_INCLUDE_DIR} LIBRARIES ${SPLINEVDB_GDCM_LIBRARIES})
add_library(splinevdb_bench STATIC ${SPLINEVDB_BENCH_SOURCES} ${SPLINEVDB_BENCH_HEADERS})
target_compile_options(splinevdb_bench PRIVATE ${SPLINEVDB_WARNINGS})
target_link_libraries(splinevdb_bench PUBLIC splinevdb)
# FindHDF5 needs the C language enabled: find Debian's serial HDF5 directly.
find_path(HDF5_C_INCLUDE_DIR hdf5.h PATH_SUFFIXES hdf5/serial REQUIRED)
find_library(HDF5_C_LIBRARY NAMES hdf5_serial hdf5 REQUIRED)
splinevdb_add_plugin(hdf5 BUILTIN_DEFINE SPLINEVDB_HDF5_BUILTIN SOURCES ${SPLINEVDB_HDF5_SOURCES}
  INCLUDES ${HDF5_C_INCLUDE_DIR} LIBRARIES ${HDF5_C_LIBRARY})
configure_file(tools/cmake/Version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/splinevdb/Version.h @ONLY)

# ---------------------------------------------------------------- CLI
file(GLOB SPLINEVDB_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli/*.cpp)
if(SPLINEVDB_CLI_SOURCES)
  add_executable(splinevdb_cli ${SPLINEVDB_CLI_SOURCES})
  set_target_properties(splinevdb_cli PROPERTIES OUTPUT_NAME splinevdb)
  target_compile_options(splinevdb_cli PRIVATE ${SPLINEVDB_WARNINGS})
  target_link_libraries(splinevdb_cli PRIVATE splinevdb splinevdb_bench CLI11::CLI11 glm::glm)
  target_link_options(splinevdb_cli PRIVATE -Wl,--as-needed)
  get_property(SPLINEVDB_PLUGIN_TARGETS GLOBAL PROPERTY SPLINEVDB_PLUGIN_TARGETS)
  if(SPLINEVDB_PLUGIN_TARGETS)
    add_dependencies(splinevdb_cli ${SPLINEVDB_PLUGIN_TARGETS})
  endif()
else()
  message(WARNING "tools/cli/*.cpp not found: the splinevdb CLI is not built")
endif()

# ---------------------------------------------------------------- MPI (sort-last distributed rendering)
# splinevdb-mpi links MPI; the library does not (the bricks and the compositing maths are in
# src/distrib/, MPI-free). Built when Open MPI (or another MPI) is found.
find_package(MPI COMPONENTS CXX QUIET)
if(MPI_CXX_FOUND AND TARGET splinevdb_cli)
  add_executable(splinevdb_mpi tools/mpi/main.cpp tools/cli/RenderArgs.cpp)
  set_target_properties(splinevdb_mpi PROPERTIES OUTPUT_NAME splinevdb-mpi)
  target_compile_options(splinevdb_mpi PRIVATE ${SPLINEVDB_WARNINGS})
  target_link_libraries(splinevdb_mpi PRIVATE splinevdb CLI11::CLI11 MPI::MPI_CXX)
  if(TARGET splinevdb_image)
    add_dependencies(splinevdb_mpi splinevdb_image)
  endif()
  set(SPLINEVDB_MPIEXEC "${MPIEXEC_EXECUTABLE}" CACHE INTERNAL "mpirun for the distributed tests")
  install(TARGETS splinevdb_mpi RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
else()
  message(STATUS "MPI not found: splinevdb-mpi is not built (apt-get install openmpi-bin libopenmpi-dev)")
endif()

# ---------------------------------------------------------------- install + exported package
install(TARGETS splinevdb EXPORT splinevdbTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
if(TARGET splinevdb_cli)
  install(TARGETS splinevdb_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  # `splinevdb bench` plots with it, looked for at bin/../share/splinevdb/ (tools/cli/BenchCommand.cpp).
  install(FILES tools/plot_bench.py DESTINATION ${CMAKE_INSTALL_DATADIR}/splinevdb)
endif()
install(DIRECTORY include/splinevdb DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h"
  PATTERN "bench" EXCLUDE)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/splinevdb/Version.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/splinevdb)
install(EXPORT splinevdbTargets NAMESPACE splinevdb:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/splinevdb)
include(CMakePackageConfigHelpers)
configure_package_config_file(tools/cmake/splinevdbConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/splinevdbConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/splinevdb)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/splinevdbConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/splinevdbConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/splinevdbConfigVersion.cmake
  tools/cmake/FixOpenImageIO.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/splinevdb)

# ---------------------------------------------------------------- tests
if(SPLINEVDB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SPLINEVDB_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# ---------------------------------------------------------------- Python module
option(SPLINEVDB_BUILD_PYTHON "Build the Python module when pybind11 and the Python headers are found" ON)
if(SPLINEVDB_BUILD_PYTHON)
  add_subdirectory(python)
endif()
