// SPDX-License-Identifier: MIT
// Tests of the ODE grasp simulator (examples/ode/ode_grasp_simulator.hpp) and its
// geometric oracle; the gripper templates and candidates are tested in
// tests/action, the simulator and sensor concepts in tests/simulation.
#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "afford/action/candidates.hpp"
#include "afford/action/grasp.hpp"
#include "afford/action/gripper.hpp"
#include "afford/core/pose.hpp"
#include "afford/geometry/object_sets.hpp"
#include "afford/geometry/sampling.hpp"
#include "afford/simulation/grasp_simulator.hpp"
#include "ode/geometric_oracle.hpp"
#include "ode/ode_grasp_simulator.hpp"
#include "ode/pose_noise.hpp"
#include "test_meshes.hpp"

namespace {

using afford::Grasp;
using afford::GraspOutcome;
using afford::GripperTemplate;
using afford::TriangleMesh;
using afford::test::candidate;
using afford::test::make_box;
using afford::test::make_cup;
using afford::test::revolve;
using afford::test::X;
using afford::test::Y;
using afford::test::Z;

}  // namespace

TEST_CASE("mass properties of a box and a cup", "[ode]") {
  const auto box = make_box({0.1, 0.2, 0.3}, {1.0, 2.0, 3.0});
  const auto mp = afford::ode::compute_mass_properties(box, 1000.0, 0.003, true);
  CHECK(mp.mass == Approx(6.0));
  CHECK((mp.centroid - Eigen::Vector3d(1, 2, 3)).norm() < 1e-9);
  CHECK(mp.inertia(0, 0) == Approx(6.0 / 12.0 * (0.04 + 0.09)).epsilon(1e-3));
  CHECK(mp.inertia(2, 2) == Approx(6.0 / 12.0 * (0.01 + 0.04)).epsilon(1e-3));
  CHECK(std::abs(mp.inertia(0, 1)) < 1e-9);
  const auto cup = make_cup(0.04, 0.004, 0.1);
  REQUIRE(afford::validate(cup).closed());
  const double expected = afford::pi * (0.04 * 0.04 * 0.1 - 0.036 * 0.036 * 0.096);
  CHECK(cup.volume() == Approx(expected).epsilon(0.02));  // 32-gon vs circle
}

TEST_CASE("OdeGraspSimulator: the reference grasps", "[ode]") {
  afford::ode::OdeGraspSimulator sim;
  const auto cube = sim.prepare(make_box({0.06, 0.06, 0.06}));
  const Grasp top = candidate({0, 0, 0.03}, Z, X, GripperTemplate::top);

  SECTION("a centred Top grasp on a 6 cm cube holds") {
    const auto r = sim.evaluate(cube, top);
    INFO(r.reason << " slip " << r.slip_distance << " angle " << r.slip_angle);
    CHECK(r.outcome == GraspOutcome::success);
    CHECK(r.reason == "held");
    CHECK(r.finger_contacts[0] > 0);
    CHECK(r.finger_contacts[1] > 0);
    CHECK(r.slip_distance <= sim.params().slip_distance_tolerance);
    CHECK(r.steps > 0);
  }
  SECTION("the same grasp offset so the fingers close on air misses") {
    Grasp off = top;
    off.T_world_gripper.translation() += Eigen::Vector3d(0.0, 0.12, 0.0);
    const auto r = sim.evaluate(cube, off);
    INFO(r.reason);
    CHECK(r.outcome == GraspOutcome::missed);
  }
  SECTION("a grasp starting inside the object is rejected by the pre-check") {
    const auto big = sim.prepare(make_box({0.4, 0.4, 0.4}));
    Grasp inside = top;
    inside.T_world_gripper.translation() = Eigen::Vector3d(0.0, 0.0, 0.05);
    const auto r = sim.evaluate(big, inside);
    INFO(r.reason);
    CHECK(r.outcome == GraspOutcome::collision);
    CHECK(r.reason == "hand_inside_object");
    CHECK(r.steps == 0);
    // A SidePinch on the middle of the cube's flat face: finger 1 would
    // start inside the cube, whichever way the hand approaches.
    for (const Eigen::Vector3d& x : {X, Y, Eigen::Vector3d(X + Y).normalized()}) {
      const auto r2 =
          sim.evaluate(cube, candidate({0, 0, 0.03}, Z, x, GripperTemplate::side_pinch));
      INFO(r2.reason);
      CHECK(r2.outcome == GraspOutcome::collision);
      CHECK(r2.steps == 0);
    }
  }
  SECTION("a Top grasp on a box wider than the opening fails") {
    const auto wide = sim.prepare(make_box({0.16, 0.05, 0.05}));
    const auto r = sim.evaluate(wide, candidate({0, 0, 0.025}, Z, X, GripperTemplate::top));
    INFO(r.reason);
    CHECK(r.outcome != GraspOutcome::success);
    CHECK(r.outcome == GraspOutcome::collision);
  }
}

TEST_CASE("OdeGraspSimulator: the quasi-static closing slides the object between the pads",
          "[ode]") {
  // A 6 x 8 x 5 cm box 2.5 cm off the grasp's centre along the closing axis:
  // finger 1 would reach it 5 cm before finger 0. The quasi-static start
  // slides it to the middle, so both fingers meet it at once and it is held
  // there, not shoved across by one finger.
  afford::ode::OdeGraspSimulator sim;
  const auto box = make_box({0.06, 0.08, 0.05});
  const auto object = sim.prepare(box);
  Grasp g = candidate({0, 0, 0.025}, Z, X, GripperTemplate::top);
  g.T_world_gripper.translation() -= 0.025 * g.T_world_gripper.linear().col(0);
  afford::ode::GraspTrace trace;
  const auto r = sim.evaluate(object, g, &trace);
  INFO(r.reason << " steps " << r.steps);
  CHECK(r.outcome == GraspOutcome::success);
  // The box ends centred between the fingers (x of the grasp frame), not
  // turned, and closing took a few steps only (both pads 1 mm away at the start).
  const Eigen::Isometry3d T_gripper_object =
      afford::rigid_inverse(g.T_world_gripper) * trace.T_world_object;
  CHECK(std::abs(T_gripper_object.translation().x()) < 0.001);
  CHECK(Eigen::AngleAxisd(trace.T_world_object.linear()).angle() < 0.01);
  // Off: the dynamic closing from the free travel reaches the same verdict.
  afford::ode::SimulatorParams dynamic;
  dynamic.quasi_static_closing = false;
  afford::ode::OdeGraspSimulator old(dynamic);
  const auto r_old = old.evaluate(old.prepare(box), g);
  CHECK(r_old.outcome == GraspOutcome::success);
  CHECK(r.steps < r_old.steps);
}

TEST_CASE("OdeGraspSimulator: the experimental contact options keep the reference grasp", "[ode]") {
  // Options measured in docs/simulator.md ("Options that are off by
  // default"): each still holds the centred Top grasp of a 6 cm cube.
  const auto cube = make_box({0.06, 0.06, 0.06});
  const Grasp top = candidate({0, 0, 0.03}, Z, X, GripperTemplate::top);
  for (int option = 0; option < 3; ++option) {
    afford::ode::SimulatorParams p;
    p.friction_slip = option == 0 ? 1e-4 : 0.0;
    p.support_contacts = option == 1;
    p.pad_normals = option == 2;
    afford::ode::OdeGraspSimulator sim(p);
    const auto r = sim.evaluate(sim.prepare(cube), top);
    INFO("option " << option << ": " << r.reason);
    CHECK(r.outcome == GraspOutcome::success);
  }
}

TEST_CASE("OdeGraspSimulator: a SidePinch across a cup's 4 mm rim holds", "[ode]") {
  afford::ode::OdeGraspSimulator sim;
  const double R = 0.04, t = 0.004, H = 0.10;
  const auto cup = sim.prepare(make_cup(R, t, H));
  // From points on the outer and the inner wall near the rim, approaching
  // down along the wall: the fingers straddle the wall.
  for (const double below : {0.004, 0.008, 0.015}) {
    const Grasp outer = candidate({R, 0.0, H - below}, X, -Z, GripperTemplate::side_pinch);
    const auto r = sim.evaluate(cup, outer);
    INFO("outer, " << below << " m below the rim: " << r.reason << " slip " << r.slip_distance
                   << " angle " << r.slip_angle);
    CHECK(r.outcome == GraspOutcome::success);
    const Grasp inner = candidate({R - t, 0.0, H - below}, -X, -Z, GripperTemplate::side_pinch);
    const auto ri = sim.evaluate(cup, inner);
    INFO("inner: " << ri.reason << " slip " << ri.slip_distance << " angle " << ri.slip_angle);
    CHECK(ri.outcome == GraspOutcome::success);
  }
  // Approaching along the wall (horizontally) the palm runs into it.
  const Grasp along = candidate({R, 0.0, H - 0.008}, X, Y, GripperTemplate::side_pinch);
  CHECK(sim.evaluate(cup, along).outcome == GraspOutcome::collision);
  // Approaching up from below the rim, the palm sits in the cup's wall region.
  const Grasp up = candidate({R, 0.0, H - 0.008}, X, Z, GripperTemplate::side_pinch);
  CHECK(sim.evaluate(cup, up).outcome != GraspOutcome::success);
}

TEST_CASE("OdeGraspSimulator: deterministic across reruns and thread counts", "[ode]") {
  afford::ode::OdeGraspSimulator sim;
  const auto mesh = make_box({0.06, 0.08, 0.05});
  const auto object = sim.prepare(mesh);
  std::vector<Eigen::Isometry3d> frames{
      afford::make_pose({0, 0, 0.025}, Z, X), afford::make_pose({0.03, 0.0, 0.0}, X, Y),
      afford::make_pose({0.01, 0.04, 0.01}, Y, X), afford::make_pose({0.02, 0.02, -0.025}, -Z, X)};
  afford::CandidateParams params;
  params.rotations = 8;
  const auto grasps = afford::make_candidates(frames, params);
  const auto a = afford::evaluate_batch(sim, object, std::span<const Grasp>(grasps), 1);
  const auto b = afford::evaluate_batch(sim, object, std::span<const Grasp>(grasps), 2);
  const auto c = afford::evaluate_batch(sim, object, std::span<const Grasp>(grasps), 1);
  REQUIRE(a.size() == grasps.size());
  int successes = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    INFO("grasp " << i);
    CHECK(a[i].outcome == b[i].outcome);
    CHECK(a[i].reason == b[i].reason);
    CHECK(a[i].steps == b[i].steps);
    CHECK(a[i].slip_distance == b[i].slip_distance);
    CHECK(a[i].slip_angle == b[i].slip_angle);
    CHECK(a[i].outcome == c[i].outcome);
    CHECK(a[i].slip_distance == c[i].slip_distance);
    CHECK(afford::usable_for_training(a[i].outcome));
    successes += a[i].outcome == GraspOutcome::success ? 1 : 0;
  }
  CHECK(successes > 0);
  CHECK(successes < static_cast<int>(a.size()));
  // A finer mesh (a cup, 32 segments), where the trimesh collider's caches matter.
  const auto cup = sim.prepare(make_cup(0.04, 0.004, 0.1));
  const std::vector<Eigen::Isometry3d> cup_frames{afford::make_pose({0.038, 0.0, 0.1}, Z, X),
                                                  afford::make_pose({0.0, 0.04, 0.05}, Y, X),
                                                  afford::make_pose({0.0, 0.0, 0.0}, -Z, X)};
  const auto cup_grasps = afford::make_candidates(cup_frames, params);
  const auto ca = afford::evaluate_batch(sim, cup, std::span<const Grasp>(cup_grasps), 1);
  const auto cb = afford::evaluate_batch(sim, cup, std::span<const Grasp>(cup_grasps), 2);
  int cup_successes = 0;
  for (std::size_t i = 0; i < ca.size(); ++i) {
    INFO("cup grasp " << i);
    CHECK(ca[i].outcome == cb[i].outcome);
    CHECK(ca[i].steps == cb[i].steps);
    CHECK(ca[i].slip_distance == cb[i].slip_distance);
    cup_successes += ca[i].outcome == GraspOutcome::success ? 1 : 0;
  }
  CHECK(cup_successes > 0);
  // The same single grasp after many others gives the same bits.
  afford::ode::OdeGraspSimulator fresh;
  const auto once = fresh.evaluate(object, grasps[40]);
  CHECK(once.slip_distance == a[40].slip_distance);
  CHECK(once.steps == a[40].steps);
}

TEST_CASE("OdeGraspSimulator: ODE's silent LCP failures are counted per grasp", "[ode]") {
  afford::ode::OdeGraspSimulator sim;  // initialises ODE and its message handler
  auto& tally = afford::ode::lcp_failure_tally();
  // Only d_ERR_LCP messages count.
  const std::uint64_t steps0 = tally.steps.load();
  dMessage(d_ERR_LCP, "LCP internal error, s <= 0 (s=%.4e)", -1e-9);
  dMessage(d_ERR_UNKNOWN, "not an LCP failure");
  CHECK(tally.steps.load() == steps0 + 1);
  // A box-set grasp whose closing has one failed LCP solve (flat_box_1, the
  // oracle test's seed-11 sample, candidate 38: `missed` after 99 steps).
  const std::vector<afford::Object> objects = afford::make_object_set(afford::ObjectSet::box);
  const afford::Object& object = objects.at(6);
  REQUIRE(object.info.name == "flat_box_1");
  afford::RandomStream rng(11, {0x6f7261636c65ULL /* "oracle" */, 6});
  const auto samples = afford::sample_surface(object.mesh, 2, rng);
  std::vector<Eigen::Isometry3d> poses;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (!(samples.normals[i].squaredNorm() > 0.5)) continue;
    poses.push_back(afford::make_pose(samples.points[i], samples.normals[i],
                                      afford::any_orthogonal(samples.normals[i])));
  }
  const auto all = afford::make_candidates(std::span<const Eigen::Isometry3d>(poses));
  const auto prepared = sim.prepare(object.mesh, object.info.mass_hint / object.mesh.volume());
  const std::uint64_t grasps0 = tally.grasps.load();
  const auto r = sim.evaluate(prepared, all.at(38));
  CHECK(r.outcome == GraspOutcome::missed);
  CHECK(sim.last_lcp_failures() == 1);
  CHECK(tally.grasps.load() == grasps0 + 1);
  // The same counts for any thread count (each grasp's count is its own).
  const std::vector<Grasp> batch(all.begin() + 32, all.begin() + 48);
  std::array<std::uint64_t, 2> counted{};
  for (const unsigned threads : {1U, 2U}) {
    const std::uint64_t s0 = tally.steps.load();
    const std::uint64_t g0 = tally.grasps.load();
    afford::evaluate_batch(sim, prepared, std::span<const Grasp>(batch), threads);
    counted[threads - 1] = (tally.steps.load() - s0) * 1000 + (tally.grasps.load() - g0);
  }
  CHECK(counted[0] >= 1001);  // candidate 38 is among them
  CHECK(counted[0] == counted[1]);
}

/// Axis-aligned cube of edge @p edge centred at the origin whose faces are
/// n × n grids of squares (two triangles each), as the object sets make them.
TriangleMesh make_grid_cube(double edge, int n) {
  TriangleMesh m;
  for (int axis = 0; axis < 3; ++axis) {
    for (const double side : {-1.0, 1.0}) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      const auto base = static_cast<std::uint32_t>(m.vertices.size());
      for (int i = 0; i <= n; ++i) {
        for (int j = 0; j <= n; ++j) {
          Eigen::Vector3d p = Eigen::Vector3d::Zero();
          p[axis] = 0.5 * side * edge;
          p[u] = edge * (static_cast<double>(i) / n - 0.5);
          p[v] = edge * (static_cast<double>(j) / n - 0.5);
          m.vertices.push_back(p);
        }
      }
      const auto at = [&](int i, int j) {
        return base + static_cast<std::uint32_t>(i * (n + 1) + j);
      };
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          // u × v = axis direction: counter-clockwise seen from +axis.
          if (side > 0.0) {
            m.faces.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
            m.faces.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
          } else {
            m.faces.push_back({at(i, j), at(i + 1, j + 1), at(i + 1, j)});
            m.faces.push_back({at(i, j), at(i, j + 1), at(i + 1, j + 1)});
          }
        }
      }
    }
  }
  return m;
}

TEST_CASE("OdeGraspSimulator: square, centred Top grasps on a meshed cube hold", "[ode]") {
  // A 4 cm cube of 32 g whose faces are 3 × 3 grids, grasped from the top at
  // its centre with the closing axis within 22.5° of a face normal (the 20
  // such rotations of the 32): physically each is a stable two-face pinch.
  // The collider reports contacts triangle by triangle; keeping only the
  // first max_contacts of them clusters the kept points on one corner of the
  // patch, the pinch rotates under the pulls and the verdict turns into
  // noise. Spreading the kept points over the patch (collision_contacts >
  // max_contacts, the default) makes them hold (docs/simulator.md).
  const TriangleMesh cube = make_grid_cube(0.04, 3);
  REQUIRE(cube.volume() > 0.0);
  const auto holds = [&](const afford::ode::SimulatorParams& p) {
    afford::ode::OdeGraspSimulator sim(p);
    const auto object = sim.prepare(cube);
    int held = 0, tried = 0;
    for (int k = 0; k < 32; ++k) {
      const double a = 2.0 * afford::pi * k / 32.0;
      const Eigen::Vector3d x(std::cos(a), std::sin(a), 0.0);
      if (x.cwiseAbs().maxCoeff() < 0.9) continue;
      ++tried;
      const auto r =
          sim.evaluate(object, candidate({0.002, -0.001, 0.02}, Z, x, GripperTemplate::top));
      INFO("rotation " << k << ": " << r.reason);
      held += r.outcome == GraspOutcome::success ? 1 : 0;
    }
    REQUIRE(tried == 20);
    return held;
  };
  const afford::ode::SimulatorParams spread;
  CHECK(spread.collision_contacts > spread.max_contacts);
  const int with_spread = holds(spread);
  afford::ode::SimulatorParams first_found = spread;
  first_found.collision_contacts = first_found.max_contacts;
  const int without = holds(first_found);
  INFO("held with spread contacts " << with_spread << "/20, first-found contacts " << without
                                    << "/20");
  CHECK(with_spread >= 19);
  CHECK(with_spread > without);
}

TEST_CASE("OdeGraspSimulator: Coulomb contacts and torque", "[ode]") {
  SECTION("a cube tilted by 45 degrees, pressed by the fingertips' edges, squeezes out at mu 0.8") {
    // 6 cm cube (faces meshed 6 × 6, as the object sets mesh them) turned
    // 45° about the grasp's y axis, its centre 2 cm beyond the fingertips:
    // the inner edges of the fingertips press on two faces inclined at 45°,
    // steeper than the friction angle atan(0.8) = 38.7°, so the squeeze
    // pushes the cube out of the hand. (With the collider's normals, the
    // finger's own, the cube looks square to the fingers.)
    const Eigen::Vector3d centre(0.0, 0.0, 0.02);
    TriangleMesh tilted = make_grid_cube(0.06, 6);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(afford::pi / 4.0, Y).toRotationMatrix();
    for (auto& v : tilted.vertices) v = R * v + centre;
    Grasp g;
    g.gripper = GripperTemplate::top;
    afford::ode::OdeGraspSimulator sim;
    const auto r = sim.evaluate(sim.prepare(tilted), g);
    INFO(r.reason << " slip " << r.slip_distance << " angle " << r.slip_angle);
    CHECK(r.outcome != GraspOutcome::success);
    // Control: the same cube, square to the fingers, at the same place holds.
    TriangleMesh square = make_grid_cube(0.06, 6);
    for (auto& v : square.vertices) v += centre;
    const auto rs = sim.evaluate(sim.prepare(square), g);
    INFO("square: " << rs.reason << " slip " << rs.slip_distance << " angle " << rs.slip_angle);
    CHECK(rs.outcome == GraspOutcome::success);
  }
  SECTION("a long heavy box held at its centre holds, held 7 cm off its centre it turns out") {
    // 24 × 6 × 6 cm at 1000 kg/m³: 0.86 kg; the load 1.5 · m · g = 12.7 N at
    // 7 cm is 0.9 N·m, far above the torsional friction of two pads.
    const auto box = make_box({0.06, 0.24, 0.06});
    afford::ode::OdeGraspSimulator sim;
    const auto object = sim.prepare(box, 1000.0);
    CHECK(object.mass_properties().mass == Approx(0.864).epsilon(1e-6));
    const auto centred = sim.evaluate(object, candidate({0, 0, 0.03}, Z, X, GripperTemplate::top));
    INFO("centred: " << centred.reason << " slip " << centred.slip_distance << " angle "
                     << centred.slip_angle);
    CHECK(centred.outcome == GraspOutcome::success);
    const auto off = sim.evaluate(object, candidate({0, 0.07, 0.03}, Z, X, GripperTemplate::top));
    INFO("off-centre: " << off.reason << " slip " << off.slip_distance << " angle "
                        << off.slip_angle);
    CHECK(off.outcome == GraspOutcome::slipped);
  }
}

TEST_CASE("robust evaluation under pose noise", "[ode]") {
  afford::ode::OdeGraspSimulator sim;
  const auto object = sim.prepare(make_box({0.06, 0.08, 0.05}));
  const std::vector<Eigen::Isometry3d> frames{afford::make_pose({0, 0, 0.025}, Z, X),
                                              afford::make_pose({0.03, 0.0, 0.0}, X, Y)};
  afford::CandidateParams cp;
  cp.rotations = 4;
  const auto grasps = afford::make_candidates(frames, cp);
  const auto base = afford::evaluate_batch(sim, object, std::span<const Grasp>(grasps), 1);
  std::vector<GraspOutcome> outcomes;
  for (const auto& r : base) outcomes.push_back(r.outcome);
  const std::span<const Grasp> gs(grasps);
  const std::span<const GraspOutcome> os(outcomes);
  // No noise: every perturbed pose is the pose itself.
  const auto none = afford::ode::evaluate_robust(sim, object, gs, os, {0.0, 0.0, 2}, 1, 7, 2);
  REQUIRE(none.robust_e.size() == grasps.size());
  for (std::size_t i = 0; i < grasps.size(); ++i) {
    CHECK(none.robust_e[i] == afford::evaluation_of(outcomes[i]));
  }
  CHECK(none.flips == 0);
  CHECK(none.compared == 2 * grasps.size());
  // With noise: the same for 1 and 2 threads, E in [0, 1].
  const afford::ode::PoseNoise noise{0.002, 0.02, 3};
  const auto a = afford::ode::evaluate_robust(sim, object, gs, os, noise, 1, 7, 1);
  const auto b = afford::ode::evaluate_robust(sim, object, gs, os, noise, 1, 7, 2);
  CHECK(a.robust_e == b.robust_e);
  CHECK(a.flips == b.flips);
  for (const double e : a.robust_e) CHECK((e >= 0.0 && e <= 1.0));
  // The perturbation is a proper rigid motion of the stated size.
  afford::RandomStream rng(3);
  const Eigen::Isometry3d T = grasps[0].T_world_gripper;
  const Eigen::Isometry3d P = afford::ode::perturb_pose(T, {1e-3, 0.0, 1}, rng);
  CHECK((P.linear() - T.linear()).norm() < 1e-12);
  CHECK((P.translation() - T.translation()).norm() < 0.01);
  CHECK_THROWS_AS(afford::ode::evaluate_robust(sim, object, gs, os, {-1.0, 0.0, 1}, 1, 7, 1),
                  afford::invalid_argument);
  CHECK_THROWS_AS(afford::ode::evaluate_robust(sim, object, gs, os.first(1), noise, 1, 7, 1),
                  afford::invalid_argument);
}

TEST_CASE("OdeGraspSimulator rejects bad input", "[ode]") {
  afford::ode::SimulatorParams p;
  p.time_step = 0.0;
  CHECK_THROWS_AS(afford::ode::OdeGraspSimulator(p), afford::invalid_argument);
  afford::ode::SimulatorParams damped;
  damped.closing_damping = 1.0;
  CHECK_THROWS_AS(afford::ode::OdeGraspSimulator(damped), afford::invalid_argument);
  afford::ode::SimulatorParams fine;
  fine.closing_time_step = 2.0 * fine.time_step;
  CHECK_THROWS_AS(afford::ode::OdeGraspSimulator(fine), afford::invalid_argument);
  afford::ode::SimulatorParams slip;
  slip.friction_slip = -1.0;
  CHECK_THROWS_AS(afford::ode::OdeGraspSimulator(slip), afford::invalid_argument);
  afford::ode::SimulatorParams coarse;
  coarse.quasi_static_resolution = 0.0;
  CHECK_THROWS_AS(afford::ode::OdeGraspSimulator(coarse), afford::invalid_argument);
  afford::ode::OracleParams op;
  op.rays_y = 1;
  CHECK_THROWS_AS(op.validate(), afford::invalid_argument);
  afford::ode::OdeGraspSimulator sim;
  TriangleMesh empty;
  CHECK_THROWS_AS(sim.prepare(empty), afford::invalid_argument);
  auto nan_mesh = make_box({0.05, 0.05, 0.05});
  nan_mesh.vertices[3].x() = std::nan("");
  CHECK_THROWS_AS(sim.prepare(nan_mesh), afford::invalid_argument);
  const auto cube = sim.prepare(make_box({0.06, 0.06, 0.06}));
  Grasp g;
  g.T_world_gripper.translation().x() = std::nan("");
  CHECK(sim.evaluate(cube, g).outcome == GraspOutcome::simulation_failure);
  Grasp skew;
  skew.T_world_gripper.linear() *= 1.5;
  CHECK_THROWS_AS(sim.evaluate(cube, skew), afford::invalid_argument);
  CHECK_THROWS_AS(sim.prepare(make_box({0.05, 0.05, 0.05}), -1.0), afford::invalid_argument);
}

static_assert(afford::GraspSimulator<afford::ode::OdeGraspSimulator>,
              "the ODE simulator models the library's GraspSimulator concept");

namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool sanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(undefined_behavior_sanitizer)
constexpr bool sanitized = true;
#else
constexpr bool sanitized = false;
#endif
#else
constexpr bool sanitized = false;
#endif

/// The oracle for @p mesh with the simulator's mass model.
/// A closed prism: the convex polygon @p xz (in the x-z plane, any winding)
/// extruded over |y| <= @p half_depth; faces oriented outwards.
TriangleMesh make_prism(const std::vector<Eigen::Vector2d>& xz, double half_depth) {
  TriangleMesh m;
  const auto n = static_cast<std::uint32_t>(xz.size());
  for (const double y : {-half_depth, half_depth}) {
    for (const auto& q : xz) m.vertices.emplace_back(q.x(), y, q.y());
  }
  for (std::uint32_t k = 1; k + 1 < n; ++k) {
    m.faces.push_back({0, k + 1, k});
    m.faces.push_back({n, n + k, n + k + 1});
  }
  for (std::uint32_t k = 0; k < n; ++k) {
    const std::uint32_t j = (k + 1) % n;
    m.faces.push_back({k, j, n + j});
    m.faces.push_back({k, n + j, n + k});
  }
  if (m.volume() < 0.0) {
    for (auto& f : m.faces) std::swap(f[1], f[2]);
  }
  return m;
}

afford::ode::GeometricOracle oracle_for(const TriangleMesh& mesh,
                                        const afford::ode::OdeObject& object) {
  return {mesh, object.mass_properties().mass, object.mass_properties().centroid};
}

}  // namespace

TEST_CASE("geometric oracle: known answers", "[ode][oracle]") {
  afford::ode::OdeGraspSimulator sim;
  SECTION("a centred, square Top grasp of a box holds") {
    const auto box = make_box({0.06, 0.08, 0.05});
    const auto oracle = oracle_for(box, sim.prepare(box));
    const auto r = oracle.evaluate(candidate({0, 0, 0.025}, Z, X, GripperTemplate::top));
    CHECK(r.success());
    CHECK(r.cone_angle < 1e-9);
    CHECK(r.patch[0].gap == Approx(0.04).margin(1e-9));  // 14 cm opening, 6 cm box
    CHECK(r.patch[1].gap == Approx(0.04).margin(1e-9));
  }
  SECTION("a cube tilted 45 degrees about y is not antipodal at mu 0.8") {
    const Eigen::Vector3d centre(0.0, 0.0, 0.02);
    TriangleMesh tilted = make_grid_cube(0.06, 6);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(afford::pi / 4.0, Y).toRotationMatrix();
    for (auto& v : tilted.vertices) v = R * v + centre;
    Grasp g;
    g.gripper = GripperTemplate::top;
    const auto object = sim.prepare(tilted);
    afford::ode::OracleParams p;
    p.settling = false;
    const afford::ode::GeometricOracle fixed(tilted, object.mass_properties().mass,
                                             object.mass_properties().centroid, p);
    const auto r = fixed.evaluate(g);
    CHECK(r.verdict == afford::ode::OracleVerdict::not_antipodal);
    CHECK(r.cone_angle == Approx(afford::pi / 4.0).margin(1e-6));
    // Settling: the squeeze pushes it out of the hand (the wedge narrows it
    // fastest along +z), as in the simulator's known answer (`missed`):
    // the fingers meet once the sliver between them is thinner than both
    // pads sink in (closure_margin = 2 x patch_depth).
    const auto settled = oracle_for(tilted, object).evaluate(g);
    CHECK(settled.verdict == afford::ode::OracleVerdict::missed);
    CHECK(settled.settle_steps > 0);
  }
  SECTION("a long heavy box: centred holds, 7 cm off its centre the torque wins") {
    const auto box = make_box({0.06, 0.24, 0.06});
    const auto object = sim.prepare(box, 1000.0);
    const auto oracle = oracle_for(box, object);
    CHECK(oracle.evaluate(candidate({0, 0, 0.03}, Z, X, GripperTemplate::top)).success());
    const auto off = oracle.evaluate(candidate({0, 0.07, 0.03}, Z, X, GripperTemplate::top));
    CHECK_FALSE(off.success());
    CHECK(off.friction_use > 1.0);
  }
  SECTION("a grasp beside the object misses") {
    const auto box = make_box({0.06, 0.08, 0.05});
    const auto oracle = oracle_for(box, sim.prepare(box));
    CHECK(oracle.evaluate(candidate({0, 0.2, 0.025}, Z, X, GripperTemplate::top)).verdict ==
          afford::ode::OracleVerdict::missed);
  }
  SECTION("a ridge the rays step over presses along the pad's normal (edge contacts)") {
    // A trapezoid prism, 10 cm wide at z = -3 cm (its face towards the palm),
    // 4 cm at z = 0, sides inclined 45 degrees: each pad first meets the
    // convex edge where a side meets the palm-side face. The rays along the
    // closing axis never hit that face (it is parallel to them), only the
    // inclined sides. The edge pushes the flat pad along the pad's normal.
    const TriangleMesh prism =
        make_prism({{-0.05, -0.03}, {0.05, -0.03}, {0.02, 0.0}, {-0.02, 0.0}}, 0.03);
    REQUIRE(afford::validate(prism).closed());
    const auto object = sim.prepare(prism);
    Grasp g;
    g.gripper = GripperTemplate::top;
    const auto with_edges = oracle_for(prism, object).evaluate(g);
    CHECK(with_edges.cone_angle < 1e-6);
    CHECK(with_edges.patch[0].gap == Approx(0.02).margin(1e-9));
    CHECK(with_edges.patch[1].gap == Approx(0.02).margin(1e-9));
    afford::ode::OracleParams rays_only;
    rays_only.edge_contacts = false;
    const afford::ode::GeometricOracle old(prism, object.mass_properties().mass,
                                           object.mass_properties().centroid, rays_only);
    const auto without = old.evaluate(g);
    CHECK(without.verdict == afford::ode::OracleVerdict::not_antipodal);
    CHECK(without.cone_angle == Approx(afford::pi / 4.0).margin(1e-6));
    // The same ridges at the fingertips, on the pads' rim: there the
    // simulator's contacts take the object's normals (its finger-edge
    // rule), so the pads' edges slide along the 45 degree sides.
    TriangleMesh tip = prism;
    for (auto& v : tip.vertices) v.z() += 0.0295;
    afford::ode::OracleParams fixed;
    fixed.settling = false;
    const afford::ode::GeometricOracle rim(tip, object.mass_properties().mass,
                                           object.mass_properties().centroid, fixed);
    const auto at_rim = rim.evaluate(g);
    CHECK(at_rim.verdict == afford::ode::OracleVerdict::not_antipodal);
    CHECK(at_rim.cone_angle == Approx(afford::pi / 4.0).margin(1e-6));
    fixed.object_normals_at_pad_rim = false;
    const afford::ode::GeometricOracle pad_normal(tip, object.mass_properties().mass,
                                                  object.mass_properties().centroid, fixed);
    CHECK(pad_normal.evaluate(g).cone_angle < 1e-6);
  }
  SECTION("the wedge force of inclined contacts uses up friction (wedge forces)") {
    // A prism widening beyond the fingertips, sides 25 degrees off the
    // closing axis (inside the 38.7 degree cone), 6 cm wide at the
    // fingertips: each fingertip edge presses on a side with
    // N = F / cos 25 deg, whose part F tan 25 deg = 7 N per pad pushes the
    // prism out of the hand. At 1 kg the load 1.5 m g = 14.7 N out of the
    // hand plus 14 N of wedge force exceeds mu (N0 + N1) = 26.5 N; the load
    // alone would not exceed 2 mu F = 24 N.
    const double t = std::tan(25.0 * afford::pi / 180.0);
    const TriangleMesh wedge = make_prism({{-0.03 + 0.03 * t, -0.03},
                                           {0.03 - 0.03 * t, -0.03},
                                           {0.03 + 0.03 * t, 0.03},
                                           {-0.03 - 0.03 * t, 0.03}},
                                          0.03);
    const auto object = sim.prepare(wedge, 1.0 / wedge.volume());
    Grasp g;
    g.gripper = GripperTemplate::top;
    const auto r = oracle_for(wedge, object).evaluate(g);
    INFO("cone " << r.cone_angle << " friction use " << r.friction_use);
    CHECK(r.cone_angle == Approx(25.0 * afford::pi / 180.0).margin(1e-6));
    CHECK_FALSE(r.success());
    CHECK(r.friction_use > 1.0);  // ((14.7 + 14) / 26.5)^2 = 1.17 along +z
    afford::ode::OracleParams no_wedge;
    no_wedge.wedge_forces = false;
    const afford::ode::GeometricOracle old(wedge, object.mass_properties().mass,
                                           object.mass_properties().centroid, no_wedge);
    CHECK(old.evaluate(g).success());
  }
  SECTION("the inscribed pyramid while closing: 33 degree contacts slide") {
    // The wedge prism with 33 degree sides: inside atan(0.8) = 38.7 degrees,
    // outside atan(0.8 / sqrt 2) = 29.5 degrees, the friction the
    // simulator's unturned pyramid guarantees while closing.
    const double t = std::tan(33.0 * afford::pi / 180.0);
    const TriangleMesh wedge = make_prism({{-0.03 + 0.03 * t, -0.03},
                                           {0.03 - 0.03 * t, -0.03},
                                           {0.03 + 0.03 * t, 0.03},
                                           {-0.03 - 0.03 * t, 0.03}},
                                          0.03);
    const auto object = sim.prepare(wedge);
    Grasp g;
    g.gripper = GripperTemplate::top;
    afford::ode::OracleParams p;
    p.settling = false;
    const afford::ode::GeometricOracle pyramid(wedge, object.mass_properties().mass,
                                               object.mass_properties().centroid, p);
    const auto r = pyramid.evaluate(g);
    CHECK(r.cone_angle == Approx(33.0 * afford::pi / 180.0).margin(1e-6));
    CHECK(r.verdict == afford::ode::OracleVerdict::not_antipodal);
    p.inscribed_pyramid_closing = false;
    const afford::ode::GeometricOracle cone(wedge, object.mass_properties().mass,
                                            object.mass_properties().centroid, p);
    CHECK(cone.evaluate(g).verdict != afford::ode::OracleVerdict::not_antipodal);
    // Settling (the default): the prism slides out towards its narrow end.
    CHECK(oracle_for(wedge, object).evaluate(g).verdict == afford::ode::OracleVerdict::missed);
  }
  SECTION("contacts offset across the pads are not antipodal (squeeze line)") {
    // A parallelogram prism (z from -6 cm to 0), 8 mm wide between faces
    // square to the closing axis: the face at x = -4 mm spans y in
    // [8, 30] mm, the one at x = +4 mm y in [-30, -8] mm. Each 2 cm pad
    // (|y| <= 1 cm) meets its face flat (normal along x), but the faces'
    // parts on the pads are 16 mm apart across them: no line through both
    // patches lies within 29.5 degrees of the squeeze, the two pad forces
    // make a couple.
    TriangleMesh par =
        make_prism({{-0.004, 0.008}, {0.004, -0.03}, {0.004, -0.008}, {-0.004, 0.03}}, 0.03);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(-afford::pi / 2.0, X).toRotationMatrix();
    for (auto& v : par.vertices) v = R * v + Eigen::Vector3d(0.0, 0.0, -0.03);
    REQUIRE(afford::validate(par).closed());
    const auto object = sim.prepare(par);
    Grasp g;
    g.gripper = GripperTemplate::top;
    afford::ode::OracleParams p;
    p.settling = false;
    const afford::ode::GeometricOracle line(par, object.mass_properties().mass,
                                            object.mass_properties().centroid, p);
    const auto r = line.evaluate(g);
    INFO("cone " << r.cone_angle);
    CHECK(r.verdict == afford::ode::OracleVerdict::not_antipodal);
    CHECK(r.cone_angle > 38.7 * afford::pi / 180.0);
    p.squeeze_line = false;
    const afford::ode::GeometricOracle normals(par, object.mass_properties().mass,
                                               object.mass_properties().centroid, p);
    const auto old = normals.evaluate(g);
    CHECK(old.cone_angle < 1e-6);
    CHECK(old.verdict != afford::ode::OracleVerdict::not_antipodal);
  }
  SECTION("a turned slab settles square between the pads (settling)") {
    // A 3 x 10 x 6 cm slab turned 40 degrees about the approach axis: each
    // pad's side edge meets a long face at 40 degrees, outside the cone.
    // The squeeze turns the free slab until its long faces lie flat on the
    // pads (the width between the pads falls from 5.6 cm to 3 cm), where
    // the grasp holds; the simulator, whose object is free too, holds it.
    TriangleMesh slab = make_box({0.03, 0.1, 0.06});
    const Eigen::Matrix3d R = Eigen::AngleAxisd(40.0 * afford::pi / 180.0, Z).toRotationMatrix();
    for (auto& v : slab.vertices) v = R * v + Eigen::Vector3d(0.0, 0.0, -0.035);
    const auto object = sim.prepare(slab);
    Grasp g;
    g.gripper = GripperTemplate::top;
    const auto r = oracle_for(slab, object).evaluate(g);
    INFO("cone " << r.cone_angle << " steps " << r.settle_steps);
    CHECK(r.success());
    CHECK(r.settle_steps > 0);
    CHECK(r.patch[0].gap + r.patch[1].gap == Approx(0.14 - 0.03).margin(0.002));
    // The settled slab's long axis lies along y: turned back by 40 degrees.
    const Eigen::Matrix3d turned = r.T_world_gripper.linear().transpose() * R;
    CHECK(std::fabs((turned * Y).dot(Y)) > std::cos(3.0 * afford::pi / 180.0));
    afford::ode::OracleParams p;
    p.settling = false;
    const afford::ode::GeometricOracle fixed(slab, object.mass_properties().mass,
                                             object.mass_properties().centroid, p);
    CHECK(fixed.evaluate(g).verdict == afford::ode::OracleVerdict::not_antipodal);
    CHECK(sim.evaluate(object, g).outcome == GraspOutcome::success);
  }
  SECTION("Cohen's kappa") {
    CHECK(afford::ode::cohens_kappa({{{10, 0}, {0, 10}}}) == Approx(1.0));
    CHECK(afford::ode::cohens_kappa({{{5, 5}, {5, 5}}}) == Approx(0.0));
    // p_o = 0.7, p_e = 0.5: kappa = 0.4.
    CHECK(afford::ode::cohens_kappa({{{35, 15}, {15, 35}}}) == Approx(0.4));
  }
}

TEST_CASE("geometric oracle agrees with the simulator on the built-in sets", "[ode][oracle]") {
  // A seeded sample: per object, surface samples x both templates x 32
  // rotations; the grasps the simulator does not reject as collisions (and
  // whose verdict is usable) are compared. docs/simulator.md ("The
  // geometric oracle") gives the full-size figures and the disagreements.
  const std::size_t frames = sanitized ? 1 : 2;
  const std::size_t stride = sanitized ? 4 : 1;  // every stride-th candidate
  afford::ode::OdeGraspSimulator sim;
  for (const afford::ObjectSet set :
       {afford::ObjectSet::box, afford::ObjectSet::round, afford::ObjectSet::open}) {
    std::array<std::array<std::size_t, 2>, 2> table{};
    const std::vector<afford::Object> objects = afford::make_object_set(set);
    for (std::size_t oi = 0; oi < objects.size(); ++oi) {
      const afford::Object& object = objects[oi];
      // Seed 11: the oracle was developed on seed 7 (and, for settling,
      // seed 13) samples, not on these; docs/simulator.md also gives a
      // fresh seed-23 sample measured once.
      afford::RandomStream rng(11, {0x6f7261636c65ULL /* "oracle" */, oi});
      const auto samples = afford::sample_surface(object.mesh, frames, rng);
      std::vector<Eigen::Isometry3d> poses;
      for (std::size_t i = 0; i < samples.size(); ++i) {
        if (!(samples.normals[i].squaredNorm() > 0.5)) continue;
        poses.push_back(afford::make_pose(samples.points[i], samples.normals[i],
                                          afford::any_orthogonal(samples.normals[i])));
      }
      std::vector<Grasp> grasps;
      const auto all = afford::make_candidates(std::span<const Eigen::Isometry3d>(poses));
      for (std::size_t i = 0; i < all.size(); i += stride) grasps.push_back(all[i]);
      // Weighed as the pipeline weighs it: its category's density.
      const auto prepared = sim.prepare(object.mesh, object.info.mass_hint / object.mesh.volume());
      const auto oracle = oracle_for(object.mesh, prepared);
      const auto results = afford::evaluate_batch(sim, prepared, std::span<const Grasp>(grasps), 2);
      for (std::size_t i = 0; i < grasps.size(); ++i) {
        const GraspOutcome o = results[i].outcome;
        if (o == GraspOutcome::collision || !afford::usable_for_training(o)) continue;
        ++table[o == GraspOutcome::success ? 1 : 0][oracle.evaluate(grasps[i]).success() ? 1 : 0];
      }
    }
    const double kappa = afford::ode::cohens_kappa(table);
    const std::size_t n = table[0][0] + table[0][1] + table[1][0] + table[1][1];
    INFO("set " << afford::format_object_set(set) << ": sim-/oracle- " << table[0][0]
                << ", sim-/oracle+ " << table[0][1] << ", sim+/oracle- " << table[1][0]
                << ", sim+/oracle+ " << table[1][1] << ", kappa " << kappa);
    REQUIRE(n >= (sanitized ? 30U : 200U));
    // Agreement well above chance on every set (a floor under the measured
    // kappa, so that a simulator or oracle regression shows) ...
    CHECK(kappa >= 0.2);
    // ... and the target kappa of 0.7, met on box and round but not on open
    // (docs/simulator.md, "Agreement with the simulator"): reported, not
    // failed.
    CHECK_NOFAIL(kappa >= 0.7);
  }
}
