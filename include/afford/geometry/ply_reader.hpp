// SPDX-License-Identifier: MIT
/// @file
/// read_point_cloud_ply(): reads a point cloud from a PLY file (ASCII or
/// binary_little_endian) with vertex properties x, y, z and optionally
/// nx, ny, nz (float or double; other scalar types accepted too).
/// read_mesh_ply(): reads a triangle mesh (vertices and faces) from a PLY
/// file (ASCII or binary of either byte order), without assimp.
///
/// The readers distrust their input: a truncated file, a header that claims
/// more vertices than the file can hold, a record with too few or too many
/// values, an unknown type, a NaN or a missing x/y/z all raise
/// afford::io_error naming the file, the line (ASCII) or vertex, and the
/// field. Memory is bounded by the file size: the header's counts are checked
/// against the bytes that are actually there before anything is reserved.
///
/// Usage:
/// @code
///   const afford::PointCloud cloud = afford::read_point_cloud_ply("scan.ply");
///   const afford::Features f = afford::extract_features(cloud);  // perception/surflings.hpp
///   const afford::TriangleMesh mesh = afford::read_mesh_ply("bunny.ply");
/// @endcode
#pragma once

#include <filesystem>

#include "afford/geometry/detail/ply_parse.hpp"
#include "afford/geometry/point_cloud.hpp"
#include "afford/geometry/triangle_mesh.hpp"

namespace afford {

/// Reads a point cloud from a PLY file.
///
/// Accepted: `format ascii 1.0` and `format binary_little_endian 1.0`; a
/// `vertex` element with scalar properties x, y, z (required) and nx, ny, nz
/// (optional, all three or none), of any PLY scalar type; any other
/// properties and elements (faces, edges, colours) are parsed and skipped.
/// Normals are returned as read (not re-normalised; a zero normal is kept).
/// An optional integer vertex property `sensor` (or `sensor_id`) gives the
/// sensor ids, and header comments `comment sensor_origin <id> <x> <y> <z>`
/// the sensor origins (the format of examples/scene/depth_camera.hpp write_sensed_ply),
/// so normals can later be oriented towards the sensor.
/// The whole file is read into memory once (its size bounds all memory use);
/// thread-safe (no shared state).
/// @param path the file
/// @return the cloud (points; normals, sensor ids and origins when present)
/// @throws afford::io_error naming file, line / vertex and field for any
///         unreadable, inconsistent, truncated or non-finite content.
inline PointCloud read_point_cloud_ply(const std::filesystem::path& path) {
  return detail::ply::read_cloud(path);
}

/// Reads a triangle mesh from a PLY file.
///
/// Accepted: `format ascii 1.0`, `binary_little_endian 1.0` and
/// `binary_big_endian 1.0`; a `vertex` element with scalar properties x, y, z
/// of any PLY scalar type (in an ASCII file a `float` value is rounded to
/// float, so ASCII and binary files of one mesh agree; other vertex properties — normals, colours,
/// texture coordinates — are skipped); a `face` element with a list property
/// `vertex_indices` (or `vertex_index`) of any count and index type. A
/// polygon i0 … i(n−1) becomes the fan (i0, ik, ik+1), k = 1 … n−2, in file
/// order; a face of fewer than three indices (a point or a line) adds
/// nothing. Other face properties and other elements are parsed and
/// skipped, and so are header lines with an unknown keyword (some exporters
/// write free text there). Vertices are returned as read, in file order:
/// nothing is welded, dropped or re-oriented (scene::load_mesh does that).
///
/// Memory: the file (held once) plus the mesh; every count in the header is
/// checked against the bytes that are there before anything is reserved.
/// Thread-safe (no shared state).
/// @param path the file
/// @return the mesh: every index in range, every vertex finite (it may have
///         no faces when every face has fewer than three indices)
/// @throws afford::io_error naming the file, the line (ASCII) or the vertex
///         / face / record, and the field, for an unreadable, inconsistent,
///         truncated or non-finite file or an index out of range.
inline TriangleMesh read_mesh_ply(const std::filesystem::path& path) {
  return detail::ply::read_mesh(path);
}

}  // namespace afford
