# The test suite: a few translation units per area (tests/ mirrors
# include/afford/), Catch2 v2 from Debian, discovered by CTest.
find_package(Catch2 2 REQUIRED CONFIG)
include(Catch)

add_library(afford_catch_main OBJECT catch_main.cpp)
target_link_libraries(afford_catch_main PUBLIC Catch2::Catch2)

# afford_add_test(<name> SOURCES <files...> [LIBS <targets...>])
function(afford_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES} $<TARGET_OBJECTS:afford_catch_main>)
  target_link_libraries(${name} PRIVATE afford::afford Catch2::Catch2 ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE AFFORD_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  afford_target_options(${name})
  catch_discover_tests(${name} PROPERTIES TIMEOUT 600)
endfunction()

afford_add_test(test_core SOURCES core/test_core.cpp)
afford_add_test(test_geometry SOURCES geometry/test_geometry.cpp)
afford_add_test(test_evaluation SOURCES evaluation/test_evaluation.cpp)
