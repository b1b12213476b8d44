cmake_minimum_required(VERSION 3.21)

# The version lives in include/afford/version.hpp; parse it so there is one source.
file(READ "${CMAKE_CURRENT_SOURCE_DIR}/include/afford/version.hpp" _afford_version_hpp)
foreach(_part MAJOR MINOR PATCH)
  string(REGEX MATCH "#define AFFORD_VERSION_${_part} ([0-9]+)" _m "${_afford_version_hpp}")
  set(_afford_${_part} "${CMAKE_MATCH_1}")
endforeach()

project(afford
  VERSION ${_afford_MAJOR}.${_afford_MINOR}.${_afford_PATCH}
  DESCRIPTION "Learning feature-action associations for grasping unknown objects"
  LANGUAGES CXX)

option(AFFORD_BUILD_TESTS "Build the test suite" ${PROJECT_IS_TOP_LEVEL})
option(AFFORD_BUILD_EXAMPLES "Build the examples, the ODE simulator and the afford CLI" ${PROJECT_IS_TOP_LEVEL})
option(AFFORD_BUILD_BENCHMARKS "Build the Google Benchmark programs" ${PROJECT_IS_TOP_LEVEL})
option(AFFORD_WERROR "Treat compiler warnings as errors" OFF)
option(AFFORD_SANITIZE "Build tests and examples with AddressSanitizer + UBSan" OFF)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)
include(AffordWarnings)

find_package(Eigen3 3.3 REQUIRED CONFIG)
find_package(nanoflann REQUIRED CONFIG)
find_package(Threads REQUIRED)

add_library(afford INTERFACE)
add_library(afford::afford ALIAS afford)
target_compile_features(afford INTERFACE cxx_std_20)
target_include_directories(afford INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(afford INTERFACE Eigen3::Eigen nanoflann::nanoflann Threads::Threads)

if(PROJECT_IS_TOP_LEVEL)
  set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
endif()

# ---- install + export: find_package(afford CONFIG) from a prefix -------------
include(CMakePackageConfigHelpers)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS afford EXPORT affordTargets)
install(EXPORT affordTargets NAMESPACE afford:: DESTINATION ${CMAKE_INSTALL_DATADIR}/afford/cmake)
export(EXPORT affordTargets NAMESPACE afford:: FILE "${CMAKE_CURRENT_BINARY_DIR}/affordTargets.cmake")
configure_package_config_file(cmake/affordConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/affordConfig.cmake"
  INSTALL_DESTINATION ${CMAKE_INSTALL_DATADIR}/afford/cmake)
# A header-only library works with any architecture: ARCH_INDEPENDENT.
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/affordConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/affordConfig.cmake"
  "${CMAKE_CURRENT_BINARY_DIR}/affordConfigVersion.cmake"
  DESTINATION ${CMAKE_INSTALL_DATADIR}/afford/cmake)

# ---- MPI driver of the afford CLI (docs/distributed.md) ----------------------
# AUTO: on when MPI (C++) is found; ON: required; OFF: never. Only the afford
# CLI links it; the header-only library stays MPI-free.
set(AFFORD_WITH_MPI AUTO CACHE STRING "MPI driver of the afford CLI: AUTO (when found), ON or OFF")
set_property(CACHE AFFORD_WITH_MPI PROPERTY STRINGS AUTO ON OFF)
set(AFFORD_MPI_ENABLED OFF)
if(AFFORD_BUILD_EXAMPLES AND NOT AFFORD_WITH_MPI STREQUAL "OFF")
  if(AFFORD_WITH_MPI STREQUAL "ON")
    find_package(MPI COMPONENTS CXX)
    if(NOT MPI_CXX_FOUND)
      message(FATAL_ERROR "AFFORD_WITH_MPI=ON but no MPI for C++ was found "
        "(Debian: apt-get install libopenmpi-dev openmpi-bin; or -DAFFORD_WITH_MPI=OFF)")
    endif()
  elseif(AFFORD_WITH_MPI STREQUAL "AUTO")
    find_package(MPI QUIET COMPONENTS CXX)
  else()
    message(FATAL_ERROR "AFFORD_WITH_MPI must be AUTO, ON or OFF, got '${AFFORD_WITH_MPI}'")
  endif()
  if(MPI_CXX_FOUND)
    set(AFFORD_MPI_ENABLED ON)
  endif()
endif()
message(STATUS "afford: MPI driver of the CLI ${AFFORD_MPI_ENABLED}")

if(AFFORD_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(AFFORD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(AFFORD_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
