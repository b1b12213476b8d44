# Example programs. Each links afford::afford; the ODE simulator and the CLI
# add ODE, libccd and assimp, found here only (the core never needs them).
function(afford_add_example name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE afford::afford ${ARG_LIBS})
  afford_target_options(${name})
endfunction()

afford_add_example(quickstart SOURCES quickstart.cpp)

# The `afford` CLI (examples/cli): dispatch in main.cpp, one cmd_<name>.hpp per subcommand.
find_package(ODE REQUIRED)
find_package(CCD REQUIRED)
find_package(assimp REQUIRED CONFIG)
# The target is afford_cli (the name afford is the library); the binary is bin/afford.
afford_add_example(afford_cli SOURCES cli/main.cpp LIBS ODE::ODE CCD::CCD assimp::assimp)
set_target_properties(afford_cli PROPERTIES OUTPUT_NAME afford)
target_include_directories(afford_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/cli)
afford_add_example(grasp_scene SOURCES grasp_scene.cpp LIBS ODE::ODE CCD::CCD)
target_include_directories(grasp_scene PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
afford_add_example(features SOURCES features.cpp LIBS assimp::assimp)
target_include_directories(features PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
afford_add_example(custom_relation SOURCES custom_relation.cpp)
afford_add_example(sim_convergence SOURCES sim_convergence.cpp LIBS ODE::ODE CCD::CCD)
target_include_directories(sim_convergence PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
