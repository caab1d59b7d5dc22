# Debian 12's OpenImageIO CMake config lists /usr/include/opencv4 among its
# include directories even when OpenCV is not installed, which makes CMake
# refuse the imported target. Drop include directories that do not exist.
if(TARGET OpenImageIO::OpenImageIO)
  get_target_property(_svdb_oiio_inc OpenImageIO::OpenImageIO INTERFACE_INCLUDE_DIRECTORIES)
  if(_svdb_oiio_inc)
    set(_svdb_kept "")
    foreach(_d IN LISTS _svdb_oiio_inc)
      if(EXISTS "${_d}" OR _d MATCHES "^\\$<")
        list(APPEND _svdb_kept "${_d}")
      endif()
    endforeach()
    set_target_properties(OpenImageIO::OpenImageIO PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_svdb_kept}")
  endif()
endif()
