# libFuzzer targets (SPLINEVDB_FUZZ=ON, clang only): one per header parser and one for the .vdb loading path.
# Built and run by tools/fuzz.sh.
file(GLOB FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${FUZZ_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE splinevdb)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
# fuzz_dicom loads the DICOM plugin: build it with the target.
if(TARGET fuzz_dicom AND TARGET splinevdb_dicom)
  add_dependencies(fuzz_dicom splinevdb_dicom)
endif()
# fuzz_hdf5 loads the HDF5 plugin.
if(TARGET fuzz_hdf5 AND TARGET splinevdb_hdf5)
  add_dependencies(fuzz_hdf5 splinevdb_hdf5)
endif()
