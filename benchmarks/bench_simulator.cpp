// SPDX-License-Identifier: MIT
// Placeholder, being written (H-sim).
#include <benchmark/benchmark.h>
BENCHMARK_MAIN();
