// SPDX-License-Identifier: MIT
/// @file
/// TriangleMesh: an indexed triangle mesh with area, volume, bounding box and
/// validation that reports degenerate or non-finite input.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "afford/core/error.hpp"

namespace afford {

/// An indexed triangle mesh in metres. Faces are counter-clockwise seen from
/// outside (outward normals) for a closed mesh.
/// Invariant after validate(): every index is in range and every vertex finite.
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<std::uint32_t, 3>> faces;

  /// Total surface area (m²).
  [[nodiscard]] double area() const {
    double a = 0.0;
    for (std::size_t f = 0; f < faces.size(); ++f) a += face_area(f);
    return a;
  }
  /// Area of face @p f.
  [[nodiscard]] double face_area(std::size_t f) const {
    const auto& t = faces[f];
    return 0.5 * (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]).norm();
  }
  /// Unit normal of face @p f (zero for a degenerate face).
  [[nodiscard]] Eigen::Vector3d face_normal(std::size_t f) const {
    const auto& t = faces[f];
    const Eigen::Vector3d n =
        (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]);
    const double len = n.norm();
    return len > 0.0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
  }
  /// Signed enclosed volume (m³) by the divergence theorem; positive for a
  /// closed, outward-oriented mesh, meaningless for an open one.
  [[nodiscard]] double volume() const {
    double v = 0.0;
    for (const auto& t : faces) {
      v += vertices[t[0]].dot(vertices[t[1]].cross(vertices[t[2]]));
    }
    return v / 6.0;
  }
  /// Centre of mass of the enclosed solid (uniform density); closed meshes only.
  [[nodiscard]] Eigen::Vector3d volume_centroid() const {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    double v = 0.0;
    for (const auto& t : faces) {
      const double dv = vertices[t[0]].dot(vertices[t[1]].cross(vertices[t[2]])) / 6.0;
      c += dv * (vertices[t[0]] + vertices[t[1]] + vertices[t[2]]) / 4.0;
      v += dv;
    }
    return v != 0.0 ? Eigen::Vector3d(c / v) : Eigen::Vector3d::Zero();
  }
  /// Axis-aligned bounding box of the vertices (empty box for no vertices).
  [[nodiscard]] Eigen::AlignedBox3d bounding_box() const {
    Eigen::AlignedBox3d box;
    for (const auto& v : vertices) box.extend(v);
    return box;
  }
  /// Applies T to every vertex (in place).
  void transform(const Eigen::Isometry3d& T) {
    for (auto& v : vertices) v = T * v;
  }
  /// Appends another mesh (indices shifted).
  void append(const TriangleMesh& other) {
    const auto base = static_cast<std::uint32_t>(vertices.size());
    vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
    for (const auto& f : other.faces) faces.push_back({f[0] + base, f[1] + base, f[2] + base});
  }
};

/// What validate() found, beyond the fatal problems it throws for.
struct MeshReport {
  std::size_t degenerate_faces = 0;  ///< zero-area faces (repeated index or collinear)
  std::size_t unused_vertices = 0;
  std::size_t boundary_edges = 0;     ///< edges used by one face only (0 for a closed mesh)
  std::size_t nonmanifold_edges = 0;  ///< edges used by more than two faces
  [[nodiscard]] bool closed() const { return boundary_edges == 0 && nonmanifold_edges == 0; }
};

/// Checks a mesh and reports its defects.
/// @param name how to call the mesh in messages (its file name, say)
/// @throws afford::invalid_argument when the mesh is empty, has a
///         non-finite vertex or an index out of range (naming which).
inline MeshReport validate(const TriangleMesh& mesh, const std::string& name = "mesh") {
  if (mesh.vertices.empty() || mesh.faces.empty()) {
    throw invalid_argument(name + ": mesh is empty (" + std::to_string(mesh.vertices.size()) +
                           " vertices, " + std::to_string(mesh.faces.size()) + " faces)");
  }
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    if (!mesh.vertices[i].allFinite()) {
      throw invalid_argument(name + ": vertex " + std::to_string(i) +
                             " is not finite (NaN or infinity)");
    }
  }
  MeshReport report;
  std::vector<char> used(mesh.vertices.size(), 0);
  std::vector<std::uint64_t> edges;
  edges.reserve(mesh.faces.size() * 3);
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      if (mesh.faces[f][static_cast<std::size_t>(k)] >= mesh.vertices.size()) {
        throw invalid_argument(name + ": face " + std::to_string(f) + " has vertex index " +
                               std::to_string(mesh.faces[f][static_cast<std::size_t>(k)]) +
                               " out of range (" + std::to_string(mesh.vertices.size()) +
                               " vertices)");
      }
    }
    const auto& t = mesh.faces[f];
    for (const auto i : t) used[i] = 1;
    if (!(mesh.face_area(f) > 0.0)) ++report.degenerate_faces;
    for (int k = 0; k < 3; ++k) {
      std::uint64_t a = t[static_cast<std::size_t>(k)];
      std::uint64_t b = t[static_cast<std::size_t>((k + 1) % 3)];
      if (a > b) std::swap(a, b);
      edges.push_back((a << 32U) | b);
    }
  }
  for (const char u : used) report.unused_vertices += u ? 0U : 1U;
  std::sort(edges.begin(), edges.end());
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j] == edges[i]) ++j;
    if (j - i == 1) ++report.boundary_edges;
    if (j - i > 2) ++report.nonmanifold_edges;
    i = j;
  }
  return report;
}

}  // namespace afford
