// SPDX-License-Identifier: MIT
// Loading large binary STL meshes (issue 15, item 5): the loader's own
// streaming reader against assimp (isolated child, the default before).
// The mesh is a closed UV sphere of 2·rings·segments triangles, written once
// per size to the temporary folder. Figures: docs/objects.md.
//   bench_mesh_loader --benchmark_filter='native/4000000'
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "scene/mesh_loader.hpp"

namespace {

namespace fs = std::filesystem;

/// A sphere of about @p triangles triangles as binary STL (streamed; memory O(segments)).
fs::path sphere_stl(std::int64_t triangles) {
  const fs::path p =
      fs::temp_directory_path() / ("afford_bench_sphere_" + std::to_string(triangles) + ".stl");
  if (fs::exists(p)) return p;
  const auto rings = static_cast<int>(std::sqrt(static_cast<double>(triangles) / 4.0));
  const int segments = 2 * rings;
  auto vertex = [&](int r, int s) {
    const double th = std::numbers::pi * r / rings;
    const double ph = 2.0 * std::numbers::pi * (s % segments) / segments;
    return std::array<float, 3>{static_cast<float>(0.05 * std::sin(th) * std::cos(ph)),
                                static_cast<float>(0.05 * std::sin(th) * std::sin(ph)),
                                static_cast<float>(0.05 * std::cos(th))};
  };
  std::vector<std::array<std::array<float, 3>, 3>> tris;
  for (int r = 0; r < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      if (r > 0) tris.push_back({vertex(r, s), vertex(r, s + 1), vertex(r + 1, s)});
      if (r + 1 < rings) tris.push_back({vertex(r, s + 1), vertex(r + 1, s + 1), vertex(r + 1, s)});
    }
  }
  std::ofstream out(p, std::ios::binary);
  const std::string header(80, 'b');
  out.write(header.data(), 80);
  const auto n = static_cast<std::uint32_t>(tris.size());
  out.write(reinterpret_cast<const char*>(&n), 4);
  const float normal[3] = {0, 0, 0};
  const std::uint16_t attr = 0;
  for (const auto& t : tris) {
    out.write(reinterpret_cast<const char*>(normal), 12);
    for (const auto& v : t) out.write(reinterpret_cast<const char*>(v.data()), 12);
    out.write(reinterpret_cast<const char*>(&attr), 2);
  }
  return p;
}

void load(benchmark::State& state, bool native) {
  const fs::path p = sphere_stl(state.range(0));
  afford::scene::MeshLoadOptions opt;
  opt.native_stl = native;
  std::size_t faces = 0;
  for (auto _ : state) {
    try {
      const afford::TriangleMesh m = afford::scene::load_mesh(p, opt);
      faces = m.faces.size();
    } catch (const afford::io_error& e) {
      state.SkipWithError(e.what());  // assimp's child out of memory or out of time
      break;
    }
    benchmark::DoNotOptimize(faces);
  }
  state.counters["triangles"] = static_cast<double>(faces);
  state.counters["MB"] = static_cast<double>(fs::file_size(p)) / 1e6;
}

void BM_LoadStlNative(benchmark::State& state) { load(state, true); }
void BM_LoadStlAssimp(benchmark::State& state) { load(state, false); }

}  // namespace

BENCHMARK(BM_LoadStlNative)
    ->Name("stl/native")
    ->Arg(100000)
    ->Arg(1000000)
    ->Arg(4000000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK(BM_LoadStlAssimp)
    ->Name("stl/assimp")
    ->Arg(100000)
    ->Arg(1000000)
    ->Arg(4000000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

BENCHMARK_MAIN();
