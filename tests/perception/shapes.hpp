// SPDX-License-Identifier: MIT
/// @file
/// Procedural test shapes with known answers for the perception tests:
/// a square plane, a box, a UV sphere and an open cup with wall thickness.
/// Triangles are wound so that face normals point out of the material.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <numbers>

#include "afford/geometry/triangle_mesh.hpp"

namespace afford::test_shapes {

/// Adds the quad a-b-c-d (in order around it) wound so its normal agrees with @p outward.
inline void add_quad(TriangleMesh& m, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                     const Eigen::Vector3d& c, const Eigen::Vector3d& d,
                     const Eigen::Vector3d& outward) {
  const auto base = static_cast<std::uint32_t>(m.vertices.size());
  m.vertices.insert(m.vertices.end(), {a, b, c, d});
  const bool flip = (b - a).cross(c - a).dot(outward) < 0.0;
  if (flip) {
    m.faces.push_back({base, base + 2, base + 1});
    m.faces.push_back({base, base + 3, base + 2});
  } else {
    m.faces.push_back({base, base + 1, base + 2});
    m.faces.push_back({base, base + 2, base + 3});
  }
}

/// Square plane of edge @p size in z = 0, centred at the origin, normal +z.
inline TriangleMesh plane(double size) {
  TriangleMesh m;
  const double h = 0.5 * size;
  add_quad(m, {-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}, Eigen::Vector3d::UnitZ());
  return m;
}

/// Axis-aligned box with half extents @p h centred at the origin.
inline TriangleMesh box(const Eigen::Vector3d& h) {
  TriangleMesh m;
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign = -1; sign <= 1; sign += 2) {
      const int u = (axis + 1) % 3;
      const int v = (axis + 2) % 3;
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      n[axis] = sign;
      auto corner = [&](double su, double sv) {
        Eigen::Vector3d p = Eigen::Vector3d::Zero();
        p[axis] = sign * h[axis];
        p[u] = su * h[u];
        p[v] = sv * h[v];
        return p;
      };
      add_quad(m, corner(-1, -1), corner(1, -1), corner(1, 1), corner(-1, 1), n);
    }
  }
  return m;
}

/// UV sphere of radius @p r centred at the origin.
inline TriangleMesh sphere(double r, int stacks = 24, int slices = 48) {
  TriangleMesh m;
  auto at = [&](int i, int j) {
    const double th = std::numbers::pi * i / stacks;
    const double ph = 2.0 * std::numbers::pi * j / slices;
    return Eigen::Vector3d(r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph),
                           r * std::cos(th));
  };
  for (int i = 0; i < stacks; ++i) {
    for (int j = 0; j < slices; ++j) {
      const Eigen::Vector3d a = at(i, j), b = at(i + 1, j), c = at(i + 1, j + 1), d = at(i, j + 1);
      const Eigen::Vector3d centre = 0.25 * (a + b + c + d);
      add_quad(m, a, b, c, d, centre);
    }
  }
  return m;
}

/// Open cup: a cylinder of outer radius @p r and height @p height standing on
/// z = 0, with wall thickness @p wall and bottom thickness @p bottom (outer
/// wall, rim annulus at z = height, inner wall, inner floor, outer base).
inline TriangleMesh cup(double r, double height, double wall, double bottom, int segments = 64) {
  TriangleMesh m;
  const double ri = r - wall;
  for (int j = 0; j < segments; ++j) {
    const double a0 = 2.0 * std::numbers::pi * j / segments;
    const double a1 = 2.0 * std::numbers::pi * (j + 1) / segments;
    const Eigen::Vector3d d0(std::cos(a0), std::sin(a0), 0), d1(std::cos(a1), std::sin(a1), 0);
    const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d mid = (d0 + d1).normalized();
    // Outer wall, rim, inner wall, inner floor, outer base.
    add_quad(m, r * d0, r * d1, r * d1 + height * z, r * d0 + height * z, mid);
    add_quad(m, r * d0 + height * z, r * d1 + height * z, ri * d1 + height * z,
             ri * d0 + height * z, z);
    add_quad(m, ri * d0 + bottom * z, ri * d1 + bottom * z, ri * d1 + height * z,
             ri * d0 + height * z, -mid);
    add_quad(m, bottom * z, bottom * z + 1e-9 * d0, ri * d1 + bottom * z, ri * d0 + bottom * z, z);
    add_quad(m, Eigen::Vector3d::Zero(), 1e-9 * d0, r * d1, r * d0, -z);
  }
  return m;
}

}  // namespace afford::test_shapes
