// SPDX-License-Identifier: MIT
// What the pipeline tests share (test_pipeline_facade.cpp,
// test_training_frames.cpp): a depth sensor and a grasp simulator written
// for the tests (no ODE, no assimp) and a temporary directory.
#pragma once

#include <unistd.h>

#include <Eigen/Geometry>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>

#include "afford/action/grasp.hpp"
#include "afford/core/error.hpp"
#include "afford/core/random.hpp"
#include "afford/geometry/point_cloud.hpp"
#include "afford/geometry/sampling.hpp"
#include "afford/geometry/triangle_mesh.hpp"
#include "afford/simulation/grasp_simulator.hpp"

namespace facade_test {

/// Four sensors on the axes of Fig. 16's layout (three around, one below);
/// each surface sample is seen by the sensor its face turns to most, and by
/// none when it faces away from all. A DepthSensor: no normals, ids and
/// origins, randomness from the stream only.
struct SampleSensor {
  std::size_t samples = 3000;
  [[nodiscard]] afford::PointCloud sense(const afford::TriangleMesh& mesh,
                                         afford::RandomStream& rng) const {
    const afford::PointCloud s = afford::sample_surface(mesh, samples, rng);
    afford::PointCloud c;
    c.sensor_origins = {{0.5, 0.0, 0.2}, {-0.25, 0.43, 0.2}, {-0.25, -0.43, 0.2}, {0.0, 0.0, -0.5}};
    for (std::size_t i = 0; i < s.size(); ++i) {
      int best = -1;
      double facing = 0.1;
      for (std::size_t k = 0; k < c.sensor_origins.size(); ++k) {
        const double f = s.normals[i].dot((c.sensor_origins[k] - s.points[i]).normalized());
        if (f > facing) {
          facing = f;
          best = static_cast<int>(k);
        }
      }
      if (best < 0) continue;
      c.points.push_back(s.points[i]);
      c.sensor_ids.push_back(static_cast<std::uint16_t>(best));
    }
    return c;
  }
  [[nodiscard]] std::size_t sensor_count() const { return 4; }
};

/// A GraspSimulator whose verdict is a geometric predicate of the grasp:
/// success when it is a Top grasp, its closing axis is tilted little from
/// horizontal (|x_z| < max_tilt_sin), its origin lies in the object's
/// bounding box grown by 1 cm and its approach points towards the box
/// centre; missed otherwise.
/// Every copy counts its evaluate() calls in one shared counter, so a test
/// sees whether the cache answered.
struct PoseRuleSimulator {
  using object_type = Eigen::AlignedBox3d;
  double max_tilt_sin = 0.5;
  std::shared_ptr<std::atomic<std::size_t>> calls = std::make_shared<std::atomic<std::size_t>>(0);

  [[nodiscard]] object_type prepare(const afford::TriangleMesh& mesh) const {
    return mesh.bounding_box();
  }
  afford::GraspResult evaluate(const object_type& box, const afford::Grasp& g) {
    calls->fetch_add(1);
    Eigen::AlignedBox3d grown = box;
    grown.extend(box.max() + Eigen::Vector3d::Constant(0.01));
    grown.extend(box.min() - Eigen::Vector3d::Constant(0.01));
    const Eigen::Vector3d p = g.T_world_gripper.translation();
    const bool level = std::abs(g.closing_axis().z()) < max_tilt_sin;
    const bool inside = grown.contains(p);
    const bool towards = g.approach().dot(box.center() - p) > 0.0;
    afford::GraspResult r;
    const bool top = g.gripper == afford::GripperTemplate::top;
    r.outcome = top && level && inside && towards ? afford::GraspOutcome::success
                                                  : afford::GraspOutcome::missed;
    r.reason = r.outcome == afford::GraspOutcome::success ? "held" : "rule_failed";
    return r;
  }
};

/// The customisation point of DescribedSimulator (found by ADL).
inline std::string describe_simulator(const PoseRuleSimulator& s) {
  return "pose-rule-sim-1 max_tilt_sin=" + afford::format_number(s.max_tilt_sin);
}

/// A fresh directory under the system's temporary one, removed on scope exit.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& name)
      : path(std::filesystem::temp_directory_path() /
             (name + "_" + std::to_string(static_cast<long>(::getpid())))) {
    std::filesystem::remove_all(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

}  // namespace facade_test
