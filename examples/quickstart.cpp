// SPDX-License-Identifier: MIT
// quickstart: the smallest tour of the library. Builds a mesh, samples its
// surface and writes it as PLY.
#include <cstdio>

#include "afford/afford.hpp"

int main() {
  afford::TriangleMesh cube;
  for (int i = 0; i < 8; ++i) {
    cube.vertices.emplace_back((i & 1) ? 0.03 : -0.03, (i & 2) ? 0.03 : -0.03,
                               (i & 4) ? 0.03 : -0.03);
  }
  cube.faces = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  const afford::MeshReport report = afford::validate(cube, "cube");
  afford::RandomStream rng(42);
  const afford::PointCloud cloud = afford::sample_surface(cube, 2000, rng);
  std::printf("cube: area=%.5f m^2 volume=%.6f m^3 closed=%s, %zu surface samples\n", cube.area(),
              cube.volume(), report.closed() ? "yes" : "no", cloud.size());
  return 0;
}
