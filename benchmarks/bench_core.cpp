// SPDX-License-Identifier: MIT
// Microbenchmarks of the core primitives that sit on the hot paths of the
// neighbourhood analysis: the rotation distance and angle wrapping.
#include <benchmark/benchmark.h>

#include <vector>

#include "afford/core/angles.hpp"
#include "afford/core/random.hpp"
#include "afford/core/rotation.hpp"

namespace {

void bm_rotation_distance(benchmark::State& state) {
  afford::RandomStream rng(1);
  std::vector<Eigen::Quaterniond> q(1024);
  for (auto& x : q)
    x = Eigen::Quaterniond(rng.normal(), rng.normal(), rng.normal(), rng.normal()).normalized();
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(afford::rotation_distance(q[i & 1023U], q[(i + 7) & 1023U]));
    ++i;
  }
}
BENCHMARK(bm_rotation_distance);

void bm_wrap_angle(benchmark::State& state) {
  afford::RandomStream rng(2);
  std::vector<double> a(1024);
  for (auto& x : a) x = rng.uniform(-20.0, 20.0);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(afford::wrap_angle(a[i & 1023U]));
    ++i;
  }
}
BENCHMARK(bm_wrap_angle);

}  // namespace

BENCHMARK_MAIN();
