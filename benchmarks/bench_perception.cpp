// SPDX-License-Identifier: MIT
// Perception benchmarks: feature extraction from a 50k-point cloud at the
// paper's granularities σ = 3, 5, 15, 30 (sub-features + boundaries +
// surflings, and each stage alone), the same cup seen by the Fig. 16
// depth-camera rig (a sensor cloud without normals, as the pipeline sees
// objects: the thin-wall grouping by sensor), and building 10k order-2
// relations.
// Figures and the machine they came from: docs/perception.md.
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <cmath>
#include <numbers>

#include "../examples/scene/depth_camera.hpp"
#include "afford/core/random.hpp"
#include "afford/geometry/sampling.hpp"
#include "afford/geometry/triangle_mesh.hpp"
#include "afford/perception/pair_sampling.hpp"
#include "afford/perception/relations.hpp"
#include "afford/perception/surflings.hpp"

namespace {

// An open cup (outer radius 4 cm, height 10 cm, wall 4 mm): thin walls, a
// rim and a floor, i.e. every case the extraction handles.
afford::TriangleMesh cup() {
  afford::TriangleMesh m;
  const double r = 0.04, ri = 0.036, h = 0.1, b = 0.005;
  const int n = 64;
  auto quad = [&](const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                  const Eigen::Vector3d& p3, const Eigen::Vector3d& out) {
    const auto base = static_cast<std::uint32_t>(m.vertices.size());
    m.vertices.insert(m.vertices.end(), {p0, p1, p2, p3});
    if ((p1 - p0).cross(p2 - p0).dot(out) < 0) {
      m.faces.push_back({base, base + 2, base + 1});
      m.faces.push_back({base, base + 3, base + 2});
    } else {
      m.faces.push_back({base, base + 1, base + 2});
      m.faces.push_back({base, base + 2, base + 3});
    }
  };
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  for (int j = 0; j < n; ++j) {
    const double a0 = 2 * std::numbers::pi * j / n, a1 = 2 * std::numbers::pi * (j + 1) / n;
    const Eigen::Vector3d d0(std::cos(a0), std::sin(a0), 0), d1(std::cos(a1), std::sin(a1), 0);
    const Eigen::Vector3d mid = (d0 + d1).normalized();
    quad(r * d0, r * d1, r * d1 + h * z, r * d0 + h * z, mid);
    quad(r * d0 + h * z, r * d1 + h * z, ri * d1 + h * z, ri * d0 + h * z, z);
    quad(ri * d0 + b * z, ri * d1 + b * z, ri * d1 + h * z, ri * d0 + h * z, -mid);
    quad(b * z, b * z + 1e-9 * d0, ri * d1 + b * z, ri * d0 + b * z, z);
    quad(Eigen::Vector3d::Zero(), 1e-9 * d0, r * d1, r * d0, -z);
  }
  return m;
}

const afford::PointCloud& cloud_50k() {
  static const afford::PointCloud cloud = [] {
    afford::RandomStream rng(1);
    afford::PointCloud c = afford::sample_surface(cup(), 50000, rng);
    for (auto& p : c.points) p += 0.001 * Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal());
    return c;
  }();
  return cloud;
}

// The cup seen by the four cameras of Fig. 16 (no noise, as in the pipeline).
const afford::PointCloud& cloud_sensed() {
  static const afford::PointCloud cloud = [] {
    afford::TriangleMesh m = cup();
    for (auto& v : m.vertices) v.z() -= 0.05;  // centred: the rig looks at the origin
    afford::RandomStream rng(1);
    return afford::scene::make_fig16_rig().sense(m, rng);
  }();
  return cloud;
}

afford::PerceptionParams params(std::size_t sigma, unsigned threads) {
  afford::PerceptionParams p;
  p.surflings.granularity = sigma;
  p.subfeatures.threads = p.boundary.threads = p.surflings.threads = threads;
  return p;
}

// Whole pipeline: cloud → sub-features → boundaries → surflings. Args: σ, threads.
void BM_ExtractFeatures(benchmark::State& state) {
  const auto p =
      params(static_cast<std::size_t>(state.range(0)), static_cast<unsigned>(state.range(1)));
  std::size_t surflings = 0;
  for (auto _ : state) {
    const afford::Features f = afford::extract_features(cloud_50k(), p);
    surflings = f.surflings.size();
    benchmark::DoNotOptimize(f.surflings.data());
  }
  state.counters["surflings"] = static_cast<double>(surflings);
  state.counters["points"] = static_cast<double>(cloud_50k().size());
}
BENCHMARK(BM_ExtractFeatures)
    ->ArgsProduct({{3, 5, 15, 30}, {1}})
    ->Args({5, 0})
    ->Unit(benchmark::kMillisecond);

// Stages alone (single thread).
void BM_SubFeatures(benchmark::State& state) {
  afford::SubFeatureParams p;
  p.threads = 1;
  for (auto _ : state)
    benchmark::DoNotOptimize(afford::extract_subfeatures(cloud_50k(), p).features.data());
}
BENCHMARK(BM_SubFeatures)->Unit(benchmark::kMillisecond);

void BM_Boundaries(benchmark::State& state) {
  afford::SubFeatureParams sp;
  sp.threads = 1;
  afford::SubFeatureSet set = afford::extract_subfeatures(cloud_50k(), sp);
  afford::BoundaryParams bp;
  bp.threads = 1;
  for (auto _ : state) {
    afford::detect_boundaries(set, bp);
    benchmark::DoNotOptimize(set.features.data());
  }
  state.counters["subfeatures"] = static_cast<double>(set.size());
}
BENCHMARK(BM_Boundaries)->Unit(benchmark::kMillisecond);

// The sensor cloud: sub-features (per-sensor side normals, splits), then boundaries.
void BM_SubFeaturesSensed(benchmark::State& state) {
  afford::SubFeatureParams p;
  p.threads = 1;
  std::size_t n = 0;
  for (auto _ : state) {
    const afford::SubFeatureSet set = afford::extract_subfeatures(cloud_sensed(), p);
    n = set.size();
    benchmark::DoNotOptimize(set.features.data());
  }
  state.counters["points"] = static_cast<double>(cloud_sensed().size());
  state.counters["subfeatures"] = static_cast<double>(n);
}
BENCHMARK(BM_SubFeaturesSensed)->Unit(benchmark::kMillisecond);

void BM_BoundariesSensed(benchmark::State& state) {
  afford::SubFeatureParams sp;
  sp.threads = 1;
  afford::SubFeatureSet set = afford::extract_subfeatures(cloud_sensed(), sp);
  afford::BoundaryParams bp;
  bp.threads = 1;
  for (auto _ : state) {
    afford::detect_boundaries(set, bp);
    benchmark::DoNotOptimize(set.features.data());
  }
  state.counters["subfeatures"] = static_cast<double>(set.size());
}
BENCHMARK(BM_BoundariesSensed)->Unit(benchmark::kMillisecond);

void BM_Surflings(benchmark::State& state) {
  afford::SubFeatureParams sp;
  sp.threads = 1;
  afford::SubFeatureSet set = afford::extract_subfeatures(cloud_50k(), sp);
  afford::detect_boundaries(set);
  afford::SurflingParams p;
  p.granularity = static_cast<std::size_t>(state.range(0));
  p.threads = 1;
  for (auto _ : state) benchmark::DoNotOptimize(afford::extract_surflings(set, p).data());
}
BENCHMARK(BM_Surflings)->Arg(3)->Arg(5)->Arg(15)->Arg(30)->Unit(benchmark::kMillisecond);

// 10k order-2 relations from the σ = 5 surflings of the cloud (d_max 0.15 m).
template <class R>
void BM_Relations(benchmark::State& state) {
  static const std::vector<afford::Surfling> surflings =
      afford::extract_features(cloud_50k(), params(5, 0)).surflings;
  afford::RelationParams rp;
  rp.max_pairs = 10000;
  std::size_t made = 0;
  for (auto _ : state) {
    afford::RandomStream rng(7);
    const auto rel = afford::make_relations<R>(surflings, rp, rng);
    made = rel.size();
    benchmark::DoNotOptimize(rel.data());
  }
  state.counters["relations"] = static_cast<double>(made);
  state.counters["surflings"] = static_cast<double>(surflings.size());
}
BENCHMARK_TEMPLATE(BM_Relations, afford::U2)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_Relations, afford::U2BoundaryKnown)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_Relations, afford::U2Boundary)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_Relations, afford::U1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
