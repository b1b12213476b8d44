# FindCCD: libccd through pkg-config. Defines CCD_FOUND and the target CCD::CCD.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(PC_CCD QUIET ccd)
endif()
find_path(CCD_INCLUDE_DIR ccd/ccd.h HINTS ${PC_CCD_INCLUDE_DIRS})
find_library(CCD_LIBRARY NAMES ccd HINTS ${PC_CCD_LIBRARY_DIRS})
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(CCD REQUIRED_VARS CCD_LIBRARY CCD_INCLUDE_DIR
  VERSION_VAR PC_CCD_VERSION)
if(CCD_FOUND AND NOT TARGET CCD::CCD)
  add_library(CCD::CCD UNKNOWN IMPORTED)
  set_target_properties(CCD::CCD PROPERTIES
    IMPORTED_LOCATION "${CCD_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${CCD_INCLUDE_DIR}")
endif()
mark_as_advanced(CCD_INCLUDE_DIR CCD_LIBRARY)
