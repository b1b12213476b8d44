// SPDX-License-Identifier: MIT
/// @file
/// Writers for PLY (ASCII or binary little-endian) and OBJ, atomic (temporary
/// file + rename). A PlyScene holds coloured vertices, triangles and line
/// segments, so point clouds, meshes and oriented-frame glyphs share one file.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include "afford/core/atomic_file.hpp"
#include "afford/geometry/point_cloud.hpp"
#include "afford/geometry/triangle_mesh.hpp"

namespace afford {

/// 8-bit RGB colour.
struct Rgb {
  std::uint8_t r = 200, g = 200, b = 200;
};

/// Colour on a red (0) → yellow → green (1) ramp, as in the paper's Figs. 25–26.
inline Rgb red_to_green(double p) {
  p = p < 0.0 ? 0.0 : (p > 1.0 ? 1.0 : p);
  const double r = p < 0.5 ? 1.0 : 2.0 * (1.0 - p);
  const double g = p < 0.5 ? 2.0 * p : 1.0;
  return {static_cast<std::uint8_t>(255.0 * r), static_cast<std::uint8_t>(255.0 * g), 0};
}

/// Vertices (with colour and optional normal), triangles and edges for one PLY.
/// Invariant: normals is empty or as long as vertices; indices are in range.
struct PlyScene {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Rgb> colours;              ///< one per vertex
  std::vector<Eigen::Vector3f> normals;  ///< empty, or one per vertex
  std::vector<std::array<std::uint32_t, 3>> faces;
  std::vector<std::array<std::uint32_t, 2>> edges;

  /// Adds a vertex and returns its index.
  std::uint32_t add_vertex(const Eigen::Vector3d& p, Rgb c) {
    vertices.push_back(p.cast<float>());
    colours.push_back(c);
    return static_cast<std::uint32_t>(vertices.size() - 1);
  }
  /// Adds a mesh in one colour.
  void add_mesh(const TriangleMesh& mesh, Rgb c) {
    const auto base = static_cast<std::uint32_t>(vertices.size());
    for (const auto& v : mesh.vertices) add_vertex(v, c);
    for (const auto& f : mesh.faces) faces.push_back({base + f[0], base + f[1], base + f[2]});
  }
  /// Adds a point cloud in one colour (normals are not written; see add_segment).
  void add_points(const PointCloud& cloud, Rgb c) {
    for (const auto& p : cloud.points) add_vertex(p, c);
  }
  /// Adds a line segment from a to b.
  void add_segment(const Eigen::Vector3d& a, const Eigen::Vector3d& b, Rgb c) {
    const std::uint32_t i = add_vertex(a, c);
    const std::uint32_t j = add_vertex(b, c);
    edges.push_back({i, j});
  }
  /// Adds an oriented frame as three segments of length @p length
  /// (x red, y green, z blue).
  void add_frame(const Eigen::Isometry3d& T, double length) {
    const Eigen::Vector3d o = T.translation();
    add_segment(o, o + length * T.linear().col(0), {255, 0, 0});
    add_segment(o, o + length * T.linear().col(1), {0, 255, 0});
    add_segment(o, o + length * T.linear().col(2), {0, 0, 255});
  }
  /// Adds an oriented box (half extents in the frame T) as 12 triangles.
  void add_box(const Eigen::Isometry3d& T, const Eigen::Vector3d& half_extents, Rgb c) {
    const auto base = static_cast<std::uint32_t>(vertices.size());
    for (int i = 0; i < 8; ++i) {
      const Eigen::Vector3d s((i & 1) ? 1.0 : -1.0, (i & 2) ? 1.0 : -1.0, (i & 4) ? 1.0 : -1.0);
      add_vertex(T * Eigen::Vector3d(s.cwiseProduct(half_extents)), c);
    }
    static constexpr std::array<std::array<std::uint32_t, 3>, 12> quads{{{0, 2, 1},
                                                                         {1, 2, 3},
                                                                         {4, 5, 6},
                                                                         {5, 7, 6},
                                                                         {0, 1, 4},
                                                                         {1, 5, 4},
                                                                         {2, 6, 3},
                                                                         {3, 6, 7},
                                                                         {0, 4, 2},
                                                                         {2, 4, 6},
                                                                         {1, 3, 5},
                                                                         {3, 7, 5}}};
    for (const auto& q : quads) faces.push_back({base + q[0], base + q[1], base + q[2]});
  }
};

/// PLY encoding.
enum class PlyFormat : std::uint8_t { ascii, binary };

namespace detail {
template <class T>
void put_le(std::ostream& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));  // x86 and ARM are little-endian
  out.write(bytes, sizeof(T));
}
}  // namespace detail

/// Writes @p scene to @p out in PLY (vertex x,y,z[,nx,ny,nz],red,green,blue;
/// face vertex_indices; edge vertex1,vertex2).
inline void write_ply(std::ostream& out, const PlyScene& scene, PlyFormat format) {
  const bool with_normals = !scene.normals.empty();
  out << "ply\nformat " << (format == PlyFormat::ascii ? "ascii" : "binary_little_endian")
      << " 1.0\ncomment written by afford\n";
  out << "element vertex " << scene.vertices.size() << "\n";
  out << "property float x\nproperty float y\nproperty float z\n";
  if (with_normals) out << "property float nx\nproperty float ny\nproperty float nz\n";
  out << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  out << "element face " << scene.faces.size() << "\nproperty list uchar int vertex_indices\n";
  out << "element edge " << scene.edges.size()
      << "\nproperty int vertex1\nproperty int vertex2\nend_header\n";
  for (std::size_t i = 0; i < scene.vertices.size(); ++i) {
    const auto& v = scene.vertices[i];
    const Rgb c = i < scene.colours.size() ? scene.colours[i] : Rgb{};
    if (format == PlyFormat::ascii) {
      out << v.x() << ' ' << v.y() << ' ' << v.z();
      if (with_normals) {
        out << ' ' << scene.normals[i].x() << ' ' << scene.normals[i].y() << ' '
            << scene.normals[i].z();
      }
      out << ' ' << int{c.r} << ' ' << int{c.g} << ' ' << int{c.b} << '\n';
    } else {
      for (int k = 0; k < 3; ++k) detail::put_le(out, v[k]);
      if (with_normals) {
        for (int k = 0; k < 3; ++k) detail::put_le(out, scene.normals[i][k]);
      }
      detail::put_le(out, c.r);
      detail::put_le(out, c.g);
      detail::put_le(out, c.b);
    }
  }
  for (const auto& f : scene.faces) {
    if (format == PlyFormat::ascii) {
      out << "3 " << f[0] << ' ' << f[1] << ' ' << f[2] << '\n';
    } else {
      detail::put_le(out, std::uint8_t{3});
      for (const auto i : f) detail::put_le(out, static_cast<std::int32_t>(i));
    }
  }
  for (const auto& e : scene.edges) {
    if (format == PlyFormat::ascii) {
      out << e[0] << ' ' << e[1] << '\n';
    } else {
      for (const auto i : e) detail::put_le(out, static_cast<std::int32_t>(i));
    }
  }
}

/// Writes @p scene to @p path atomically. @throws afford::io_error.
inline void write_ply(const std::filesystem::path& path, const PlyScene& scene,
                      PlyFormat format = PlyFormat::binary) {
  write_file_atomically(path, [&](std::ostream& out) { write_ply(out, scene, format); });
}

/// Writes a point cloud (with normals when it has them) as PLY, atomically.
inline void write_ply(const std::filesystem::path& path, const PointCloud& cloud,
                      PlyFormat format = PlyFormat::binary, Rgb colour = {}) {
  PlyScene scene;
  scene.add_points(cloud, colour);
  if (cloud.has_normals()) {
    for (const auto& n : cloud.normals) scene.normals.push_back(n.cast<float>());
  }
  write_ply(path, scene, format);
}

/// Writes a mesh as Wavefront OBJ (v / f lines, 1-based), atomically.
inline void write_obj(const std::filesystem::path& path, const TriangleMesh& mesh) {
  write_file_atomically(path, [&](std::ostream& out) {
    out.precision(9);
    out << "# written by afford\n";
    for (const auto& v : mesh.vertices)
      out << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
    for (const auto& f : mesh.faces) {
      out << "f " << f[0] + 1 << ' ' << f[1] + 1 << ' ' << f[2] + 1 << '\n';
    }
  });
}

}  // namespace afford
