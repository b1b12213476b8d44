// SPDX-License-Identifier: MIT
/// @file
/// read_point_cloud_ply(): reads a point cloud from a PLY file (ASCII or
/// binary_little_endian) with vertex properties x, y, z and optionally
/// nx, ny, nz (float or double; other scalar types accepted too).
///
/// The reader distrusts its input: a truncated file, a header that claims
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
/// @endcode
#pragma once

#include <filesystem>

#include "afford/geometry/detail/ply_parse.hpp"
#include "afford/geometry/point_cloud.hpp"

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

}  // namespace afford
