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
# The OpenImageIO code lives in a plugin loaded on first use (src/plugin/ImagePlugin.h): OpenImageIO
# links about 260 shared libraries, 0.34 s at every process start.
set(SPLINEVDB_IMAGE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/write/ImageWriterOiio.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/read/TiffStackReaderOiio.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/plugin/ImagePluginEntry.cpp)
list(REMOVE_ITEM SPLINEVDB_SOURCES ${SPLINEVDB_IMAGE_SOURCES})
# The GDCM code too (src/read/DicomPlugin.h): GDCM, OpenSSL and its dictionaries cost about
# 30 ms at every process start.
set(SPLINEVDB_DICOM_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/read/DicomReaderGdcm.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/read/DicomHeaderGdcm.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/read/DicomPluginEntry.cpp)
list(REMOVE_ITEM SPLINEVDB_SOURCES ${SPLINEVDB_DICOM_SOURCES})
list(REMOVE_ITEM SPLINEVDB_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/read/Hdf5ReaderHdf5.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/read/Hdf5PluginEntry.cpp) # the HDF5 plugin (below)
add_library(splinevdb ${SPLINEVDB_SOURCES} ${SPLINEVDB_HEADERS})
add_library(splinevdb::splinevdb ALIAS splinevdb)
target_include_directories(splinevdb PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_options(splinevdb PRIVATE ${SPLINEVDB_WARNINGS})
target_link_libraries(splinevdb
  PUBLIC OpenVDB::openvdb TBB::tbb
  PRIVATE glm::glm nlohmann_json::nlohmann_json ZLIB::ZLIB Threads::Threads ${CMAKE_DL_LIBS})
get_target_property(SPLINEVDB_LIBRARY_TYPE splinevdb TYPE)
if(SPLINEVDB_LIBRARY_TYPE STREQUAL "SHARED_LIBRARY")
  add_library(splinevdb_image MODULE ${SPLINEVDB_IMAGE_SOURCES})
  set_target_properties(splinevdb_image PROPERTIES PREFIX "lib" OUTPUT_NAME splinevdb_image
    LIBRARY_OUTPUT_DIRECTORY $<TARGET_FILE_DIR:splinevdb>)
  target_compile_options(splinevdb_image PRIVATE ${SPLINEVDB_WARNINGS})
  target_include_directories(splinevdb_image PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(splinevdb_image PRIVATE splinevdb OpenImageIO::OpenImageIO)
  # Whatever links the library gets the plugin built too.
  add_custom_target(splinevdb_image_plugin ALL DEPENDS splinevdb_image)
else()
  target_sources(splinevdb PRIVATE ${SPLINEVDB_IMAGE_SOURCES})
  target_compile_definitions(splinevdb PRIVATE SPLINEVDB_IMAGE_BUILTIN)
  target_link_libraries(splinevdb PRIVATE OpenImageIO::OpenImageIO)
endif()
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
if(SPLINEVDB_LIBRARY_TYPE STREQUAL "SHARED_LIBRARY")
  add_library(splinevdb_dicom MODULE ${SPLINEVDB_DICOM_SOURCES})
  set_target_properties(splinevdb_dicom PROPERTIES PREFIX "lib" OUTPUT_NAME splinevdb_dicom
    LIBRARY_OUTPUT_DIRECTORY $<TARGET_FILE_DIR:splinevdb>)
  target_compile_options(splinevdb_dicom PRIVATE ${SPLINEVDB_WARNINGS})
  target_include_directories(splinevdb_dicom PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${GDCM_INCLUDE_DIR})
  target_link_libraries(splinevdb_dicom PRIVATE splinevdb ${SPLINEVDB_GDCM_LIBRARIES})
  add_custom_target(splinevdb_dicom_plugin ALL DEPENDS splinevdb_dicom)
else()
  target_sources(splinevdb PRIVATE ${SPLINEVDB_DICOM_SOURCES})
  target_compile_definitions(splinevdb PRIVATE SPLINEVDB_DICOM_BUILTIN)
  target_include_directories(splinevdb PRIVATE ${GDCM_INCLUDE_DIR})
  target_link_libraries(splinevdb PRIVATE ${SPLINEVDB_GDCM_LIBRARIES})
endif()
add_library(splinevdb_bench STATIC ${SPLINEVDB_BENCH_SOURCES} ${SPLINEVDB_BENCH_HEADERS})
target_compile_options(splinevdb_bench PRIVATE ${SPLINEVDB_WARNINGS})
target_link_libraries(splinevdb_bench PUBLIC splinevdb)
# HDF5 too (src/read/Hdf5Plugin.h): libhdf5 links libcurl, OpenSSL, Kerberos and LDAP.
# FindHDF5 needs the C language enabled: find Debian's serial HDF5 directly.
find_path(HDF5_C_INCLUDE_DIR hdf5.h PATH_SUFFIXES hdf5/serial REQUIRED)
find_library(HDF5_C_LIBRARY NAMES hdf5_serial hdf5 REQUIRED)
set(SPLINEVDB_HDF5_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/read/Hdf5ReaderHdf5.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/read/Hdf5PluginEntry.cpp)
if(SPLINEVDB_LIBRARY_TYPE STREQUAL "SHARED_LIBRARY")
  add_library(splinevdb_hdf5 MODULE ${SPLINEVDB_HDF5_SOURCES})
  set_target_properties(splinevdb_hdf5 PROPERTIES PREFIX "lib" OUTPUT_NAME splinevdb_hdf5
    LIBRARY_OUTPUT_DIRECTORY $<TARGET_FILE_DIR:splinevdb>)
  target_compile_options(splinevdb_hdf5 PRIVATE ${SPLINEVDB_WARNINGS})
  target_include_directories(splinevdb_hdf5 PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${HDF5_C_INCLUDE_DIR})
  target_link_libraries(splinevdb_hdf5 PRIVATE splinevdb ${HDF5_C_LIBRARY})
  add_custom_target(splinevdb_hdf5_plugin ALL DEPENDS splinevdb_hdf5)
else()
  target_sources(splinevdb PRIVATE ${SPLINEVDB_HDF5_SOURCES})
  target_compile_definitions(splinevdb PRIVATE SPLINEVDB_HDF5_BUILTIN)
  target_include_directories(splinevdb PRIVATE ${HDF5_C_INCLUDE_DIR})
  target_link_libraries(splinevdb PRIVATE ${HDF5_C_LIBRARY})
endif()
configure_file(tools/cmake/Version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/splinevdb/Version.h @ONLY)

# ---------------------------------------------------------------- CLI
file(GLOB SPLINEVDB_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tools/cli/*.cpp)
if(SPLINEVDB_CLI_SOURCES)
  add_executable(splinevdb_cli ${SPLINEVDB_CLI_SOURCES})
  set_target_properties(splinevdb_cli PROPERTIES OUTPUT_NAME splinevdb)
  target_compile_options(splinevdb_cli PRIVATE ${SPLINEVDB_WARNINGS})
  target_link_libraries(splinevdb_cli PRIVATE splinevdb splinevdb_bench CLI11::CLI11 glm::glm)
  target_link_options(splinevdb_cli PRIVATE -Wl,--as-needed)
  if(TARGET splinevdb_dicom)
    add_dependencies(splinevdb_cli splinevdb_dicom)
  endif()
  if(TARGET splinevdb_image)
    add_dependencies(splinevdb_cli splinevdb_image)
  endif()
  if(TARGET splinevdb_hdf5)
    add_dependencies(splinevdb_cli splinevdb_hdf5)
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
if(TARGET splinevdb_dicom)
  install(TARGETS splinevdb_dicom LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
endif()
if(TARGET splinevdb_image)
  install(TARGETS splinevdb_image LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
endif()
if(TARGET splinevdb_hdf5)
  install(TARGETS splinevdb_hdf5 LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
endif()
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
