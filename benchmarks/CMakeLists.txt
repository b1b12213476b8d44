# Google Benchmark programs. Figures with the machine go to docs/benchmarks.md.
find_package(benchmark REQUIRED CONFIG)

function(afford_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE afford::afford benchmark::benchmark ${ARG_LIBS})
  afford_target_options(${name})
endfunction()

afford_add_benchmark(bench_core SOURCES bench_core.cpp)
