# Google Benchmark programs. Figures with the machine go to docs/benchmarks.md.
find_package(benchmark REQUIRED CONFIG)

function(afford_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE afford::afford benchmark::benchmark ${ARG_LIBS})
  afford_target_options(${name})
endfunction()

afford_add_benchmark(bench_core SOURCES bench_core.cpp)
find_package(ODE REQUIRED)
find_package(CCD REQUIRED)
afford_add_benchmark(bench_simulator SOURCES bench_simulator.cpp LIBS ODE::ODE CCD::CCD)
target_include_directories(bench_simulator PRIVATE ${PROJECT_SOURCE_DIR}/examples)
afford_add_benchmark(bench_world SOURCES bench_world.cpp)
target_include_directories(bench_world PRIVATE ${PROJECT_SOURCE_DIR}/examples)
afford_add_benchmark(bench_perception SOURCES bench_perception.cpp)
afford_add_benchmark(bench_neighbourhood SOURCES bench_neighbourhood.cpp)
