// SPDX-License-Identifier: MIT
/// @file
/// Internal: the PLY parsers behind read_point_cloud_ply() and read_mesh_ply()
/// (geometry/ply_reader.hpp). Both use the header parser, the record walkers
/// and the typed readers of detail/ply_format.hpp and differ only in the
/// visitor that receives the values.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "afford/core/error.hpp"
#include "afford/core/input_file.hpp"
#include "afford/geometry/detail/ply_format.hpp"
#include "afford/geometry/point_cloud.hpp"
#include "afford/geometry/triangle_mesh.hpp"

namespace afford::detail::ply {

/// Collects the cloud's vertex values: x, y, z, normals and sensor ids.
struct CloudVisitor {
  static constexpr std::array<std::string_view, 7> wanted{"x",  "y",  "z",     "nx",
                                                          "ny", "nz", "sensor"};
  const std::string& file;
  std::size_t vertex_element;
  std::array<std::size_t, 7> slot;
  bool with_normals;
  bool with_sensor;
  PointCloud& cloud;
  std::array<double, 7> values{};
  static constexpr bool round_to_declared = false;  // as read_point_cloud_ply always did

  [[nodiscard]] bool wants(std::size_t e) const { return e == vertex_element; }
  void scalar(std::size_t /*e*/, std::size_t p, double v) {
    for (std::size_t w = 0; w < wanted.size(); ++w) {
      if (slot[w] == p) values[w] = v;
    }
  }
  void list(std::size_t, std::uint64_t, std::size_t, const std::vector<double>&, std::size_t) {}
  /// Stores one vertex after checking it: coordinates and normals must be
  /// finite, a sensor id integral and with an origin.
  void record(std::size_t /*e*/, std::uint64_t v, std::size_t line) {
    for (std::size_t w = 0; w < (with_normals ? 6U : 3U); ++w) {
      if (!std::isfinite(values[w])) {
        throw io_error(record_at(file, line, "vertex", v) + ": field '" + std::string(wanted[w]) +
                       "' is not finite");
      }
    }
    cloud.points.emplace_back(values[0], values[1], values[2]);
    if (with_normals) cloud.normals.emplace_back(values[3], values[4], values[5]);
    if (with_sensor) {
      const auto& origins = cloud.sensor_origins;
      const double id = values[6];
      if (!(id >= 0.0 && id <= 65535.0 && id == std::floor(id)) ||
          (!origins.empty() && id >= static_cast<double>(origins.size()))) {
        throw io_error(record_at(file, line, "vertex", v) + ": field 'sensor': " +
                       std::to_string(id) + " is not a sensor id with an origin (0.." +
                       std::to_string(origins.empty() ? 65535 : origins.size() - 1) + ")");
      }
      cloud.sensor_ids.push_back(static_cast<std::uint16_t>(id));
    }
  }
};

/// The parser of a PLY file's whole content @p all (named @p file in messages).
inline PointCloud parse_cloud(std::string_view all, const std::string& file) {
  const Header h = parse_header(all, file, HeaderRules{});
  // Locate the vertex element and its x,y,z / nx,ny,nz / sensor properties;
  // the walkers copy those values and skip every other property.
  const std::size_t vertex_element = h.find("vertex");
  if (vertex_element == h.elements.size()) throw io_error(file + ": no 'vertex' element");
  const Element& ve = h.elements[vertex_element];
  const auto slot = find_slots(ve, file, CloudVisitor::wanted, "sensor_id");
  const auto normal_slots = static_cast<std::size_t>(
      std::count_if(slot.begin() + 3, slot.begin() + 6, [](std::size_t s) { return s != none; }));
  if (normal_slots != 0 && normal_slots != 3) {
    throw io_error(where(file, ve.header_line, "nx") +
                   ": vertex has some but not all of nx, ny, nz");
  }
  for (std::size_t k = 0; k < h.sensor_origins.size(); ++k) {
    if (!h.sensor_origins[k].allFinite()) {
      throw io_error(file + ": header has sensor_origin comments for some ids but not for id " +
                     std::to_string(k));
    }
  }
  const std::size_t body_bytes = all.size() - h.body;
  const long double needed = min_body_bytes(h);
  if (needed > static_cast<long double>(body_bytes)) {
    throw io_error(where(file, ve.header_line, "vertex") + ": header declares " +
                   std::to_string(ve.count) + " vertices (and other elements) needing at least " +
                   byte_count_text(needed) + " bytes, but the file has only " +
                   std::to_string(body_bytes) +
                   " bytes after the header (truncated or wrong count)");
  }
  PointCloud cloud;
  CloudVisitor visit{file, vertex_element, slot, normal_slots == 3, slot[6] != none, cloud, {}};
  cloud.points.reserve(static_cast<std::size_t>(ve.count));
  if (visit.with_normals) cloud.normals.reserve(static_cast<std::size_t>(ve.count));
  if (visit.with_sensor) cloud.sensor_ids.reserve(static_cast<std::size_t>(ve.count));
  cloud.sensor_origins = h.sensor_origins;
  walk(all, h, file, visit);
  return cloud;
}

/// Collects the mesh: vertex x, y, z and each face's index list, fanned
/// into triangles (i0, ik, ik+1).
struct MeshVisitor {
  const std::string& file;
  std::size_t vertex_element;
  std::size_t face_element;
  std::array<std::size_t, 3> slot;
  std::size_t index_property;
  std::uint64_t vertex_count;
  TriangleMesh& mesh;
  std::array<double, 3> xyz{};
  std::vector<std::uint32_t> polygon;
  static constexpr bool round_to_declared = true;  // ASCII and binary files agree

  [[nodiscard]] bool wants(std::size_t e) const { return e == vertex_element || e == face_element; }
  void scalar(std::size_t e, std::size_t p, double v) {
    if (e != vertex_element) return;
    for (std::size_t w = 0; w < 3; ++w) {
      if (slot[w] == p) xyz[w] = v;
    }
  }
  void list(std::size_t e, std::uint64_t f, std::size_t p, const std::vector<double>& values,
            std::size_t line) {
    if (e != face_element || p != index_property) return;
    polygon.clear();
    for (const double i : values) {
      if (!(i >= 0.0 && i < static_cast<double>(vertex_count) && i == std::floor(i))) {
        throw io_error(record_at(file, line, "face", f) + ": vertex index " + format_number(i) +
                       " out of range (" + std::to_string(vertex_count) + " vertices)");
      }
      polygon.push_back(static_cast<std::uint32_t>(i));
    }
    // Fewer than three indices: a point or a line, not a surface; skipped.
    for (std::size_t k = 1; k + 1 < polygon.size(); ++k) {
      mesh.faces.push_back({polygon[0], polygon[k], polygon[k + 1]});
    }
  }
  void record(std::size_t e, std::uint64_t v, std::size_t line) {
    if (e != vertex_element) return;
    static constexpr std::array<std::string_view, 3> names{"x", "y", "z"};
    for (std::size_t w = 0; w < 3; ++w) {
      if (!std::isfinite(xyz[w])) {
        throw io_error(record_at(file, line, "vertex", v) + ": field '" + std::string(names[w]) +
                       "' is not finite");
      }
    }
    mesh.vertices.emplace_back(xyz[0], xyz[1], xyz[2]);
  }
};

/// The face element's index list: `vertex_indices` or `vertex_index`.
inline std::size_t find_index_list(const Element& fe, const std::string& file) {
  std::size_t found = none;
  for (std::size_t p = 0; p < fe.properties.size(); ++p) {
    const auto& prop = fe.properties[p];
    if (prop.name != "vertex_indices" && prop.name != "vertex_index") continue;
    if (!prop.is_list) {
      throw io_error(where(file, fe.header_line, prop.name) + ": is a scalar, expected a list");
    }
    if (found != none) {
      throw io_error(where(file, fe.header_line, prop.name) +
                     ": face has both vertex_indices and vertex_index");
    }
    found = p;
  }
  if (found == none) {
    throw io_error(where(file, fe.header_line, "vertex_indices") +
                   ": face element has no list property 'vertex_indices' (or 'vertex_index')");
  }
  return found;
}

/// The mesh parser of a PLY file's whole content @p all (named @p file in
/// messages); see afford::read_mesh_ply() for the contract.
inline TriangleMesh parse_mesh(std::string_view all, const std::string& file) {
  HeaderRules rules;
  rules.big_endian = true;
  rules.sensor_origins = false;
  rules.skip_unknown = true;  // e.g. Blender's "Created by ..." line, not a comment
  rules.formats = "ascii, binary_little_endian or binary_big_endian";
  const Header h = parse_header(all, file, rules);
  const std::size_t vertex_element = h.find("vertex");
  if (vertex_element == h.elements.size()) throw io_error(file + ": no 'vertex' element");
  const std::size_t face_element = h.find("face");
  if (face_element == h.elements.size()) {
    throw io_error(file + ": no 'face' element (a point cloud, not a mesh)");
  }
  const Element& ve = h.elements[vertex_element];
  const Element& fe = h.elements[face_element];
  const auto slot = find_slots(ve, file, std::array<std::string_view, 3>{"x", "y", "z"});
  const std::size_t index_property = find_index_list(fe, file);
  const std::size_t body_bytes = all.size() - h.body;
  const long double needed = min_body_bytes(h);
  if (needed > static_cast<long double>(body_bytes)) {
    throw io_error(where(file, ve.header_line, "vertex") + ": header declares " +
                   std::to_string(ve.count) + " vertices and " + std::to_string(fe.count) +
                   " faces (and other elements) needing at least " + byte_count_text(needed) +
                   " bytes, but the file has only " + std::to_string(body_bytes) +
                   " bytes after the header (truncated or wrong count)");
  }
  if (ve.count > std::numeric_limits<std::uint32_t>::max()) {
    throw io_error(where(file, ve.header_line, "vertex") + ": more than 2^32 - 1 vertices");
  }
  TriangleMesh mesh;
  mesh.vertices.reserve(static_cast<std::size_t>(ve.count));
  // A face that adds a triangle takes at least its count and three indices
  // (binary) or "3 0 1 2" (ASCII, 8 bytes): reserve no more than that allows.
  const Property& ip = fe.properties[index_property];
  const std::size_t per_triangle =
      h.binary() ? type_size(ip.count_type) + 3 * type_size(ip.type) : 8;
  mesh.faces.reserve(
      static_cast<std::size_t>(std::min<std::uint64_t>(fe.count, body_bytes / per_triangle)));
  MeshVisitor visit{file,     vertex_element, face_element, slot, index_property,
                    ve.count, mesh,           {},           {}};
  walk(all, h, file, visit);
  return mesh;
}

/// The reader; see afford::read_point_cloud_ply() for the contract.
inline PointCloud read_cloud(const std::filesystem::path& path) {
  // A regular file of bounded size only: a device such as /dev/zero would
  // otherwise be read until memory runs out.
  const std::string data = read_input_file(path, InputLimits{max_file_bytes, 0});
  return parse_cloud(data, path.string());
}

/// The reader; see afford::read_mesh_ply() for the contract.
inline TriangleMesh read_mesh(const std::filesystem::path& path) {
  const std::string data = read_input_file(path, InputLimits{max_file_bytes, 0});
  return parse_mesh(data, path.string());
}

}  // namespace afford::detail::ply
