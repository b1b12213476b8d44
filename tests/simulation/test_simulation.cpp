// SPDX-License-Identifier: MIT
// Tests of include/afford/simulation/: the DepthSensor and GraspSimulator
// concepts and the generic batch evaluation over any model of them.
#include <catch2/catch.hpp>
#include <cstddef>
#include <vector>

#include "afford/action/grasp.hpp"
#include "afford/core/random.hpp"
#include "afford/geometry/shapes.hpp"
#include "afford/geometry/triangle_mesh.hpp"
#include "afford/simulation/depth_sensor.hpp"
#include "afford/simulation/grasp_simulator.hpp"

namespace {
using afford::Grasp;
using afford::GraspOutcome;
using afford::GraspResult;
using afford::TriangleMesh;
using Eigen::Vector3d;

// A sensor that does not model DepthSensor (no sensor_count) and one that does.
struct NotASensor {
  afford::PointCloud sense(const TriangleMesh&, afford::RandomStream&) const { return {}; }
};
struct OnePointSensor {
  afford::PointCloud sense(const TriangleMesh& m, afford::RandomStream&) const {
    afford::PointCloud c;
    c.points.push_back(m.vertices.front());
    c.sensor_ids.push_back(0);
    c.sensor_origins.push_back(Vector3d(0, 0, 1));
    return c;
  }
  [[nodiscard]] std::size_t sensor_count() const { return 1; }
};
struct NotASimulator {
  using object_type = int;
  int prepare(const TriangleMesh&) const { return 0; }
  double evaluate(const int&, const Grasp&) { return 0.0; }  // wrong return type
};

/// A toy model of GraspSimulator: a grasp succeeds iff its position lies
/// inside the object's bounding box, so the batch results are known.
struct BoxRuleSimulator {
  using object_type = Eigen::AlignedBox3d;
  [[nodiscard]] object_type prepare(const TriangleMesh& m) const { return m.bounding_box(); }
  GraspResult evaluate(const object_type& box, const Grasp& g) {
    GraspResult r;
    const bool inside = box.contains(g.T_world_gripper.translation());
    r.outcome = inside ? GraspOutcome::success : GraspOutcome::missed;
    r.reason = inside ? "inside" : "outside";
    return r;
  }
};
}  // namespace

static_assert(!afford::GraspSimulator<NotASimulator>, "a wrong evaluate() return type is refused");
static_assert(afford::GraspSimulator<BoxRuleSimulator>, "the toy rule models the concept");

TEST_CASE("evaluate_batch gives result i for grasp i on any thread count", "[simulation]") {
  const TriangleMesh cube = afford::shapes::box({0.1, 0.1, 0.1});
  const BoxRuleSimulator sim;
  const auto object = sim.prepare(cube);
  std::vector<Grasp> grasps(101);
  for (std::size_t i = 0; i < grasps.size(); ++i) {
    grasps[i].T_world_gripper.translation() = Vector3d(0.0021 * static_cast<double>(i), 0, 0);
  }
  const auto one = afford::evaluate_batch(sim, object, std::span<const Grasp>(grasps), 1);
  const auto three = afford::evaluate_batch(sim, object, std::span<const Grasp>(grasps), 3);
  REQUIRE(one.size() == grasps.size());
  std::size_t successes = 0;
  for (std::size_t i = 0; i < grasps.size(); ++i) {
    const bool inside = 0.0021 * static_cast<double>(i) < 0.05;  // the cube spans ±0.05
    CHECK(one[i].outcome == (inside ? GraspOutcome::success : GraspOutcome::missed));
    CHECK(three[i].outcome == one[i].outcome);
    CHECK(three[i].reason == one[i].reason);
    successes += inside ? 1U : 0U;
  }
  CHECK(afford::success_rate(one) ==
        Approx(static_cast<double>(successes) / static_cast<double>(grasps.size())));
  CHECK(afford::evaluate_batch(sim, object, std::span<const Grasp>{}, 2).empty());
  afford::evaluate_in_place(sim, object, std::span<Grasp>(grasps), 2);
  CHECK(grasps.front().outcome == GraspOutcome::success);
  CHECK(grasps.back().outcome == GraspOutcome::missed);
}

TEST_CASE("DepthSensor concept", "[depth_sensor]") {
  STATIC_REQUIRE_FALSE(afford::DepthSensor<NotASensor>);
  STATIC_REQUIRE_FALSE(afford::DepthSensor<int>);
  STATIC_REQUIRE(afford::DepthSensor<OnePointSensor>);
  const TriangleMesh cube = afford::shapes::box({0.1, 0.1, 0.1});
  CHECK(afford::sense_object(OnePointSensor{}, cube, 1, 2).size() == 1);
}
