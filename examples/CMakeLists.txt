# Example programs. Each links afford::afford; the ODE simulator and the CLI
# add ODE, libccd and assimp, found here only (the core never needs them).
function(afford_add_example name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE afford::afford ${ARG_LIBS})
  afford_target_options(${name})
endfunction()

afford_add_example(quickstart SOURCES quickstart.cpp)
