// SPDX-License-Identifier: MIT
/// @file
/// PointCloud: points with optional normals and per-point sensor ids.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "afford/core/error.hpp"

namespace afford {

/// Points in metres, with optional unit normals and the id of the sensor that
/// saw each point. Invariant: normals and sensor_ids are empty or as long as
/// points (check with validate()). sensor_origins[k] is where sensor k sat,
/// so normals can be oriented towards the sensor.
struct PointCloud {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> normals;         ///< empty, or one per point
  std::vector<std::uint16_t> sensor_ids;        ///< empty, or one per point
  std::vector<Eigen::Vector3d> sensor_origins;  ///< indexed by sensor id

  [[nodiscard]] std::size_t size() const { return points.size(); }
  [[nodiscard]] bool empty() const { return points.empty(); }
  [[nodiscard]] bool has_normals() const { return !normals.empty(); }
  [[nodiscard]] bool has_sensor_ids() const { return !sensor_ids.empty(); }

  /// Appends the points of another cloud. Both must agree on which optional
  /// attributes they carry, unless this cloud is empty.
  void append(const PointCloud& other) {
    if (empty()) {
      *this = other;
      return;
    }
    if (has_normals() != other.has_normals() || has_sensor_ids() != other.has_sensor_ids()) {
      throw invalid_argument("PointCloud::append: clouds carry different attributes");
    }
    points.insert(points.end(), other.points.begin(), other.points.end());
    normals.insert(normals.end(), other.normals.begin(), other.normals.end());
    sensor_ids.insert(sensor_ids.end(), other.sensor_ids.begin(), other.sensor_ids.end());
  }
};

/// Checks the cloud's invariant and that every point is finite.
/// @throws afford::invalid_argument naming the first problem.
inline void validate(const PointCloud& cloud, const std::string& name = "cloud") {
  if (!cloud.normals.empty() && cloud.normals.size() != cloud.points.size()) {
    throw invalid_argument(name + ": " + std::to_string(cloud.normals.size()) + " normals for " +
                           std::to_string(cloud.points.size()) + " points");
  }
  if (!cloud.sensor_ids.empty() && cloud.sensor_ids.size() != cloud.points.size()) {
    throw invalid_argument(name + ": " + std::to_string(cloud.sensor_ids.size()) +
                           " sensor ids for " + std::to_string(cloud.points.size()) + " points");
  }
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    if (!cloud.points[i].allFinite()) {
      throw invalid_argument(name + ": point " + std::to_string(i) + " is not finite");
    }
  }
  for (const auto id : cloud.sensor_ids) {
    if (!cloud.sensor_origins.empty() && id >= cloud.sensor_origins.size()) {
      throw invalid_argument(name + ": sensor id " + std::to_string(id) + " has no origin");
    }
  }
}

}  // namespace afford
