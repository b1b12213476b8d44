// SPDX-License-Identifier: MIT
/// @file
/// Area-weighted uniform sampling of points (with face normals) on a mesh.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "afford/core/random.hpp"
#include "afford/geometry/point_cloud.hpp"
#include "afford/geometry/triangle_mesh.hpp"

namespace afford {

/// Draws @p count points uniformly over the mesh surface (probability
/// proportional to area), each with its face's outward normal.
/// Deterministic for a given mesh, count and stream state.
/// @throws afford::invalid_argument for a mesh of zero area.
inline PointCloud sample_surface(const TriangleMesh& mesh, std::size_t count, RandomStream& rng) {
  std::vector<double> cumulative(mesh.faces.size());
  double total = 0.0;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    total += mesh.face_area(f);
    cumulative[f] = total;
  }
  if (!(total > 0.0)) throw invalid_argument("sample_surface: mesh has zero area");
  PointCloud cloud;
  cloud.points.reserve(count);
  cloud.normals.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    const double u = rng.uniform() * total;
    auto it = std::upper_bound(cumulative.begin(), cumulative.end(), u);
    if (it == cumulative.end()) --it;
    const auto f = static_cast<std::size_t>(it - cumulative.begin());
    double r1 = rng.uniform();
    double r2 = rng.uniform();
    if (r1 + r2 > 1.0) {
      r1 = 1.0 - r1;
      r2 = 1.0 - r2;
    }
    const auto& t = mesh.faces[f];
    const Eigen::Vector3d& a = mesh.vertices[t[0]];
    cloud.points.push_back(a + r1 * (mesh.vertices[t[1]] - a) + r2 * (mesh.vertices[t[2]] - a));
    cloud.normals.push_back(mesh.face_normal(f));
  }
  return cloud;
}

}  // namespace afford
