// SPDX-License-Identifier: MIT
/// @file
/// OdeGraspSimulator: the grasp simulator of DESIGN.md §8 on the Open
/// Dynamics Engine (0.16, double precision, OPCODE trimesh collider).
/// Models afford::GraspSimulator.
///
/// One grasp, in the gripper frame (DESIGN.md §2, which is the simulation's
/// world frame: the hand is fixed there):
///  1. Pre-check, no dynamics: the open hand (palm + two box fingers) is
///     placed at the grasp pose; if a box penetrates the object's surface
///     deeper than `precheck_tolerance` (ODE dCollide box–trimesh), or a box
///     centre lies inside a closed object (ray parity), the outcome is
///     `collision`.
///  2. Closing: quasi-static placement first (quasi_static_closing): each
///     finger's first touch is found geometrically, the object slid along
///     the closing axis so that both meet it after the same travel, and the
///     fingers start just short of it. Then each finger is a dynamic box on
///     a prismatic joint (ODE slider, to the static palm) driven at
///     `closing_speed` with force limit max_finger_force, until both fingers
///     touch and stall for `stall_steps` steps. A finger that reaches full closure without touching gives
///     `missed`; the time limit with a finger not touching gives `missed`,
///     with both touching but the object still moving `timeout`.
///  3. Hold test: the hand stays fixed (free-floating world, no gravity,
///     paper §5.2); a load of pull_factor·m·g (m = density · volume) acts at
///     the object's centre of mass, so an off-centre grasp feels its torque,
///     along +z, −z, +x, −x, +y, −y of the gripper in turn: ramped up over
///     pull_ramp, held for pull_duration, cross-faded linearly to the next
///     direction over pull_ramp, ramped down after the last — the load never
///     jumps — while the fingers keep squeezing. The object's pose in the
///     hand is compared to its pose after closing at every step: beyond
///     slip_distance_tolerance or slip_angle_tolerance → `slipped` (early
///     exit); a finger without contact for lost_contact_steps steps →
///     `dropped`. Otherwise `success`. Rest exit (rest_exit): a direction's
///     hold ends once the object has been at rest in the hand for
///     rest_steps steps under the full load.
/// Contacts obey Coulomb's law within an inscribed pyramid (see
/// SimulatorParams::friction); at a finger's (or the palm's) edges the
/// contact normal is the object's surface normal (edge_margin).
/// NaN or a speed above max_speed at any step gives `simulation_failure`.
///
/// Determinism: each evaluate() builds fresh bodies and joints in the
/// simulator's own world, the trimesh collider's temporal coherence is off,
/// the default stepper (dWorldStep) uses no random numbers, and trimesh
/// collisions are serialised process-wide (collision_mutex(): Debian's ODE
/// keeps collider caches in globals), so a result depends on (object,
/// grasp, params) only, for any number of simulators in parallel.
/// Thread-safety: one instance per thread (evaluate_batch copies it); a
/// prepared OdeObject is immutable and may be shared by all of them.
/// See docs/simulator.md for the physics choices and measured figures.
#pragma once

#include <ode/ode.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <mutex>
#include <numbers>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "afford/action/grasp.hpp"
#include "afford/action/gripper.hpp"
#include "afford/core/error.hpp"
#include "afford/core/pose.hpp"
#include "afford/geometry/triangle_mesh.hpp"
#include "afford/simulation/grasp_simulator.hpp"
#include "ode_runtime.hpp"

namespace afford::ode {

/// ODE's stepper.
enum class Solver : std::uint8_t {
  /// dWorldStep: the exact ("big matrix", Dantzig LCP) stepper. Deterministic
  /// for any number of simulators in parallel; with a few dozen constraint
  /// rows (3 bodies, ≤ 18 contacts) as cheap as QuickStep and jitter-free.
  step,
  /// dWorldQuickStep: iterative SOR. ODE 0.16 shuffles its constraint rows
  /// with a process-wide random generator, so results depend on what other
  /// threads do: reproducible single-threaded only.
  quick_step,
};

/// Every physical and numerical parameter of the simulator (SI units).
/// The defaults were tuned for hand-sized objects (3–20 cm, 0.02–1 kg); see
/// docs/simulator.md for the reasoning and the measured behaviour.
struct SimulatorParams {
  /// Hand geometry per template (opening, fingers, palm, finger force).
  GripperSet grippers{};
  double density = 500.0;          ///< kg/m³ of the object (mass = density · volume)
  double shell_thickness = 0.003;  ///< m; an open (non-closed) mesh weighs density · area · this
  /// Coulomb μ between fingers/palm and object. Each contact's friction is
  /// limited by a square pyramid *inscribed* in the cone |f_t| ≤ μ·f_n (half
  /// side μ/√2 per axis, limits from the same step's normal force,
  /// dContactApprox1); during the hold test the pyramid is turned so that
  /// its diagonal (where it reaches μ) lies along the tangential part of the
  /// load direction, elsewhere it holds at least μ/√2.
  double friction = 0.8;
  double closing_speed = 0.1;            ///< m/s of each finger while closing
  double gravity_reference = 9.81;       ///< m/s², only to scale the pull force (no gravity acts)
  double pull_factor = 1.5;              ///< safety factor: load = pull_factor · m · g
  double pull_ramp = 0.05;               ///< s, linear ramp of the load from 0 up (and back down)
  double pull_duration = 0.2;            ///< s the full load is held, per direction (6 directions)
  double time_step = 0.005;              ///< s, one dynamics step
  Solver solver = Solver::step;          ///< see Solver (deterministic in parallel: step)
  int solver_iterations = 12;            ///< QuickStep SOR iterations (Solver::quick_step only)
  double erp = 0.2;                      ///< world and contact error reduction parameter
  double cfm = 1e-5;                     ///< world (joint) constraint force mixing
  double contact_erp = 0.2;              ///< contact error reduction (soft contacts)
  double contact_cfm = 1e-3;             ///< contact constraint force mixing: ≈ 0.4 mm per 15 N
  double max_correcting_velocity = 0.2;  ///< m/s, dWorldSetContactMaxCorrectingVel
  double surface_layer = 0.0005;         ///< m, allowed penetration depth (stable resting contacts)
  int max_contacts = 6;  ///< contact points kept per finger/palm–object pair per step
  /// Contact points the collider may report per pair and step (>= max_contacts);
  /// when it reports more than max_contacts, the kept ones are spread over
  /// the contact patch (the first, then farthest-point order), so the
  /// kept points span the patch instead of clustering on the first triangles
  /// the collider happens to visit.
  int collision_contacts = 32;
  double close_time_limit = 0.8;  ///< s, closing gives up after this
  double stall_speed =
      0.02;  ///< m/s, mean finger (and object) speed over the window below which closing has stalled
  int stall_steps = 5;                    ///< the stall window, in steps (< 64)
  double slip_distance_tolerance = 0.01;  ///< m, object displacement in the hand allowed
  double slip_angle_tolerance = 20.0 * std::numbers::pi / 180.0;  ///< rad, rotation allowed
  int lost_contact_steps = 3;          ///< consecutive steps without contact that count as dropped
  double precheck_tolerance = 0.0005;  ///< m, start penetration tolerated as touching
  /// m: a contact point within this distance of two or more faces of a
  /// finger (or palm) box lies on the box's edge; there the contact normal
  /// is the object's surface normal (its triangle's), not the box's.
  double edge_margin = 0.001;
  /// Whether edge contacts take the object's normal (see edge_margin);
  /// false gives ODE's box–trimesh normal (kept for the tests that show the
  /// difference).
  bool object_normals_at_edges = true;
  /// Contacts in an order set by their positions (ranked along a fixed
  /// direction of the gripper frame), the farthest-point thinning starting
  /// from the extreme one: verdicts no longer depend on the order in which
  /// the collider visits the triangles. false: the collider's order (until
  /// ode-grasp-sim-4).
  bool geometric_contact_order = false;
  /// Share of the object's linear and angular velocity removed per step
  /// while the fingers close (ODE body damping; 0: none), ended when the
  /// hold test starts. It stands for the support an object rests on while a
  /// hand closes on it: without it a round or tilted object pushed by the
  /// first finger spins (up to 8 rad/s observed) and where it ends — hence
  /// the verdict — depends chaotically on the pose (docs/simulator.md,
  /// "Label noise").
  double closing_damping = 0.0;
  /// s, the dynamics step while the fingers close (0: time_step); the
  /// stall window keeps its duration (stall_steps · time_step).
  double closing_time_step = 0.0;
  /// Turn a finger contact's friction pyramid along the tangential part of
  /// the finger's squeeze too (where the load has none, e.g. while
  /// closing): a finger pressing on an inclined face gets the full μ
  /// against sliding along it, not μ/√2 (an experiment, off). false: along
  /// the load only (the default).
  bool pyramid_along_squeeze = false;
  /// Hold the object fixed while the fingers close, each on its own, until
  /// both touch; then release it and squeeze as the mirrored pair, keeping
  /// the fingers' offset (a self-centring hand: no finger shoves the object
  /// alone). false: the mirrored pair from the start (ode-grasp-sim-4).
  bool fixed_until_both_touch = false;
  /// Quasi-static closing: before any dynamics, each finger's first touch
  /// is found alone by sweeping its box along its closing direction
  /// (bisection to quasi_static_resolution), g₀ and g₁; the object — free
  /// to slide along the closing axis, as a hand closing slowly on an object
  /// resting on a support pushes it — is moved by (g₁ − g₀)/2 along x, so
  /// that both fingers meet it after the same travel (g₀ + g₁)/2, and the
  /// fingers start approach_margin short of it. No finger shoves the object
  /// alone, so the chaotic one-finger push (docs/simulator.md, "Why labels
  /// flip") disappears. Where the moved object would cut the palm, or a
  /// finger never meets it, the dynamic closing from the free travel is
  /// used. Since ode-grasp-sim-5; false: the dynamic closing from the free
  /// travel (ode-grasp-sim-4).
  bool quasi_static_closing = true;
  /// Force-dependent slip of every contact's friction rows (ODE's
  /// dContactSlip1/2, the friction rows' constraint force mixing; 0: rigid
  /// friction). A rigid friction row per contact and direction makes the
  /// LCP of a hold with a dozen coplanar contacts degenerate: its friction
  /// forces are not unique and the solver jumps between solutions as the
  /// pose changes by a micrometre. A small slip makes them unique (the
  /// object creeps at slip · f, far below the tolerances).
  double friction_slip = 0.0;
  /// Contacts kept per pair as the patch's support points: of the
  /// collider's points, the one farthest along each of 8 directions of the
  /// pad's plane (45° apart; ties: the deeper, then the lower index), each
  /// point once. The kept set then follows the outline of the contact
  /// patch, which moves continuously with the pose, instead of depending
  /// on which point the collider happened to report first. false: the
  /// collider's first and farthest-point order (ode-grasp-sim-4).
  bool support_contacts = false;
  /// Where a contact point lies inside one face of a finger (or the palm) —
  /// within edge_margin of exactly that face, away from its edges — the
  /// contact normal is that face's normal. An object's edge or corner
  /// pressing on a flat pad pushes along the pad's normal, but the
  /// box–trimesh collider reports the normal of whichever separating axis
  /// is shallowest, a triangle's or the box's, and switches between them
  /// under a micrometre of motion (and a faceted curved surface gives a
  /// normal off by up to half a facet angle). Kept when the face's normal
  /// points against the reported one. false: the collider's normal
  /// (ode-grasp-sim-4).
  bool pad_normals = false;
  double quasi_static_resolution = 0.00002;  ///< m, bisection tolerance of g₀, g₁
  /// Verdict on the whole hold (an experiment; 0: off, the first crossing of
  /// a tolerance fails at once). With slip_margin = m > 0 the hold fails
  /// early only beyond (1 + m) × a tolerance; after the ramp down it fails
  /// if the object's final displacement or rotation in the hand exceeds the
  /// tolerance itself. A transient excursion that settles back is held.
  double slip_margin = 0.0;
  /// rad/s (an experiment; 0: off): while both fingers touch the closing
  /// object, finger 1 is driven at turning_closing_speed instead of
  /// closing_speed whenever the object turned faster than this in the step
  /// before, and the closing has not stalled while it turns (a
  /// self-aligning object is squeezed gently while it turns into line with
  /// the pads). Not while one finger touches: the free object keeps its
  /// spin, and slower fingers only catch it later.
  double turning_speed_limit = 0.0;
  double turning_closing_speed = 0.03;  ///< m/s, see turning_speed_limit
  /// Rest exit of the hold test: once the object has been at rest in the
  /// hand under the full load for rest_steps steps (moved less than
  /// rest_distance and turned less than rest_angle over them), the rest of
  /// that direction's hold is skipped (a decided grasp; docs/simulator.md
  /// measures the agreement with the full hold). false: always the full hold.
  bool rest_exit = true;
  int rest_steps = 8;           ///< the rest window, in steps (< 64)
  double rest_distance = 1e-4;  ///< m over the window
  double rest_angle = 1e-3;     ///< rad over the window
  /// Start the fingers where their free travel ends: the largest inward
  /// travel over which neither finger's swept box touches the object
  /// (bisection to sweep_resolution), less approach_margin. false: start
  /// from the open pose.
  bool skip_free_travel = true;
  double approach_margin = 0.001;    ///< m, gap left before the first contact
  double sweep_resolution = 0.0002;  ///< m, bisection tolerance of the free travel
  double max_speed = 20.0;           ///< m/s (or rad/s); faster means the simulation exploded
  /// Force limit of finger 0's mirror drive, as a multiple of max_finger_force
  /// (finger 0 follows finger 1 symmetrically; see the closing step).
  double mirror_force_factor = 3.0;
  /// Fraction of finger 0's lag behind the mirror position corrected per step.
  double mirror_gain = 0.4;

  /// @throws afford::invalid_argument naming the first bad field.
  void validate() const {
    for (const auto& g : grippers.geometry) g.validate();
    const auto pos = [](double v, const char* field) {
      if (!(v > 0.0) || !std::isfinite(v)) {
        throw invalid_argument(std::string("SimulatorParams: field '") + field +
                               "' must be positive and finite, got " + std::to_string(v));
      }
    };
    pos(density, "density");
    pos(shell_thickness, "shell_thickness");
    pos(closing_speed, "closing_speed");
    pos(gravity_reference, "gravity_reference");
    pos(pull_factor, "pull_factor");
    pos(pull_duration, "pull_duration");
    pos(pull_ramp, "pull_ramp");
    pos(edge_margin, "edge_margin");
    pos(rest_distance, "rest_distance");
    pos(rest_angle, "rest_angle");
    pos(approach_margin, "approach_margin");
    pos(sweep_resolution, "sweep_resolution");
    pos(quasi_static_resolution, "quasi_static_resolution");
    pos(turning_closing_speed, "turning_closing_speed");
    if (!(slip_margin >= 0.0) || !std::isfinite(slip_margin) || !(turning_speed_limit >= 0.0) ||
        !std::isfinite(turning_speed_limit)) {
      throw invalid_argument(
          "SimulatorParams: fields 'slip_margin' and 'turning_speed_limit' must be >= 0 and "
          "finite");
    }
    if (rest_steps < 1 || rest_steps >= 64) {
      throw invalid_argument("SimulatorParams: field 'rest_steps' must be in [1, 63]");
    }
    pos(time_step, "time_step");
    pos(erp, "erp");
    pos(cfm, "cfm");
    pos(contact_erp, "contact_erp");
    pos(contact_cfm, "contact_cfm");
    pos(max_correcting_velocity, "max_correcting_velocity");
    pos(close_time_limit, "close_time_limit");
    pos(stall_speed, "stall_speed");
    pos(slip_distance_tolerance, "slip_distance_tolerance");
    pos(slip_angle_tolerance, "slip_angle_tolerance");
    pos(max_speed, "max_speed");
    pos(mirror_force_factor, "mirror_force_factor");
    pos(mirror_gain, "mirror_gain");
    if (!(friction >= 0.0) || !std::isfinite(friction)) {
      throw invalid_argument("SimulatorParams: field 'friction' must be >= 0 and finite");
    }
    if (!(friction_slip >= 0.0) || !std::isfinite(friction_slip)) {
      throw invalid_argument("SimulatorParams: field 'friction_slip' must be >= 0 and finite");
    }
    if (!(closing_time_step >= 0.0) || !(closing_time_step <= time_step)) {
      throw invalid_argument(
          "SimulatorParams: field 'closing_time_step' must be in [0, time_step]");
    }
    if (!(closing_damping >= 0.0) || !(closing_damping < 1.0)) {
      throw invalid_argument("SimulatorParams: field 'closing_damping' must be in [0, 1)");
    }
    if (!(surface_layer >= 0.0) || !(precheck_tolerance >= 0.0)) {
      throw invalid_argument(
          "SimulatorParams: 'surface_layer' and 'precheck_tolerance' must be >= 0");
    }
    if (solver_iterations < 1 || max_contacts < 1 || max_contacts > 64 ||
        collision_contacts < max_contacts || collision_contacts > 256 || stall_steps < 1 ||
        stall_steps >= 64 || lost_contact_steps < 1) {
      throw invalid_argument(
          "SimulatorParams: solver_iterations, max_contacts (<= 64), "
          "stall_steps and lost_contact_steps must be >= 1, and collision_contacts "
          "between max_contacts and 256");
    }
    if (erp > 1.0) throw invalid_argument("SimulatorParams: field 'erp' must be <= 1");
  }
};

/// Version of the simulator's verdicts: bumped whenever a code change can
/// change an outcome, so caches keyed by it (with describe()) stay valid.
inline constexpr std::string_view simulator_version = "ode-grasp-sim-5";

/// Every parameter as "key=value" lines (17 significant digits), in a fixed
/// order, prefixed by simulator_version: the text to hash for cache keys
/// and to record next to written grasps.
inline std::string describe(const SimulatorParams& p) {
  std::string out;
  const auto put = [&out](const char* key, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    out.append(key).append("=").append(buf).append("\n");
  };
  out.append("simulator=").append(simulator_version).append("\n");
  for (const GripperTemplate t : all_gripper_templates) {
    const GripperGeometry& g = p.grippers[t];
    const std::string prefix = std::string(name(t)) + ".";
    put((prefix + "opening").c_str(), g.opening);
    put((prefix + "finger_length").c_str(), g.finger_length);
    put((prefix + "finger_width").c_str(), g.finger_width);
    put((prefix + "finger_thickness").c_str(), g.finger_thickness);
    put((prefix + "palm_width").c_str(), g.palm_width);
    put((prefix + "palm_depth").c_str(), g.palm_depth);
    put((prefix + "palm_thickness").c_str(), g.palm_thickness);
    put((prefix + "finger_mass").c_str(), g.finger_mass);
    put((prefix + "max_finger_force").c_str(), g.max_finger_force);
  }
  put("density", p.density);
  put("shell_thickness", p.shell_thickness);
  put("friction", p.friction);
  put("closing_speed", p.closing_speed);
  put("gravity_reference", p.gravity_reference);
  put("pull_factor", p.pull_factor);
  put("pull_ramp", p.pull_ramp);
  put("pull_duration", p.pull_duration);
  put("time_step", p.time_step);
  put("solver", p.solver == Solver::step ? 0.0 : 1.0);
  put("solver_iterations", p.solver_iterations);
  put("erp", p.erp);
  put("cfm", p.cfm);
  put("contact_erp", p.contact_erp);
  put("contact_cfm", p.contact_cfm);
  put("max_correcting_velocity", p.max_correcting_velocity);
  put("surface_layer", p.surface_layer);
  put("max_contacts", p.max_contacts);
  put("collision_contacts", p.collision_contacts);
  put("close_time_limit", p.close_time_limit);
  put("stall_speed", p.stall_speed);
  put("stall_steps", p.stall_steps);
  put("slip_distance_tolerance", p.slip_distance_tolerance);
  put("slip_angle_tolerance", p.slip_angle_tolerance);
  put("lost_contact_steps", p.lost_contact_steps);
  put("precheck_tolerance", p.precheck_tolerance);
  put("max_speed", p.max_speed);
  put("mirror_force_factor", p.mirror_force_factor);
  put("mirror_gain", p.mirror_gain);
  put("edge_margin", p.edge_margin);
  put("object_normals_at_edges", p.object_normals_at_edges ? 1.0 : 0.0);
  put("geometric_contact_order", p.geometric_contact_order ? 1.0 : 0.0);
  put("closing_damping", p.closing_damping);
  put("closing_time_step", p.closing_time_step);
  put("pyramid_along_squeeze", p.pyramid_along_squeeze ? 1.0 : 0.0);
  put("fixed_until_both_touch", p.fixed_until_both_touch ? 1.0 : 0.0);
  put("quasi_static_closing", p.quasi_static_closing ? 1.0 : 0.0);
  put("quasi_static_resolution", p.quasi_static_resolution);
  put("friction_slip", p.friction_slip);
  put("support_contacts", p.support_contacts ? 1.0 : 0.0);
  put("pad_normals", p.pad_normals ? 1.0 : 0.0);
  put("slip_margin", p.slip_margin);
  put("turning_speed_limit", p.turning_speed_limit);
  put("turning_closing_speed", p.turning_closing_speed);
  put("friction_pyramid_inscribed", 1.0);
  put("rest_exit", p.rest_exit ? 1.0 : 0.0);
  put("rest_steps", p.rest_steps);
  put("rest_distance", p.rest_distance);
  put("rest_angle", p.rest_angle);
  put("skip_free_travel", p.skip_free_travel ? 1.0 : 0.0);
  put("approach_margin", p.approach_margin);
  put("sweep_resolution", p.sweep_resolution);
  return out;
}

/// The hold test and contact model of @p p in words, one "# ..." comment
/// line each (for GRASPS.csv.meta.txt; docs/simulator.md says the same).
inline std::string describe_in_words(const SimulatorParams& p) {
  char buf[1024];
  std::string out;
  std::snprintf(buf, sizeof buf,
                "# mass: the object's density (density.<object> below; default %g kg/m^3) x the "
                "mesh volume (closed mesh: solid; open or non-manifold mesh: a shell of %g m x "
                "its area)\n",
                p.density, p.shell_thickness);
  out += buf;
  std::snprintf(buf, sizeof buf,
                "# hold test: load %g x m x %g m/s^2 at the centre of mass along +z,-z,+x,-x,+y,-y "
                "of the hand in turn: ramped up over %g s, held %g s per direction (ended early "
                "once the object rested in the hand for %d steps: moved < %g m, turned < %g "
                "rad), cross-faded linearly to the next direction over %g s, ramped down over "
                "%g s after the last; no gravity\n",
                p.pull_factor, p.gravity_reference, p.pull_ramp, p.pull_duration, p.rest_steps,
                p.rest_distance, p.rest_angle, p.pull_ramp, p.pull_ramp);
  out += buf;
  if (!p.rest_exit) out += "# (rest exit off: every direction is held in full)\n";
  std::snprintf(buf, sizeof buf,
                "# success iff the object moves at most %g m and turns at most %g rad in the hand "
                "and neither finger loses contact for %d steps of %g s\n",
                p.slip_distance_tolerance, p.slip_angle_tolerance, p.lost_contact_steps,
                p.time_step);
  out += buf;
  std::snprintf(buf, sizeof buf,
                "# friction: Coulomb mu %g, square pyramid inscribed in the cone (mu/sqrt2 per "
                "axis, diagonal along the load), limits from the same step's normal force; "
                "object surface normals at finger edges (margin %g m)\n",
                p.friction, p.edge_margin);
  out += buf;
  return out;
}

/// Mass properties of a solid (or shell) object.
struct MassProperties {
  double mass = 0.0;                                      ///< kg
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();     ///< centre of mass, mesh frame
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Identity();  ///< kg·m² about the centroid, mesh axes
  bool solid = true;  ///< false: shell approximation of an open mesh
};

/// Mass properties of @p mesh with @p density: for a closed, outward mesh the
/// exact polyhedral integrals (signed tetrahedra from the origin); for an
/// open mesh (or non-positive volume) a shell of @p shell_thickness, its
/// centroid area-weighted and its inertia that of a solid box of the
/// bounding box with the same mass. A small isotropic term (radius 1 mm)
/// keeps the inertia positive definite for flat objects.
inline MassProperties compute_mass_properties(const TriangleMesh& mesh, double density,
                                              double shell_thickness, bool closed) {
  MassProperties mp;
  double volume = 0.0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();  // ∫ x xᵀ dV about the origin
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d& a = mesh.vertices[f[0]];
    const Eigen::Vector3d& b = mesh.vertices[f[1]];
    const Eigen::Vector3d& c = mesh.vertices[f[2]];
    const double det = a.dot(b.cross(c));
    volume += det / 6.0;
    first += det / 24.0 * (a + b + c);
    const Eigen::Vector3d s = a + b + c;
    second += det / 120.0 *
              (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
  }
  const double area = mesh.area();
  if (closed && volume > 1e-12) {
    mp.mass = density * volume;
    mp.centroid = first / volume;
    const Eigen::Matrix3d cov = density * (second - volume * mp.centroid * mp.centroid.transpose());
    mp.inertia = cov.trace() * Eigen::Matrix3d::Identity() - cov;
    mp.solid = true;
  } else {
    mp.solid = false;
    mp.mass = density * std::max(area, 1e-8) * shell_thickness;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
      const auto& t = mesh.faces[f];
      c += mesh.face_area(f) / 3.0 *
           (mesh.vertices[t[0]] + mesh.vertices[t[1]] + mesh.vertices[t[2]]);
    }
    mp.centroid = area > 0.0 ? Eigen::Vector3d(c / area) : mesh.bounding_box().center();
    const Eigen::Vector3d e = mesh.bounding_box().sizes();
    mp.inertia = Eigen::Matrix3d::Zero();
    mp.inertia(0, 0) = mp.mass / 12.0 * (e.y() * e.y() + e.z() * e.z());
    mp.inertia(1, 1) = mp.mass / 12.0 * (e.x() * e.x() + e.z() * e.z());
    mp.inertia(2, 2) = mp.mass / 12.0 * (e.x() * e.x() + e.y() * e.y());
  }
  mp.inertia += mp.mass * 1e-6 * Eigen::Matrix3d::Identity();
  mp.inertia = 0.5 * (mp.inertia + mp.inertia.transpose()).eval();
  return mp;
}

namespace detail {

/// The immutable, shareable part of a prepared object.
struct ObjectData {
  std::vector<double> vertices;          ///< x,y,z per vertex, centred on the centroid (ODE layout)
  std::vector<dTriIndex> indices;        ///< 3 per face
  std::vector<Eigen::Vector3d> normals;  ///< outward unit normal per face of `indices`
  TriangleMesh centred;                  ///< the same mesh, for the inside test
  MassProperties mass;                   ///< centroid in the caller's (world) frame
  bool closed = false;                   ///< closed mesh: inside test valid
  Eigen::AlignedBox3d box;               ///< bounds of `centred`
};

/// Ray-parity inside test (valid for closed meshes): counts crossings of the
/// ray p + t·d, t > 0, with a fixed direction chosen off any axis or diagonal.
inline bool point_inside(const ObjectData& o, const Eigen::Vector3d& p) {
  if (!o.box.contains(p)) return false;
  const Eigen::Vector3d d = Eigen::Vector3d(0.5772, 0.6123, 0.5405).normalized();
  int crossings = 0;
  const auto& V = o.centred.vertices;
  for (const auto& f : o.centred.faces) {
    const Eigen::Vector3d e1 = V[f[1]] - V[f[0]];
    const Eigen::Vector3d e2 = V[f[2]] - V[f[0]];
    const Eigen::Vector3d h = d.cross(e2);
    const double det = e1.dot(h);
    if (std::fabs(det) < 1e-15) continue;
    const double inv = 1.0 / det;
    const Eigen::Vector3d s = p - V[f[0]];
    const double u = inv * s.dot(h);
    if (u < 0.0 || u > 1.0) continue;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = inv * d.dot(q);
    if (v < 0.0 || u + v > 1.0) continue;
    if (inv * e2.dot(q) > 0.0) ++crossings;
  }
  return (crossings & 1) != 0;
}

}  // namespace detail

/// An object prepared for simulation (OdeGraspSimulator::object_type):
/// immutable, cheap to copy (shared), safe to read from several threads.
class OdeObject {
 public:
  OdeObject() = default;
  explicit OdeObject(std::shared_ptr<const detail::ObjectData> data) : data_(std::move(data)) {}
  /// Mass properties (centroid in the mesh's frame).
  [[nodiscard]] const MassProperties& mass_properties() const { return data_->mass; }
  /// Whether the mesh was closed (then the pre-check also finds hands inside it).
  [[nodiscard]] bool closed() const { return data_->closed; }
  [[nodiscard]] const detail::ObjectData& data() const { return *data_; }
  [[nodiscard]] const std::shared_ptr<const detail::ObjectData>& shared() const { return data_; }
  [[nodiscard]] bool empty() const { return !data_; }

 private:
  std::shared_ptr<const detail::ObjectData> data_;
};

/// The final state of one simulated grasp, in the world, for visualisation
/// (examples/ode/grasp_scene.hpp).
struct GraspTrace {
  Eigen::Isometry3d T_world_palm = Eigen::Isometry3d::Identity();
  std::array<Eigen::Isometry3d, 2> T_world_finger{Eigen::Isometry3d::Identity(),
                                                  Eigen::Isometry3d::Identity()};
  Eigen::Vector3d palm_half_extents = Eigen::Vector3d::Zero();
  Eigen::Vector3d finger_half_extents = Eigen::Vector3d::Zero();
  /// Maps the object's mesh (its input frame) to where it ended.
  Eigen::Isometry3d T_world_object = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Vector3d> contacts;  ///< contact points of the last step
};

/// The ODE grasp simulator (see the file comment for the procedure).
class OdeGraspSimulator {
 public:
  using object_type = OdeObject;

  /// @throws afford::invalid_argument for invalid parameters.
  explicit OdeGraspSimulator(SimulatorParams params = {}) : params_(std::move(params)) {
    params_.validate();
    ensure_ode_thread();
    create_world();
  }
  /// A new, independent simulator with the same parameters (own ODE world).
  OdeGraspSimulator(const OdeGraspSimulator& other) : OdeGraspSimulator(other.params_) {}
  OdeGraspSimulator& operator=(const OdeGraspSimulator& other) {
    if (this != &other) {
      destroy_world();
      params_ = other.params_;
      create_world();
    }
    return *this;
  }
  ~OdeGraspSimulator() { destroy_world(); }

  [[nodiscard]] const SimulatorParams& params() const { return params_; }

  /// Prepares @p mesh (in the world frame the grasps refer to): validates it,
  /// computes its mass properties and the collision arrays.
  /// @throws afford::invalid_argument for an empty or non-finite mesh, or one
  ///         with more than 2^31 faces.
  [[nodiscard]] OdeObject prepare(const TriangleMesh& mesh) const {
    return prepare(mesh, params_.density);
  }
  /// prepare() with an object-specific @p density (kg/m³), e.g. a category's.
  [[nodiscard]] OdeObject prepare(const TriangleMesh& mesh, double density) const {
    if (!(density > 0.0) || !std::isfinite(density)) {
      throw invalid_argument("OdeGraspSimulator::prepare: density must be positive and finite");
    }
    const MeshReport report = validate(mesh, "simulated object");
    auto data = std::make_shared<detail::ObjectData>();
    data->closed = report.closed();
    data->mass = compute_mass_properties(mesh, density, params_.shell_thickness, data->closed);
    data->centred = mesh;
    for (auto& v : data->centred.vertices) v -= data->mass.centroid;
    data->box = data->centred.bounding_box();
    data->vertices.reserve(3 * mesh.vertices.size());
    for (const auto& v : data->centred.vertices) {
      data->vertices.insert(data->vertices.end(), {v.x(), v.y(), v.z()});
    }
    data->indices.reserve(3 * mesh.faces.size());
    for (std::size_t fi = 0; fi < mesh.faces.size(); ++fi) {
      if (!(mesh.face_area(fi) > 0.0)) continue;  // degenerate faces only disturb the collider
      const auto& f = mesh.faces[fi];
      data->indices.insert(data->indices.end(), {f[0], f[1], f[2]});
      data->normals.push_back(mesh.face_normal(fi));
    }
    if (data->indices.empty() || data->indices.size() > 0x7fffffffU) {
      throw invalid_argument("simulated object: no usable (non-degenerate) faces");
    }
    return OdeObject(std::move(data));
  }

  /// Simulates @p grasp on @p object (see the file comment).
  GraspResult evaluate(const OdeObject& object, const Grasp& grasp) {
    return evaluate(object, grasp, nullptr);
  }

  /// As evaluate(object, grasp), also filling @p trace (if not null) with the
  /// final poses and contacts.
  GraspResult evaluate(const OdeObject& object, const Grasp& grasp, GraspTrace* trace) {
    if (object.empty()) throw invalid_argument("OdeGraspSimulator::evaluate: empty object");
    ensure_ode_thread();
    use_object(object);
    const std::uint64_t lcp_before = detail::thread_lcp_failures();
    GraspResult result = run(object.data(), grasp);
    last_lcp_failures_ = detail::thread_lcp_failures() - lcp_before;
    if (last_lcp_failures_ > 0) lcp_failure_tally().grasps.fetch_add(1, std::memory_order_relaxed);
    if (trace != nullptr) fill_trace(object.data(), grasp, *trace);
    teardown();
    return result;
  }

  /// Steps of the last evaluate() whose LCP solve failed silently (see
  /// LcpFailureTally; process-wide sums: lcp_failure_tally()).
  [[nodiscard]] std::uint64_t last_lcp_failures() const { return last_lcp_failures_; }

 private:
  // ---- ODE resources ------------------------------------------------------
  void create_world() {
    world_ = dWorldCreate();
    // ODE's default stepping threading implementation is shared by all worlds
    // and breaks when worlds step in parallel: give each world its own.
    threading_ = dThreadingAllocateSelfThreadedImplementation();
    dWorldSetStepThreadingImplementation(world_, dThreadingImplementationGetFunctions(threading_),
                                         threading_);
    dWorldSetStepIslandsProcessingMaxThreadCount(world_, 1);
    dWorldSetGravity(world_, 0, 0, 0);
    dWorldSetERP(world_, params_.erp);
    dWorldSetCFM(world_, params_.cfm);
    dWorldSetQuickStepNumIterations(world_, params_.solver_iterations);
    dWorldSetContactMaxCorrectingVel(world_, params_.max_correcting_velocity);
    dWorldSetContactSurfaceLayer(world_, params_.surface_layer);
    dWorldSetAutoDisableFlag(world_, 0);
    contact_group_ = dJointGroupCreate(0);
    palm_geom_ = dCreateBox(nullptr, 0.01, 0.01, 0.01);
    for (auto& g : finger_geom_) g = dCreateBox(nullptr, 0.01, 0.01, 0.01);
    contacts_.resize(static_cast<std::size_t>(params_.collision_contacts));
  }
  void destroy_world() {
    teardown();
    release_object();
    if (palm_geom_ != nullptr) dGeomDestroy(palm_geom_);
    for (auto& g : finger_geom_) {
      if (g != nullptr) dGeomDestroy(g);
      g = nullptr;
    }
    palm_geom_ = nullptr;
    if (contact_group_ != nullptr) dJointGroupDestroy(contact_group_);
    contact_group_ = nullptr;
    if (world_ != nullptr) {
      dWorldSetStepThreadingImplementation(world_, nullptr, nullptr);
      dWorldDestroy(world_);
    }
    world_ = nullptr;
    if (threading_ != nullptr) dThreadingFreeImplementation(threading_);
    threading_ = nullptr;
  }
  void release_object() {
    const std::lock_guard<std::mutex> lock(collision_mutex());
    release_object_locked();
  }
  void release_object_locked() {
    if (object_geom_ != nullptr) dGeomDestroy(object_geom_);
    if (trimesh_data_ != nullptr) dGeomTriMeshDataDestroy(trimesh_data_);
    object_geom_ = nullptr;
    trimesh_data_ = nullptr;
    cached_.reset();
  }
  /// Builds (once per object and simulator) the ODE trimesh of @p object.
  void use_object(const OdeObject& object) {
    if (cached_ == object.shared()) return;
    const std::lock_guard<std::mutex> lock(collision_mutex());
    release_object_locked();
    const auto& d = object.data();
    trimesh_data_ = dGeomTriMeshDataCreate();
    dGeomTriMeshDataBuildDouble(trimesh_data_, d.vertices.data(), 3 * sizeof(double),
                                static_cast<int>(d.vertices.size() / 3), d.indices.data(),
                                static_cast<int>(d.indices.size()), 3 * sizeof(dTriIndex));
    object_geom_ = dCreateTriMesh(nullptr, trimesh_data_, nullptr, nullptr, nullptr);
    dGeomTriMeshEnableTC(object_geom_, dBoxClass, 0);
    cached_ = object.shared();
  }
  void teardown() {
    if (contact_group_ != nullptr) dJointGroupEmpty(contact_group_);
    for (auto& j : slider_) {
      if (j != nullptr) dJointDestroy(j);
      j = nullptr;
    }
    for (std::size_t i = 0; i < 2; ++i) {
      if (finger_body_[i] != nullptr) {
        dGeomSetBody(finger_geom_[i], nullptr);
        dBodyDestroy(finger_body_[i]);
        finger_body_[i] = nullptr;
      }
    }
    if (object_body_ != nullptr) {
      if (object_geom_ != nullptr) dGeomSetBody(object_geom_, nullptr);
      dBodyDestroy(object_body_);
      object_body_ = nullptr;
    }
  }

  // ---- one grasp ---------------------------------------------------------------
  static void set_rotation(dBodyID b, const Eigen::Matrix3d& R) {
    dMatrix3 m;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) m[4 * r + c] = R(r, c);
      m[4 * r + 3] = 0.0;
    }
    dBodySetRotation(b, m);
  }
  static void set_rotation(dGeomID g, const Eigen::Matrix3d& R) {
    dMatrix3 m;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) m[4 * r + c] = R(r, c);
      m[4 * r + 3] = 0.0;
    }
    dGeomSetRotation(g, m);
  }
  static Eigen::Vector3d position(dBodyID b) {
    const dReal* p = dBodyGetPosition(b);
    return {p[0], p[1], p[2]};
  }
  static Eigen::Quaterniond orientation(dBodyID b) {
    const dReal* q = dBodyGetQuaternion(b);
    return {q[0], q[1], q[2], q[3]};
  }

  /// The contacts between @p g and the object, in contacts_[0, n): the
  /// collider's points thinned to max_contacts by spread_contacts(); @p
  /// max_depth (if not null) is raised to the deepest *reported* point.
  int touching(dGeomID g, double* max_depth) {
    int n = 0;
    {  // only the collider itself is serialised (see collision_mutex())
      const std::lock_guard<std::mutex> lock(collision_mutex());
      // Cheap AABB rejection first: the palm is usually far from the object.
      dReal a[6];
      dReal b[6];
      dGeomGetAABB(g, a);
      dGeomGetAABB(object_geom_, b);
      if (a[0] > b[1] || b[0] > a[1] || a[2] > b[3] || b[2] > a[3] || a[4] > b[5] || b[4] > a[5]) {
        return 0;
      }
      n = dCollide(g, object_geom_, params_.collision_contacts, &contacts_[0].geom,
                   static_cast<int>(sizeof(dContact)));
    }
    if (max_depth != nullptr) {  // the pre-check sees every reported contact
      for (int k = 0; k < n; ++k) {
        *max_depth = std::max(*max_depth, contacts_[static_cast<std::size_t>(k)].geom.depth);
      }
    }
    if (params_.support_contacts) return support_points(g, n);
    if (n > params_.max_contacts) n = spread_contacts(n);
    if (params_.geometric_contact_order) order_contacts(n);
    return n;
  }

  /// Keeps, of contacts_[0, @p n) between the hand box @p g and the object,
  /// the support points of the patch in @p g's pad plane (see
  /// SimulatorParams::support_contacts), moved to the front in direction
  /// order; returns their count (at most 8).
  int support_points(dGeomID g, int n) {
    if (n <= 1) return n;
    const Eigen::Matrix3d R = geom_pose(g).linear();
    // The pad's plane: a finger's local y, z (it closes along x); the palm's x, y.
    const Eigen::Vector3d a = g == palm_geom_ ? R.col(0) : R.col(1);
    const Eigen::Vector3d b = g == palm_geom_ ? R.col(1) : R.col(2);
    std::array<int, 8> pick{};
    int kept = 0;
    for (int d = 0; d < 8; ++d) {
      const double angle = d * std::numbers::pi / 4.0;
      const Eigen::Vector3d dir = std::cos(angle) * a + std::sin(angle) * b;
      int best = 0;
      double best_s = -1e300;
      for (int k = 0; k < n; ++k) {
        const dContactGeom& c = contacts_[static_cast<std::size_t>(k)].geom;
        const double sk = dir.dot(Eigen::Vector3d(c.pos[0], c.pos[1], c.pos[2]));
        const dContactGeom& cb = contacts_[static_cast<std::size_t>(best)].geom;
        if (sk > best_s || (sk == best_s && c.depth > cb.depth)) {
          best = k;
          best_s = sk;
        }
      }
      if (std::find(pick.begin(), pick.begin() + kept, best) == pick.begin() + kept) {
        pick[static_cast<std::size_t>(kept++)] = best;
      }
    }
    std::array<dContact, 8> chosen{};
    for (int k = 0; k < kept; ++k) {
      chosen[static_cast<std::size_t>(k)] =
          contacts_[static_cast<std::size_t>(pick[static_cast<std::size_t>(k)])];
    }
    std::copy(chosen.begin(), chosen.begin() + kept, contacts_.begin());
    return kept;
  }

  /// A fixed direction in the gripper frame, off every axis and diagonal:
  /// contacts are ranked by their position along it.
  static double contact_rank(const dContact& c) {
    return 0.1790 * c.geom.pos[0] + 0.7812 * c.geom.pos[1] + 0.5981 * c.geom.pos[2];
  }

  /// Sorts contacts_[0, n) by contact_rank(): the constraint rows reach the
  /// LCP in an order set by where the points lie, not by the order in which
  /// the collider visits the triangles (which a 1 µm change of the pose can
  /// reshuffle; with redundant contacts the LCP's answer depends on it).
  void order_contacts(int n) {
    std::sort(contacts_.begin(), contacts_.begin() + n, [](const dContact& a, const dContact& b) {
      return contact_rank(a) < contact_rank(b);
    });
  }

  /// Whether @p point (gripper frame) lies on an edge or corner of the box
  /// geom @p g: within edge_margin of two or more of its faces.
  bool on_box_edge(dGeomID g, const Eigen::Vector3d& point) const {
    dVector3 half;
    dGeomBoxGetLengths(g, half);
    const Eigen::Isometry3d T = geom_pose(g);
    const Eigen::Vector3d local = T.linear().transpose() * (point - T.translation());
    int near = 0;
    for (int k = 0; k < 3; ++k) {
      near += std::fabs(local[k]) > 0.5 * half[k] - params_.edge_margin ? 1 : 0;
    }
    return near >= 2;
  }

  /// Replaces the normal of contact @p c between the hand box @p g and the
  /// object by the normal of @p g's face when the point lies inside exactly
  /// one face (see SimulatorParams::pad_normals); returns whether it did.
  bool pad_normal(dGeomID g, dContactGeom& c) const {
    dVector3 full;
    dGeomBoxGetLengths(g, full);
    const Eigen::Isometry3d T = geom_pose(g);
    const Eigen::Vector3d point(c.pos[0], c.pos[1], c.pos[2]);
    const Eigen::Vector3d local = T.linear().transpose() * (point - T.translation());
    int near = 0;
    int axis = 0;
    for (int k = 0; k < 3; ++k) {
      if (std::fabs(local[k]) > 0.5 * full[k] - params_.edge_margin) {
        ++near;
        axis = k;
      }
    }
    if (near != 1) return false;
    // The face's outward normal; ODE's points into g1, i.e. against it when g1 is the hand.
    Eigen::Vector3d n = (local[axis] > 0.0 ? 1.0 : -1.0) * T.linear().col(axis);
    if (c.g1 == g) n = -n;
    const Eigen::Vector3d reported(c.normal[0], c.normal[1], c.normal[2]);
    if (!(n.dot(reported) > 0.0)) return false;
    for (int k = 0; k < 3; ++k) c.normal[k] = n[k];
    return true;
  }

  /// Replaces the normal of contact @p c between the hand box @p g and the
  /// object by the object's outward surface normal (its triangle's, turned
  /// with the object) when the point lies on an edge of the box: there the
  /// collider may report the box's own face normal, which makes a tilted
  /// face look square to the finger. Kept when the triangle faces away
  /// from the reported normal (a triangle of a thin wall's far side).
  void object_normal(dGeomID g, dContactGeom& c) const {
    const int tri = c.g2 == object_geom_ ? c.side2 : c.side1;
    if (tri < 0 || static_cast<std::size_t>(tri) >= cached_->normals.size()) return;
    const Eigen::Vector3d point(c.pos[0], c.pos[1], c.pos[2]);
    if (!on_box_edge(g, point)) return;
    const Eigen::Matrix3d R = geom_pose(object_geom_).linear();
    Eigen::Vector3d n = R * cached_->normals[static_cast<std::size_t>(tri)];
    // ODE's normal points from g2 into g1 (moving g1 along it separates).
    if (c.g2 != object_geom_) n = -n;
    const Eigen::Vector3d reported(c.normal[0], c.normal[1], c.normal[2]);
    if (!(n.dot(reported) > 0.0)) return;
    for (int k = 0; k < 3; ++k) c.normal[k] = n[k];
  }

  /// Creates contact joints between @p g and the object (unless
  /// @p make_joints is false: the pre-check); returns their count.
  /// @p load is the hold-test load (N, zero while closing), @p squeeze the
  /// force with which @p g pushes the object (a finger's grip force along
  /// its closing direction; zero for the palm). Each contact's inscribed
  /// friction pyramid is turned so that its diagonal — where it reaches the
  /// full μ — lies along the tangential force the contact must carry: that
  /// of the load where the load has one (plus the squeeze's), else that of
  /// the squeeze (a finger pressing on a face inclined to it), else ODE's
  /// default axes (see friction).
  int collide(dGeomID g, bool make_joints, double* max_depth = nullptr,
              const Eigen::Vector3d& load = Eigen::Vector3d::Zero(),
              const Eigen::Vector3d& squeeze = Eigen::Vector3d::Zero()) {
    const int n = touching(g, max_depth);
    if (!make_joints) return n;
    const double mu_axis = params_.friction / std::numbers::sqrt2;
    const double load_norm = load.norm();
    const double squeeze_norm = params_.pyramid_along_squeeze ? squeeze.norm() : 0.0;
    for (int k = 0; k < n; ++k) {
      dContact& c = contacts_[static_cast<std::size_t>(k)];
      if (!(params_.pad_normals && pad_normal(g, c.geom)) && params_.object_normals_at_edges) {
        object_normal(g, c.geom);
      }
      c.surface.mode = dContactApprox1 | dContactSoftERP | dContactSoftCFM;
      c.surface.mu = mu_axis;
      c.surface.soft_erp = params_.contact_erp;
      c.surface.soft_cfm = params_.contact_cfm;
      if (params_.friction_slip > 0.0) {
        c.surface.mode |= dContactSlip1 | dContactSlip2;
        c.surface.slip1 = params_.friction_slip;
        c.surface.slip2 = params_.friction_slip;
      }
      const Eigen::Vector3d normal(c.geom.normal[0], c.geom.normal[1], c.geom.normal[2]);
      const auto tangential = [&normal](const Eigen::Vector3d& v) -> Eigen::Vector3d {
        return v - v.dot(normal) * normal;
      };
      // The load's direction u, exactly as ode-grasp-sim-4 computed it.
      const Eigen::Vector3d u =
          load_norm > 0.0 ? Eigen::Vector3d(load.normalized()) : Eigen::Vector3d::Zero();
      const Eigen::Vector3d t_load = tangential(u);
      Eigen::Vector3d t = Eigen::Vector3d::Zero();
      if (load_norm > 0.0 && t_load.norm() > 0.2 * u.norm()) {
        t = t_load;
        if (squeeze_norm > 0.0) {  // the fingers share the load; plus the squeeze
          const Eigen::Vector3d both = 0.5 * load_norm * t_load + tangential(squeeze);
          if (both.squaredNorm() > 0.0) t = both;
        }
      } else if (squeeze_norm > 0.0 && tangential(squeeze).norm() > 0.2 * squeeze_norm) {
        t = tangential(squeeze);
      }
      if (t.squaredNorm() > 0.0) {
        t.normalize();
        const Eigen::Vector3d f = (t + normal.cross(t)) / std::numbers::sqrt2;
        c.surface.mode |= dContactFDir1;
        for (int i = 0; i < 3; ++i) c.fdir1[i] = f[i];
      }
      const dJointID j = dJointCreateContact(world_, contact_group_, &c);
      dJointAttach(j, dGeomGetBody(c.geom.g1), dGeomGetBody(c.geom.g2));
    }
    return n;
  }

  /// Keeps max_contacts of the first @p n contacts, moved to the front: the
  /// collider's first, then repeatedly the one farthest from those kept
  /// (ties: the lower index), so the kept points span the contact patch.
  /// Deterministic. (Starting from the deepest instead picks, on a thin wall,
  /// a contact of the wall's far side and kicks the object away.)
  int spread_contacts(int n) {
    const auto m = static_cast<std::size_t>(params_.max_contacts);
    const auto count = static_cast<std::size_t>(n);
    const auto pos = [this](std::size_t k) {
      const dReal* p = contacts_[k].geom.pos;
      return Eigen::Vector3d(p[0], p[1], p[2]);
    };
    if (params_.geometric_contact_order) {  // start from an extreme point, not the collider's first
      std::size_t first = 0;
      for (std::size_t k = 1; k < count; ++k) {
        if (contact_rank(contacts_[k]) < contact_rank(contacts_[first])) first = k;
      }
      std::swap(contacts_[0], contacts_[first]);
    }
    std::array<double, 256> gap{};  // squared distance to the nearest kept point
    for (std::size_t k = 1; k < count; ++k) gap[k] = (pos(k) - pos(0)).squaredNorm();
    for (std::size_t kept = 1; kept < m; ++kept) {
      std::size_t best = kept;
      for (std::size_t k = kept + 1; k < count; ++k) {
        if (gap[k] > gap[best]) best = k;
      }
      std::swap(contacts_[kept], contacts_[best]);
      std::swap(gap[kept], gap[best]);
      for (std::size_t k = kept + 1; k < count; ++k) {
        gap[k] = std::min(gap[k], (pos(k) - pos(kept)).squaredNorm());
      }
    }
    return params_.max_contacts;
  }

  /// Whether the box geom @p g, set to the volume finger @p i sweeps over
  /// an inward travel @p t from its open pose at @p centre, touches the
  /// object (the caller holds collision_mutex()).
  bool swept_touches(dGeomID g, std::size_t i, const Eigen::Vector3d& centre, double t) {
    const GripperGeometry& hand = params_.grippers[current_];
    dGeomBoxSetLengths(g, hand.finger_thickness + t, hand.finger_width, hand.finger_length);
    const double in = i == 0 ? 0.5 * t : -0.5 * t;
    dGeomSetPosition(g, centre.x() + in, centre.y(), centre.z());
    dContactGeom c;
    return dCollide(g, object_geom_, 1, &c, static_cast<int>(sizeof(dContactGeom))) > 0;
  }

  /// The largest inward travel t ≤ @p travel − approach_margin (to
  /// sweep_resolution, by bisection) over which neither finger's swept
  /// volume touches the object, less approach_margin; 0 when that is
  /// negative. The finger geoms are restored to their open poses.
  double free_travel(const std::array<Eigen::Vector3d, 2>& centre, double travel) {
    const GripperGeometry& hand = params_.grippers[current_];
    const std::lock_guard<std::mutex> lock(collision_mutex());
    const auto touches = [&](double t) {
      return swept_touches(finger_geom_[0], 0, centre[0], t) ||
             swept_touches(finger_geom_[1], 1, centre[1], t);
    };
    double lo = 0.0;
    double hi = travel - params_.approach_margin;
    if (hi > 0.0 && touches(hi)) {
      while (hi - lo > params_.sweep_resolution) {
        const double mid = 0.5 * (lo + hi);
        (touches(mid) ? hi : lo) = mid;
      }
    } else if (hi > 0.0) {
      lo = hi;
    }
    for (std::size_t i = 0; i < 2; ++i) {
      dGeomBoxSetLengths(finger_geom_[i], hand.finger_thickness, hand.finger_width,
                         hand.finger_length);
      dGeomSetPosition(finger_geom_[i], centre[i].x(), centre[i].y(), centre[i].z());
    }
    return std::max(0.0, lo - params_.approach_margin);
  }

  /// The inward travel of finger @p i alone at which its swept box first
  /// touches the object (bisection to quasi_static_resolution), searched
  /// over [0, @p range]; a negative value when it touches nothing there.
  /// The finger geom is restored to its open pose.
  double first_touch(std::size_t i, const Eigen::Vector3d& centre, double range) {
    const GripperGeometry& hand = params_.grippers[current_];
    const std::lock_guard<std::mutex> lock(collision_mutex());
    double lo = 0.0;
    double hi = range;
    double found = -1.0;
    if (swept_touches(finger_geom_[i], i, centre, 0.0)) {
      found = 0.0;
    } else if (swept_touches(finger_geom_[i], i, centre, hi)) {
      while (hi - lo > params_.quasi_static_resolution) {
        const double mid = 0.5 * (lo + hi);
        (swept_touches(finger_geom_[i], i, centre, mid) ? hi : lo) = mid;
      }
      found = lo;
    }
    dGeomBoxSetLengths(finger_geom_[i], hand.finger_thickness, hand.finger_width,
                       hand.finger_length);
    dGeomSetPosition(finger_geom_[i], centre.x(), centre.y(), centre.z());
    return found;
  }

  /// Quasi-static closing (SimulatorParams::quasi_static_closing): moves
  /// @p object_position (and the object geom) along x so that both fingers
  /// meet the object after the same travel, and returns the fingers' start
  /// travel (approach_margin short of it); nothing when the fingers would
  /// meet first, a finger meets nothing, or the moved object cuts the palm
  /// (then the object is left where it was).
  std::optional<double> quasi_static_start(const std::array<Eigen::Vector3d, 2>& centre,
                                           double travel, Eigen::Vector3d& object_position) {
    // A finger alone may travel up to the other's open pose (the object
    // slides); the pair meets after `travel` each.
    const double range = 2.0 * travel;
    const double g0 = first_touch(0, centre[0], range);
    const double g1 = first_touch(1, centre[1], range);
    if (g0 < 0.0 || g1 < 0.0) return std::nullopt;
    const double common = 0.5 * (g0 + g1);
    if (common > travel - params_.approach_margin) return std::nullopt;
    const Eigen::Vector3d moved = object_position + Eigen::Vector3d(0.5 * (g1 - g0), 0.0, 0.0);
    dGeomSetPosition(object_geom_, moved.x(), moved.y(), moved.z());
    double palm_depth = 0.0;
    collide(palm_geom_, false, &palm_depth);
    if (palm_depth > params_.precheck_tolerance) {
      dGeomSetPosition(object_geom_, object_position.x(), object_position.y(), object_position.z());
      return std::nullopt;
    }
    object_position = moved;
    return std::max(0.0, common - params_.approach_margin);
  }

  struct StepState {
    std::array<int, 2> finger_contacts{0, 0};
    bool failed = false;
  };

  /// Collides, steps once, checks for NaN / explosion.
  StepState step(const Eigen::Vector3d& pull_force) {
    StepState s;
    dJointGroupEmpty(contact_group_);
    // Mirror drive of finger 0: a proportional controller on its lag behind
    // finger 1's position, with the closing speed fed forward while finger 1
    // moves freely (feeding finger 1's measured rate forward instead makes
    // the squeeze oscillate).
    const double drive = finger_speed();
    if (closing_ && params_.turning_speed_limit > 0.0) {
      dJointSetSliderParam(slider_[1], dParamVel, drive);
    }
    if (approach_) {  // fixed_until_both_touch: finger 0 closes on its own
      dJointSetSliderParam(slider_[0], dParamVel, params_.closing_speed);
    } else {
      const double lag = dJointGetSliderPosition(slider_[1]) - dJointGetSliderPosition(slider_[0]) -
                         mirror_offset_;
      const double feed = last_contacts_[1] == 0 ? drive : 0.0;
      const double correction =
          std::clamp(params_.mirror_gain * lag / dt_, -2.0 * params_.closing_speed,
                     2.0 * params_.closing_speed);
      dJointSetSliderParam(slider_[0], dParamVel, feed + correction);
    }
    {
      const double grip = params_.grippers[current_].max_finger_force;
      for (std::size_t i = 0; i < 2; ++i) {
        const Eigen::Vector3d squeeze(i == 0 ? grip : -grip, 0.0, 0.0);  // finger 0 at −x
        s.finger_contacts[i] = collide(finger_geom_[i], true, nullptr, pull_force, squeeze);
      }
      collide(palm_geom_, true, nullptr, pull_force);
    }
    last_contacts_ = s.finger_contacts;
    if (pull_force.squaredNorm() > 0.0) {
      dBodyAddForce(object_body_, pull_force.x(), pull_force.y(), pull_force.z());
    }
    if (params_.solver == Solver::quick_step) {
      // QuickStep reorders constraint rows with ODE's process-wide random
      // generator: reseeding makes a single-threaded run reproducible, but
      // parallel simulators race on that generator (see docs/simulator.md).
      dRandSetSeed(0);
      dWorldQuickStep(world_, dt_);
    } else {
      dWorldStep(world_, dt_);
    }
    ++steps_;
    simulated_ += dt_;
    const dReal* v = dBodyGetLinearVel(object_body_);
    const dReal* w = dBodyGetAngularVel(object_body_);
    const dReal* p = dBodyGetPosition(object_body_);
    const double speed = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    const double spin = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    if (!std::isfinite(speed) || !std::isfinite(spin) || !std::isfinite(p[0] + p[1] + p[2]) ||
        speed > params_.max_speed || spin > 50.0 * params_.max_speed) {
      s.failed = true;
    }
    return s;
  }

  /// Finger 1's closing speed this step: turning_closing_speed while the
  /// closing object turns faster than turning_speed_limit, else closing_speed.
  [[nodiscard]] double finger_speed() const {
    return turning() ? params_.turning_closing_speed : params_.closing_speed;
  }

  /// Whether the closing object turns faster than turning_speed_limit (never
  /// when that is 0): the closing has not come to rest while it does.
  [[nodiscard]] bool turning() const {
    if (!closing_ || !(params_.turning_speed_limit > 0.0)) return false;
    if (last_contacts_[0] == 0 || last_contacts_[1] == 0) return false;  // the squeeze only
    const dReal* w = dBodyGetAngularVel(object_body_);
    return w[0] * w[0] + w[1] * w[1] + w[2] * w[2] >
           params_.turning_speed_limit * params_.turning_speed_limit;
  }

  static GraspResult make_result(GraspOutcome o, const char* reason) {
    GraspResult r;
    r.outcome = o;
    r.reason = reason;
    return r;
  }

  GraspResult run(const detail::ObjectData& obj, const Grasp& grasp) {
    closing_ = false;
    steps_ = 0;
    simulated_ = 0.0;
    dt_ = params_.time_step;
    last_contacts_ = {0, 0};
    const GripperGeometry& g = params_.grippers[grasp.gripper];
    current_ = grasp.gripper;
    const Eigen::Isometry3d T_gripper_world = rigid_inverse(grasp.T_world_gripper);
    if (!grasp.T_world_gripper.matrix().allFinite()) {
      return make_result(GraspOutcome::simulation_failure, "non_finite_pose");
    }
    const Eigen::Matrix3d& R = grasp.T_world_gripper.linear();
    if (!((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-6) ||
        !(R.determinant() > 0.0)) {
      throw invalid_argument(
          "OdeGraspSimulator::evaluate: the grasp pose's rotation is not a "
          "proper orthonormal matrix");
    }
    // Hand geometry in the gripper frame.
    const Eigen::Vector3d palm_centre(0.0, 0.0, -g.finger_length - 0.5 * g.palm_thickness);
    dGeomBoxSetLengths(palm_geom_, g.palm_width, g.palm_depth, g.palm_thickness);
    dGeomSetPosition(palm_geom_, palm_centre.x(), palm_centre.y(), palm_centre.z());
    set_rotation(palm_geom_, Eigen::Matrix3d::Identity());
    std::array<Eigen::Vector3d, 2> finger_centre;
    for (std::size_t i = 0; i < 2; ++i) {
      const double side = i == 0 ? -1.0 : 1.0;
      finger_centre[i] = Eigen::Vector3d(side * (0.5 * g.opening + 0.5 * g.finger_thickness), 0.0,
                                         -0.5 * g.finger_length);
      dGeomBoxSetLengths(finger_geom_[i], g.finger_thickness, g.finger_width, g.finger_length);
      dGeomSetPosition(finger_geom_[i], finger_centre[i].x(), finger_centre[i].y(),
                       finger_centre[i].z());
      set_rotation(finger_geom_[i], Eigen::Matrix3d::Identity());
    }
    // Object pose in the gripper frame: the centred mesh keeps world axes.
    Eigen::Vector3d object_position = T_gripper_world * obj.mass.centroid;
    const Eigen::Matrix3d object_rotation = T_gripper_world.linear();
    dGeomSetPosition(object_geom_, object_position.x(), object_position.y(), object_position.z());
    set_rotation(object_geom_, object_rotation);

    // 1. Pre-check.
    double depth = 0.0;
    double palm_depth = 0.0;
    {
      for (std::size_t i = 0; i < 2; ++i) collide(finger_geom_[i], false, &depth);
      if (!(depth > params_.precheck_tolerance)) collide(palm_geom_, false, &palm_depth);
    }
    if (depth > params_.precheck_tolerance) {
      return make_result(GraspOutcome::collision, "finger_penetration");
    }
    if (palm_depth > params_.precheck_tolerance) {
      return make_result(GraspOutcome::collision, "palm_penetration");
    }
    if (obj.closed) {
      // Box centres in the object's centred frame.
      const Eigen::Matrix3d Rt = object_rotation.transpose();
      const auto inside = [&](const Eigen::Vector3d& c) {
        return detail::point_inside(obj, Rt * (c - object_position));
      };
      if (inside(finger_centre[0]) || inside(finger_centre[1]) || inside(palm_centre)) {
        return make_result(GraspOutcome::collision, "hand_inside_object");
      }
    }

    // Full closure: the fingers stop 0.2 mm short of each other.
    const double travel = 0.5 * g.opening - 0.0001;
    // Quasi-static closing: the object slid to where both fingers meet it.
    std::optional<double> quasi_start;
    if (params_.quasi_static_closing) {
      quasi_start = quasi_static_start(finger_centre, travel, object_position);
    }

    // 2. Bodies and joints.
    object_body_ = dBodyCreate(world_);
    dMass m;
    const Eigen::Matrix3d& I = obj.mass.inertia;
    dMassSetParameters(&m, obj.mass.mass, 0, 0, 0, I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2),
                       I(1, 2));
    dBodySetMass(object_body_, &m);
    dBodySetPosition(object_body_, object_position.x(), object_position.y(), object_position.z());
    set_rotation(object_body_, object_rotation);
    dGeomSetBody(object_geom_, object_body_);
    if (params_.closing_damping > 0.0) {
      dBodySetLinearDamping(object_body_, params_.closing_damping);
      dBodySetAngularDamping(object_body_, params_.closing_damping);
    }
    // The fingers start where their free travel ends (less approach_margin):
    // moving through free space nothing touches the object, so this only
    // skips steps in which nothing happens.
    const double start = quasi_start                ? *quasi_start
                         : params_.skip_free_travel ? free_travel(finger_centre, travel)
                                                    : 0.0;
    for (std::size_t i = 0; i < 2; ++i) {
      finger_body_[i] = dBodyCreate(world_);
      dMass fm;
      dMassSetBoxTotal(&fm, g.finger_mass, g.finger_thickness, g.finger_width, g.finger_length);
      dBodySetMass(finger_body_[i], &fm);
      const double in = i == 0 ? start : -start;
      dBodySetPosition(finger_body_[i], finger_centre[i].x() + in, finger_centre[i].y(),
                       finger_centre[i].z());
      dGeomSetBody(finger_geom_[i], finger_body_[i]);
      slider_[i] = dJointCreateSlider(world_, nullptr);
      dJointAttach(slider_[i], finger_body_[i], nullptr);
      const double inward = i == 0 ? 1.0 : -1.0;  // finger 0 sits at −x and closes along +x
      dJointSetSliderAxis(slider_[i], inward, 0, 0);
      // No joint stops: ODE's stop + motor combination kicks a finger
      // ("jumping", see dParamFudgeFactor) when it bears on a thin wall near
      // full closure. Full closure is detected from the position instead.
      dJointSetSliderParam(slider_[i], dParamVel, params_.closing_speed);
      // Finger 1 is force limited (the grip force); finger 0 follows it as
      // its mirror image through a stiff drive, so the pair moves like a
      // symmetric one-motor gripper: the common mode is rigid, the squeeze
      // is limited to max_finger_force (two independent force-limited
      // fingers would let any pull along x carry the object away).
      dJointSetSliderParam(
          slider_[i], dParamFMax,
          i == 1 ? g.max_finger_force : params_.mirror_force_factor * g.max_finger_force);
    }

    // 3. Closing.
    dt_ = params_.closing_time_step > 0.0 ? params_.closing_time_step : params_.time_step;
    const auto close_steps = static_cast<std::uint32_t>(std::ceil(params_.close_time_limit / dt_));
    // The stall window spans the same time whatever the closing step.
    const auto stall_window = static_cast<std::size_t>(
        std::clamp(std::lround(params_.stall_steps * params_.time_step / dt_), 1L, 63L));
    bool stalled = false;
    StepState s;
    bool closed_ok = false;
    mirror_offset_ = 0.0;
    approach_ = params_.fixed_until_both_touch;
    std::uint32_t squeeze_from = 0;  // first step of the (mirrored) squeeze
    if (approach_) {
      dBodySetKinematic(object_body_);
      dJointSetSliderParam(slider_[0], dParamFMax, g.max_finger_force);
    }
    closing_ = true;
    for (std::uint32_t k = 0; k < close_steps; ++k) {
      s = step(Eigen::Vector3d::Zero());
      if (s.failed) return failure();
      for (std::size_t i = 0; i < 2; ++i) {
        if (s.finger_contacts[i] == 0 &&
            start + dJointGetSliderPosition(slider_[i]) >= travel - 0.0003) {
          GraspResult r = make_result(GraspOutcome::missed,
                                      i == 0 ? "no_contact_finger0" : "no_contact_finger1");
          return finish(r, s);
        }
      }
      const bool both = s.finger_contacts[0] > 0 && s.finger_contacts[1] > 0;
      if (approach_ && both) {  // release the object; squeeze as a mirrored pair from here
        approach_ = false;
        dBodySetDynamic(object_body_);
        mirror_offset_ = dJointGetSliderPosition(slider_[1]) - dJointGetSliderPosition(slider_[0]);
        dJointSetSliderParam(slider_[0], dParamFMax,
                             params_.mirror_force_factor * g.max_finger_force);
        squeeze_from = k + 1;
        continue;
      }
      // Stalled: both fingers touch and neither finger nor object moved
      // more than stall_speed · window over the last stall_steps steps
      // (a window, because contact resolution jitters step to step).
      const std::size_t slot = k % history_.size();
      const Eigen::Vector3d now(dJointGetSliderPosition(slider_[0]),
                                dJointGetSliderPosition(slider_[1]), position(object_body_).norm());
      const std::size_t window = stall_window;
      if (!approach_ && k >= squeeze_from + window) {
        const Eigen::Vector3d then = history_[(k - window) % history_.size()];
        const double limit = params_.stall_speed * static_cast<double>(window) * dt_;
        const bool still = (now - then).cwiseAbs().maxCoeff() < limit;
        stalled = both && still && !turning();
      }
      history_[slot] = now;
      if (stalled) {
        closed_ok = true;
        break;
      }
    }
    if (!closed_ok) {
      if (s.finger_contacts[0] == 0 || s.finger_contacts[1] == 0) {
        GraspResult r = make_result(GraspOutcome::missed, s.finger_contacts[0] == 0
                                                              ? "no_contact_finger0_time_limit"
                                                              : "no_contact_finger1_time_limit");
        return finish(r, s);
      }
      GraspResult r = make_result(GraspOutcome::timeout, "not_stalled");
      return finish(r, s);
    }

    // 4. Hold test.
    closing_ = false;
    if (params_.turning_speed_limit > 0.0) {
      dJointSetSliderParam(slider_[1], dParamVel, params_.closing_speed);
    }
    dt_ = params_.time_step;
    dBodySetLinearDamping(object_body_, 0.0);
    dBodySetAngularDamping(object_body_, 0.0);
    const Eigen::Vector3d p_ref = position(object_body_);
    const Eigen::Quaterniond q_ref = orientation(object_body_);
    const double force = params_.pull_factor * obj.mass.mass * params_.gravity_reference;
    const auto ramp_steps =
        static_cast<std::uint32_t>(std::max(1.0, std::ceil(params_.pull_ramp / params_.time_step)));
    const auto hold_steps = static_cast<std::uint32_t>(
        std::max(1.0, std::ceil(params_.pull_duration / params_.time_step)));
    static constexpr std::array<std::array<double, 3>, 6> directions{
        {{0, 0, 1}, {0, 0, -1}, {1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}}};
    double slip_d = 0.0;
    double slip_a = 0.0;
    std::array<int, 2> missing{0, 0};
    const auto window = static_cast<std::uint32_t>(params_.rest_steps);
    std::array<Eigen::Vector3d, 64> rest_p{};
    std::array<Eigen::Quaterniond, 64> rest_q{};
    // Early failure beyond (1 + slip_margin) x the tolerances (slip_margin 0:
    // the tolerances themselves, the default first-crossing verdict).
    const double early_d = (1.0 + params_.slip_margin) * params_.slip_distance_tolerance;
    const double early_a = (1.0 + params_.slip_margin) * params_.slip_angle_tolerance;
    // One load step: simulate, then the verdict checks. Returns a decided
    // failure, or nothing while the grasp holds.
    const auto load_step = [&](const Eigen::Vector3d& load) -> std::optional<GraspResult> {
      s = step(load);
      if (s.failed) return failure();
      slip_d = std::max(slip_d, (position(object_body_) - p_ref).norm());
      slip_a = std::max(slip_a, orientation(object_body_).angularDistance(q_ref));
      if (slip_d > early_d || slip_a > early_a) {
        GraspResult r =
            make_result(GraspOutcome::slipped, slip_d > early_d ? "slip_distance" : "slip_angle");
        r.slip_distance = slip_d;
        r.slip_angle = slip_a;
        return finish(r, s);
      }
      for (std::size_t i = 0; i < 2; ++i) {
        missing[i] = s.finger_contacts[i] > 0 ? 0 : missing[i] + 1;
        if (missing[i] >= params_.lost_contact_steps) {
          GraspResult r = make_result(GraspOutcome::dropped,
                                      i == 0 ? "lost_contact_finger0" : "lost_contact_finger1");
          r.slip_distance = slip_d;
          r.slip_angle = slip_a;
          return finish(r, s);
        }
      }
      return std::nullopt;
    };
    // Load path: ramp up to the first direction, hold; then per direction a
    // linear cross-fade from the previous full load to the next (ramp_steps)
    // and its hold; finally a ramp down. The load never jumps.
    Eigen::Vector3d previous = Eigen::Vector3d::Zero();
    for (const auto& d : directions) {
      const Eigen::Vector3d f = force * Eigen::Vector3d(d[0], d[1], d[2]);
      for (std::uint32_t k = 0; k < ramp_steps; ++k) {
        const double a = static_cast<double>(k + 1) / static_cast<double>(ramp_steps);
        if (auto r = load_step((1.0 - a) * previous + a * f)) return *r;
      }
      for (std::uint32_t k = 0; k < hold_steps; ++k) {
        if (auto r = load_step(f)) return *r;
        // Rest exit: the object still in the hand for the last rest_steps
        // steps of full load (moved < rest_distance, turned < rest_angle).
        if (!params_.rest_exit) continue;
        const Eigen::Vector3d p_now = position(object_body_);
        const Eigen::Quaterniond q_now = orientation(object_body_);
        rest_p[k % 64] = p_now;
        rest_q[k % 64] = q_now;
        if (k < window) continue;
        const std::uint32_t then = (k - window) % 64;
        if ((p_now - rest_p[then]).norm() < params_.rest_distance &&
            q_now.angularDistance(rest_q[then]) < params_.rest_angle && s.finger_contacts[0] > 0 &&
            s.finger_contacts[1] > 0) {
          break;
        }
      }
      previous = f;
    }
    for (std::uint32_t k = 0; k < ramp_steps; ++k) {
      const double a = static_cast<double>(k + 1) / static_cast<double>(ramp_steps);
      if (auto r = load_step((1.0 - a) * previous)) return *r;
    }
    GraspResult r = make_result(GraspOutcome::success, "held");
    if (s.finger_contacts[0] == 0 || s.finger_contacts[1] == 0) {
      r = make_result(GraspOutcome::dropped, "no_contact_at_end");
    } else if (params_.slip_margin > 0.0) {  // the verdict on where the object ended
      const double final_d = (position(object_body_) - p_ref).norm();
      const double final_a = orientation(object_body_).angularDistance(q_ref);
      if (final_d > params_.slip_distance_tolerance) {
        r = make_result(GraspOutcome::slipped, "final_slip_distance");
      } else if (final_a > params_.slip_angle_tolerance) {
        r = make_result(GraspOutcome::slipped, "final_slip_angle");
      }
    }
    r.slip_distance = slip_d;
    r.slip_angle = slip_a;
    return finish(r, s);
  }

  GraspResult finish(GraspResult r, const StepState& s) const {
    r.finger_contacts = s.finger_contacts;
    r.steps = steps_;
    r.simulated_time = simulated_;
    return r;
  }
  GraspResult failure() const {
    GraspResult r = make_result(GraspOutcome::simulation_failure, "nan_or_explosion");
    r.steps = steps_;
    r.simulated_time = simulated_;
    return r;
  }

  static Eigen::Isometry3d geom_pose(dGeomID g) {
    const dReal* p = dGeomGetPosition(g);
    const dReal* R = dGeomGetRotation(g);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) T.linear()(r, c) = R[4 * r + c];
    }
    T.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
    return T;
  }

  void fill_trace(const detail::ObjectData& obj, const Grasp& grasp, GraspTrace& trace) {
    const GripperGeometry& g = params_.grippers[grasp.gripper];
    const Eigen::Isometry3d& T = grasp.T_world_gripper;
    trace.T_world_palm = T * geom_pose(palm_geom_);
    for (std::size_t i = 0; i < 2; ++i) trace.T_world_finger[i] = T * geom_pose(finger_geom_[i]);
    trace.palm_half_extents = 0.5 * Eigen::Vector3d(g.palm_width, g.palm_depth, g.palm_thickness);
    trace.finger_half_extents =
        0.5 * Eigen::Vector3d(g.finger_thickness, g.finger_width, g.finger_length);
    // Object: mesh point x (input frame) ↦ T · G · (x − centroid), G = object geom pose.
    Eigen::Isometry3d centre = Eigen::Isometry3d::Identity();
    centre.translation() = -obj.mass.centroid;
    trace.T_world_object = T * geom_pose(object_geom_) * centre;
    trace.contacts.clear();
    for (dGeomID hand : {finger_geom_[0], finger_geom_[1], palm_geom_}) {
      const int n = touching(hand, nullptr);
      for (int k = 0; k < n; ++k) {
        const dReal* p = contacts_[static_cast<std::size_t>(k)].geom.pos;
        trace.contacts.push_back(T * Eigen::Vector3d(p[0], p[1], p[2]));
      }
    }
  }

  SimulatorParams params_;
  dWorldID world_ = nullptr;
  dThreadingImplementationID threading_ = nullptr;
  dJointGroupID contact_group_ = nullptr;
  dGeomID palm_geom_ = nullptr;
  std::array<dGeomID, 2> finger_geom_{nullptr, nullptr};
  std::array<dBodyID, 2> finger_body_{nullptr, nullptr};
  std::array<dJointID, 2> slider_{nullptr, nullptr};
  dBodyID object_body_ = nullptr;
  dGeomID object_geom_ = nullptr;
  dTriMeshDataID trimesh_data_ = nullptr;
  std::shared_ptr<const detail::ObjectData> cached_;
  std::vector<dContact> contacts_;
  std::uint32_t steps_ = 0;
  std::array<int, 2> last_contacts_{0, 0};
  GripperTemplate current_ = GripperTemplate::side_pinch;
  std::array<Eigen::Vector3d, 64> history_{};
  bool approach_ = false;                ///< fixed_until_both_touch: the object is still held
  bool closing_ = false;                 ///< the fingers are closing (not yet the hold test)
  double mirror_offset_ = 0.0;           ///< finger 1 − finger 0 travel the mirror drive keeps
  double dt_ = 0.005;                    ///< the current step (closing_time_step while closing)
  double simulated_ = 0.0;               ///< s simulated in this grasp
  std::uint64_t last_lcp_failures_ = 0;  ///< failed LCP solves in the last evaluate()
};

static_assert(GraspSimulator<OdeGraspSimulator>, "OdeGraspSimulator must model GraspSimulator");

}  // namespace afford::ode
