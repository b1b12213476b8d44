// SPDX-License-Identifier: MIT
/// @file
/// A quasi-static geometric oracle for grasp verdicts: an independent check
/// of OdeGraspSimulator's labels (issue 11 item 5, docs/simulator.md "The
/// geometric oracle"). No dynamics, no ODE: ray casting over the finger
/// pads against the mesh (afford::TriangleBvh), then a friction-cone and a
/// wrench-capacity test against the simulator's hold load.
///
/// For a grasp pose (gripper frame: x closing axis, z approach, fingertips
/// at z = 0, inner pads at x = ∓opening/2, DESIGN.md §2):
///  1. Contacts. A grid of rays over each inner pad, cast along the finger's
///     closing direction, gives the gap g(y, z) from the pad to the surface.
///     The object is free to slide along x, so both fingers close until
///     g₀ = min g over pad 0 and g₁ = min g over pad 1 are consumed; the
///     grasp misses if a pad sees nothing or g₀ + g₁ exceeds the free travel.
///     A pad's contact patch is its rays — and the nearest points of the
///     mesh edges over the pad (edge_contacts: a rim or ridge the rays step
///     over) — within `patch_depth` of its minimum gap (how far pad and
///     object interpenetrate under the grip in the simulator's contacts).
///     Within 1 mm of a pad's rim a contact takes the object's normals,
///     as the simulator's finger-edge contacts do; fingers closer than
///     2 · patch_depth have met.
///  2. Antipodal (squeeze_line): some line c₀c₁ between the patches' convex
///     hulls lies within the friction cone of both pads' pressing
///     directions (−n₀, n₁; n the patch's contact normal, facing its
///     finger; on a ridge against the flat pad, the pad's normal) — two
///     contact forces balance only along their common line (Nguyen). The
///     cone while closing is the simulator's inscribed pyramid's guarantee,
///     atan(μ/√2) (inscribed_pyramid_closing).
///  2a. Settling (settling): where that fails a contact slides, and the
///     free object moves under the squeeze the way that narrows it most
///     between the pads (small translations along y, z and rotations about
///     y, z; the jaws' work F·Δw drives it) until antipodal (then 3 at the
///     settled pose), stable (not antipodal) or out of the hand (missed).
///  3. Wrench capacity. Each finger squeezes with F (max_finger_force). The
///     load is W = pull_factor · m · g at the centre of mass c along ±x, ±y,
///     ±z. Each pad presses along its contact normal with N = F / cos α
///     (α its angle from x); the part ⊥ x of both, the wedge force, and its
///     torque add to the load (wedge_forces), and friction is μN per pad.
///     With p the midpoint of the two patch centroids, r = c − p, the
///     load's tangential part f_t (⊥ x) and its torque about the grasp axis
///     τ_x = x · (r × f) share the pads' friction (an elliptic limit
///     surface): (|f_t| / μΣN)² + (|τ_x| / μΣNρ)² ≤ 1, ρ the patches' mean
///     distance from their centroids (uniform pressure). The torque about
///     the other axes, τ_⊥, is carried by moving the pads' centres of
///     pressure: for τ_⊥ along e, v = x × e, it must lie within
///     F · [min p₀·v − max p₁·v, max p₀·v − min p₁·v] over the patch points.
///     The load along x is carried by the normal forces (the symmetric
///     drive is rigid in common mode).
///  Success iff 1–3 hold for all six directions.
/// What it cannot see (docs/simulator.md classifies the disagreements): the
/// closing's dynamics (momentum, a squeeze-out the quasi-static path does
/// not take), creep and slip near the simulator's tolerances, palm
/// contact, finger sides.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "afford/action/grasp.hpp"
#include "afford/action/gripper.hpp"
#include "afford/core/error.hpp"
#include "afford/core/pose.hpp"
#include "afford/geometry/bvh.hpp"
#include "afford/geometry/triangle_mesh.hpp"

namespace afford::ode {

/// Parameters of the geometric oracle (SI). The physical ones default to the
/// simulator's (SimulatorParams): the same hand, μ, load and finger force.
struct OracleParams {
  GripperSet grippers{};
  double friction = 0.8;            ///< Coulomb μ
  double pull_factor = 1.5;         ///< load = pull_factor · m · gravity_reference
  double gravity_reference = 9.81;  ///< m/s²
  int rays_y = 7;                   ///< pad grid across the finger width (≥ 2)
  int rays_z = 13;                  ///< pad grid along the finger length (≥ 2)
  /// m: surface points this close to a pad's minimum gap are its patch:
  /// how far pad and object interpenetrate at rest under the grip in the
  /// simulator's contact model, ODE's surface layer (0.5 mm) plus the soft
  /// contact's give at 15 N (F · h · cfm / erp = 15 · 0.005 · 1e-3 / 0.2 =
  /// 0.375 mm), rounded up: 0.9 mm. (2 mm until ode-grasp-sim-5's test: on
  /// a 3.3 cm can that made the patch a 2.3 cm wide strip, more than the
  /// 2 cm pad, where 0.9 mm gives 1.5 cm, and overstated the torsional grip.)
  double patch_depth = 0.0009;
  double ray_backoff = 0.0005;  ///< m: rays start this far behind the pad (touching pads)
  /// m: fingers closer than this have met (missed): both pads sink into
  /// the object by up to patch_depth under the grip in the simulator's
  /// contacts, so a sliver thinner than 2 · patch_depth lets them pass
  /// (0.3 mm before settling was added).
  double closure_margin = 0.0018;
  /// Mesh edges are contact candidates too: the point of each edge nearest
  /// to the pad (clipped to the pad) joins the patch when within
  /// patch_depth of its gap, with the normals of the edge's faces (those
  /// not facing away from the finger), so a rim or ridge the ray grid steps
  /// over — whose second face the rays never hit, e.g. a container's rim
  /// top parallel to the rays — presses on the flat pad along the pad's
  /// normal where that lies in the edge's normal cone. A boundary edge of
  /// an open mesh may press along the pad's normal. false: rays only (until
  /// ode-grasp-sim-5's test).
  bool edge_contacts = true;
  /// The tangential part of the normal forces (the wedge force) in the
  /// friction budget: a pad pressing with F along its closing axis on a
  /// surface whose contact normal is α off that axis has the normal force
  /// F / cos α, of which F tan α pushes the object along the surface; the
  /// two pads' wedge forces and their torque add to the load's. false: the
  /// load alone against friction μF per pad (until ode-grasp-sim-5's test).
  bool wedge_forces = true;
  /// With wedge_forces: also the wedge forces' torque about the patches'
  /// midpoint (false: the free object is taken to settle, as for the load's
  /// torque ⊥ x, until the wedge forces pass through it).
  bool wedge_torque = true;
  /// The antipodal test with the friction the simulator's contacts
  /// guarantee while closing: a square pyramid inscribed in the Coulomb
  /// cone (μ/√2 per axis, SimulatorParams::friction) whose axes are not
  /// turned towards the squeeze, so a finger sliding along an inclined face
  /// is held back by μ/√2 · N in the worst direction (atan(μ/√2) = 29.5° at
  /// μ = 0.8) rather than μ · N (38.7°). false: the full cone.
  bool inscribed_pyramid_closing = true;
  /// Quasi-static settling while closing: where a contact is outside the
  /// friction cone it slides, and the squeezed free object moves the way
  /// that narrows it between the pads (GeometricOracle::settle) until the
  /// contacts are antipodal or the pose is stable; the load test then uses
  /// the settled pose. false: the pose the hand was sent to only.
  bool settling = true;
  /// The antipodal test on the line between the contacts (cone_angle()):
  /// some line through both patches within both friction cones. false:
  /// each patch normal within the cone of the closing axis (the oracle
  /// before settling), which misses the couple of two contacts offset
  /// across the pads.
  bool squeeze_line = true;
  /// As the simulator's contacts (SimulatorParams::object_normals_at_edges,
  /// edge_margin): a contact within pad_rim_margin of the pad's rim — the
  /// finger box's edges, at its tip, its sides and where it meets the palm
  /// — takes the object's surface normals, so an object ridge there does
  /// not press along the pad's normal (the pad's edge slides along the
  /// object's faces). false: any ridge on the pad presses along the pad's
  /// normal (the oracle before settling).
  bool object_normals_at_pad_rim = true;
  double pad_rim_margin = 0.001;  ///< m (SimulatorParams::edge_margin)
  /// m of contact motion per settling move at the finest; the first moves
  /// take settle_step_max, halved where none narrows the object (κ on the
  /// development samples moved by at most 0.025 between 0.5, 1 and 2 mm).
  double settle_step = 0.0005;
  double settle_step_max = 0.002;  ///< m
  /// m of contact motion at most: a safety bound beyond the hand's reach
  /// (the width falls with every move, so settling ends anyway).
  double settle_travel = 0.1;
  double settle_tolerance = 1e-7;  ///< m: a move must narrow the object by more

  /// @throws afford::invalid_argument naming the first bad field.
  void validate() const {
    for (const auto& g : grippers.geometry) g.validate();
    const auto pos = [](double v, const char* field) {
      if (!(v > 0.0) || !std::isfinite(v)) {
        throw invalid_argument(std::string("OracleParams: field '") + field +
                               "' must be positive and finite");
      }
    };
    pos(pull_factor, "pull_factor");
    pos(gravity_reference, "gravity_reference");
    pos(patch_depth, "patch_depth");
    pos(ray_backoff, "ray_backoff");
    pos(closure_margin, "closure_margin");
    pos(pad_rim_margin, "pad_rim_margin");
    pos(settle_step, "settle_step");
    pos(settle_step_max, "settle_step_max");
    if (settle_step_max < settle_step) {
      throw invalid_argument("OracleParams: field 'settle_step_max' must be >= settle_step");
    }
    pos(settle_travel, "settle_travel");
    pos(settle_tolerance, "settle_tolerance");
    if (!(friction >= 0.0) || !std::isfinite(friction)) {
      throw invalid_argument("OracleParams: field 'friction' must be >= 0 and finite");
    }
    if (rays_y < 2 || rays_z < 2 || rays_y > 64 || rays_z > 64) {
      throw invalid_argument("OracleParams: fields 'rays_y', 'rays_z' must be in [2, 64]");
    }
  }
};

/// Why the oracle decided as it did.
enum class OracleVerdict : std::uint8_t {
  holds,          ///< antipodal and within the wrench capacity in every direction
  missed,         ///< a pad sees no surface, or the fingers meet first
  not_antipodal,  ///< a patch normal outside the friction cone
  force,          ///< the tangential load and torsion exceed the pads' friction
  torque,         ///< as force, with torque about an axis ⊥ x beyond what the normal forces carry
};

/// One finger's contact patch (gripper frame, object not yet shifted).
struct OraclePatch {
  std::vector<Eigen::Vector3d> points;  ///< surface points of the patch rays
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  /// Contact normal, facing the finger: the patch's best-aligned surface
  /// normal, or the pad's own on a ridge (contact_normal()).
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  double gap = std::numeric_limits<double>::infinity();  ///< minimum gap, m
  /// Every candidate contact (ray hits and edge points) with its gap and
  /// the surface normals there (facing the finger), from which the patch is
  /// made (make_patch()).
  std::vector<Eigen::Vector3d> candidates;
  std::vector<double> candidate_gaps;
  std::vector<std::vector<Eigen::Vector3d>> candidate_normals;
};

namespace detail {

/// An edge of a mesh with its one or two faces.
struct MeshEdge {
  std::uint32_t a = 0;
  std::uint32_t b = 0;
  std::array<std::uint32_t, 2> faces{0, 0};
  std::uint8_t count = 0;
};

/// A mesh's vertices, face normals and unique edges (faces of zero area
/// left out); closed as validate() says.
struct MeshEdges {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3d> normals;  ///< per face
  std::vector<MeshEdge> edges;
  bool closed = false;
};

inline MeshEdges mesh_edges(const TriangleMesh& mesh) {
  MeshEdges out;
  out.vertices = mesh.vertices;
  out.closed = validate(mesh, "oracle mesh").closed();
  out.normals.resize(mesh.faces.size(), Eigen::Vector3d::Zero());
  std::unordered_map<std::uint64_t, std::size_t> index;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    if (!(mesh.face_area(f) > 0.0)) continue;
    out.normals[f] = mesh.face_normal(f);
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t u = mesh.faces[f][static_cast<std::size_t>(k)];
      const std::uint32_t v = mesh.faces[f][static_cast<std::size_t>((k + 1) % 3)];
      const std::uint64_t key = (static_cast<std::uint64_t>(std::min(u, v)) << 32) | std::max(u, v);
      const auto [it, fresh] = index.try_emplace(key, out.edges.size());
      if (fresh) out.edges.push_back({std::min(u, v), std::max(u, v), {0, 0}, 0});
      MeshEdge& e = out.edges[it->second];
      if (e.count < 2) e.faces[e.count] = static_cast<std::uint32_t>(f);
      if (e.count < 255) ++e.count;
    }
  }
  // Non-manifold edges (more than two faces) keep their first two.
  for (auto& e : out.edges) e.count = std::min<std::uint8_t>(e.count, 2);
  return out;
}

/// The parameter interval [t0, t1] of the segment a + t (b − a), t in
/// [0, 1], whose (y, z) lies in the pad rectangle |y| ≤ half_w,
/// −length ≤ z ≤ 0 (Liang–Barsky); nothing when it misses.
inline std::optional<std::pair<double, double>> clip_to_rectangle(const Eigen::Vector3d& a,
                                                                  const Eigen::Vector3d& b,
                                                                  double half_w, double length) {
  double t0 = 0.0;
  double t1 = 1.0;
  const auto clip = [&](double p, double q) {  // p t <= q
    if (p == 0.0) return q >= 0.0;
    const double t = q / p;
    if (p < 0.0) {
      t0 = std::max(t0, t);
    } else {
      t1 = std::min(t1, t);
    }
    return t0 <= t1;
  };
  const Eigen::Vector3d d = b - a;
  if (!clip(d.y(), half_w - a.y()) || !clip(-d.y(), half_w + a.y()) || !clip(d.z(), -a.z()) ||
      !clip(-d.z(), length + a.z())) {
    return std::nullopt;
  }
  return std::make_pair(t0, t1);
}

/// min over d in the cone spanned by {c₁ − c₀ : c₀ ∈ hull(p0), c₁ ∈
/// hull(p1)} of max(∠(d, a), ∠(d, b)) (GeometricOracle::cone_angle with
/// squeeze_line; a, b unit, near +x). The differences are projected
/// centrally onto the plane x = 1 (those with x ≤ 0 cannot carry a
/// squeeze), where their hull is convex and the objective quasi-convex: the
/// bisector of a and b if it lies inside, else the best point of the hull's
/// boundary (golden-section search per edge). π when no difference points
/// along +x.
inline double squeeze_line_angle(const std::vector<Eigen::Vector3d>& p0,
                                 const std::vector<Eigen::Vector3d>& p1, const Eigen::Vector3d& a,
                                 const Eigen::Vector3d& b) {
  std::vector<Eigen::Vector2d> q;
  q.reserve(p0.size() * p1.size());
  for (const auto& c0 : p0) {
    for (const auto& c1 : p1) {
      const Eigen::Vector3d d = c1 - c0;
      if (d.x() > 1e-9) q.emplace_back(d.y() / d.x(), d.z() / d.x());
    }
  }
  if (q.empty()) return std::numbers::pi;
  // Andrew's monotone chain, counter-clockwise, collinear points dropped.
  std::sort(q.begin(), q.end(), [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
    return u.x() < v.x() || (u.x() == v.x() && u.y() < v.y());
  });
  const auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& u,
                        const Eigen::Vector2d& v) {
    return (u.x() - o.x()) * (v.y() - o.y()) - (u.y() - o.y()) * (v.x() - o.x());
  };
  std::vector<Eigen::Vector2d> hull(2 * q.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < q.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], q[i]) <= 0.0) --k;
    hull[k++] = q[i];
  }
  for (std::size_t i = q.size() - 1, lower = k + 1; i > 0; --i) {
    while (k >= lower && cross(hull[k - 2], hull[k - 1], q[i - 1]) <= 0.0) --k;
    hull[k++] = q[i - 1];
  }
  hull.resize(k > 1 ? k - 1 : k);
  const auto angle = [&a, &b](const Eigen::Vector2d& u) {
    const Eigen::Vector3d d = Eigen::Vector3d(1.0, u.x(), u.y()).normalized();
    return std::acos(std::clamp(std::min(a.dot(d), b.dot(d)), -1.0, 1.0));
  };
  const Eigen::Vector3d m = a + b;
  if (hull.size() >= 3 && m.x() > 1e-9) {
    const Eigen::Vector2d qm(m.y() / m.x(), m.z() / m.x());
    bool inside = true;
    for (std::size_t i = 0; i < hull.size() && inside; ++i) {
      inside = cross(hull[i], hull[(i + 1) % hull.size()], qm) >= 0.0;
    }
    if (inside) return angle(qm);
  }
  double best = angle(hull.front());
  const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d& u = hull[i];
    const Eigen::Vector2d v = hull[(i + 1) % hull.size()] - u;
    double lo = 0.0;
    double hi = 1.0;
    for (int it = 0; it < 40; ++it) {
      const double t1 = hi - phi * (hi - lo);
      const double t2 = lo + phi * (hi - lo);
      if (angle(u + t1 * v) <= angle(u + t2 * v)) {
        hi = t2;
      } else {
        lo = t1;
      }
    }
    best = std::min({best, angle(u + 0.5 * (lo + hi) * v), angle(hull[i])});
  }
  return best;
}

}  // namespace detail

/// The oracle's finding for one grasp.
struct OracleResult {
  OracleVerdict verdict = OracleVerdict::missed;
  std::array<OraclePatch, 2> patch{};
  double cone_angle = 0.0;    ///< rad, GeometricOracle::cone_angle() (after settling)
  double friction_use = 0.0;  ///< largest left-hand side of the friction ellipse
  double torque_use = 0.0;    ///< largest |τ_⊥| / capacity (> 1: exceeded)
  int settle_steps = 0;       ///< settling moves made (OracleParams::settling)
  /// The first load direction the grasp fails (0–5: +z, −z, +x, −x, +y,
  /// −y of the gripper), −1 when none does.
  int failed_direction = -1;
  /// The grasp pose the contacts and the load test refer to: the grasp's,
  /// or after settling the pose of the hand relative to the settled object.
  Eigen::Isometry3d T_world_gripper = Eigen::Isometry3d::Identity();
  [[nodiscard]] bool success() const { return verdict == OracleVerdict::holds; }
};

/// The geometric oracle on one object: a BVH of its mesh and its mass
/// properties (mass m, centre of mass c, in the mesh's frame). Immutable and
/// thread-safe after construction.
class GeometricOracle {
 public:
  /// @throws afford::invalid_argument for invalid params, a non-positive
  ///         mass or a mesh the BVH rejects.
  GeometricOracle(const TriangleMesh& mesh, double mass, const Eigen::Vector3d& centre_of_mass,
                  OracleParams params = {})
      : params_(std::move(params)), bvh_(mesh), mass_(mass), com_(centre_of_mass) {
    params_.validate();
    if (!(mass > 0.0) || !std::isfinite(mass) || !centre_of_mass.allFinite()) {
      throw invalid_argument("GeometricOracle: mass must be positive, centre of mass finite");
    }
    if (params_.edge_contacts) edges_ = detail::mesh_edges(mesh);
  }

  [[nodiscard]] const OracleParams& params() const { return params_; }

  /// The verdict for @p grasp (its T_world_gripper in the mesh's frame).
  /// Meant for grasps the simulator's pre-check accepts: the oracle does
  /// not test the open hand for penetration.
  [[nodiscard]] OracleResult evaluate(const Grasp& grasp) const {
    const GripperGeometry& g = params_.grippers[grasp.gripper];
    Eigen::Isometry3d T = grasp.T_world_gripper;
    OracleResult r;
    r.T_world_gripper = T;
    r.patch = contacts(T, g);
    if (!closes(r.patch, g)) return r;  // missed
    // Antipodal: each finger must push the object along its closing
    // direction without sliding on it — its contact normal within the
    // friction cone of that direction (then squeeze forces c₀ = −c₁ inside
    // both cones exist too).
    r.cone_angle = cone_angle(r.patch);
    if (r.cone_angle > closing_cone() && params_.settling) {
      const bool stays = settle(T, g, r);
      r.T_world_gripper = T;
      if (!stays) return r;  // squeezed out: missed
    }
    if (r.cone_angle > closing_cone()) {
      r.verdict = OracleVerdict::not_antipodal;
      return r;
    }
    r.verdict = load_verdict(T, g, r);
    return r;
  }

 private:
  /// Both pads' patches with the object placed by @p T (rays, then edges).
  [[nodiscard]] std::array<OraclePatch, 2> contacts(const Eigen::Isometry3d& T,
                                                    const GripperGeometry& g) const {
    std::array<OraclePatch, 2> patch;
    for (std::size_t i = 0; i < 2; ++i) patch[i] = cast_pad(T, g, i);
    if (params_.edge_contacts) {
      const Eigen::Isometry3d Tinv = rigid_inverse(T);
      std::vector<Eigen::Vector3d> local(edges_.vertices.size());
      for (std::size_t v = 0; v < local.size(); ++v) local[v] = Tinv * edges_.vertices[v];
      for (std::size_t i = 0; i < 2; ++i) add_edge_contacts(Tinv, local, g, i, patch[i]);
    }
    return patch;
  }

  /// Both pads meet the object before the fingers meet each other.
  [[nodiscard]] bool closes(const std::array<OraclePatch, 2>& patch,
                            const GripperGeometry& g) const {
    return patch[0].gap + patch[1].gap < g.opening - params_.closure_margin;
  }

  /// The angle the antipodal test compares with the friction cone: the
  /// larger angle of a patch normal from its finger's closing direction;
  /// with squeeze_line, the smallest over points c₀, c₁ of the two patches'
  /// convex hulls (where each pad's resultant may act) of the larger angle
  /// between the line c₀c₁ and the pads' pressing directions (−normal₀,
  /// normal₁): two contact forces balance only along their common line, and
  /// each must lie in its cone (Nguyen's two-finger condition; the fingers
  /// are rigid across their slides, so they can press along any such line).
  [[nodiscard]] double cone_angle(const std::array<OraclePatch, 2>& patch) const {
    if (!params_.squeeze_line) {
      double angle = 0.0;
      for (std::size_t i = 0; i < 2; ++i) {
        const double facing = i == 0 ? -1.0 : 1.0;  // patch i's normal faces finger i: −x, +x
        angle = std::max(angle, std::acos(std::clamp(facing * patch[i].normal.x(), -1.0, 1.0)));
      }
      return angle;
    }
    return detail::squeeze_line_angle(patch[0].points, patch[1].points, -patch[0].normal,
                                      patch[1].normal);
  }

  /// The half-angle of the friction cone the antipodal test uses.
  [[nodiscard]] double closing_cone() const {
    return std::atan(params_.inscribed_pyramid_closing ? params_.friction / std::numbers::sqrt2
                                                       : params_.friction);
  }

  /// Quasi-static settling (OracleParams::settling): while a contact slides
  /// (not antipodal), the squeeze moves the free object the way that
  /// narrows it most between the pads — the jaws' work F·Δw is what drives
  /// it — among small translations along y, z and rotations about the
  /// y and z axes through the patches' midpoint, each moving the contacts
  /// by a step (settle_step_max, halved down to settle_step where no move
  /// narrows it; the move taken last is tried first, the steepest of the
  /// eight otherwise). Stops when antipodal, when no move of settle_step
  /// narrows the object by more than settle_tolerance (a stable pose, not
  /// antipodal), or after settle_travel of contact motion. @p T and @p r become the settled
  /// pose and its contacts. Returns false when the object leaves a pad or
  /// the fingers meet (squeezed out).
  bool settle(Eigen::Isometry3d& T, const GripperGeometry& g, OracleResult& r) const {
    double step = params_.settle_step_max;
    double travel = 0.0;
    int last = -1;  // the move taken last: tried first again
    while (r.cone_angle > closing_cone() && travel < params_.settle_travel) {
      const double width = r.patch[0].gap + r.patch[1].gap;
      const Eigen::Vector3d p = 0.5 * (r.patch[0].centroid + r.patch[1].centroid);
      const double arm =
          std::max(0.5 * std::fabs(r.patch[1].centroid.x() - r.patch[0].centroid.x()), 1e-3);
      double best_gain = params_.settle_tolerance;
      int best = -1;
      Eigen::Isometry3d best_T;
      std::array<OraclePatch, 2> best_patch;
      const auto trial = [&](int m) {
        const Eigen::Isometry3d Tm = T * rigid_inverse(settle_move(m, step, arm, p));
        auto patch = contacts(Tm, g);
        const double gain = patch[0].candidates.empty() || patch[1].candidates.empty()
                                ? std::numeric_limits<double>::infinity()
                                : patch[0].gap + patch[1].gap - width;
        if (gain > best_gain) {
          best_gain = gain;
          best = m;
          best_T = Tm;
          best_patch = std::move(patch);
        }
      };
      if (last >= 0) trial(last);  // keep going while the same move narrows it
      if (best < 0) {              // else the steepest of the eight
        for (int m = 0; m < 8; ++m) {
          if (m != last) trial(m);
        }
      }
      if (best < 0) {
        if (step <= params_.settle_step) break;  // stable
        step = std::max(0.5 * step, params_.settle_step);
        last = -1;
        continue;
      }
      T = best_T;
      r.patch = std::move(best_patch);
      travel += step;
      last = best;
      ++r.settle_steps;
      if (!closes(r.patch, g)) return false;
      r.cone_angle = cone_angle(r.patch);
    }
    return true;
  }

  /// Settling move @p m (0–3: translation along ±y, ±z; 4–7: rotation
  /// about ±y, ±z through @p p by @p step / @p arm) moving the contacts by
  /// about @p step: the object's motion in the gripper frame.
  static Eigen::Isometry3d settle_move(int m, double step, double arm, const Eigen::Vector3d& p) {
    const double sign = (m & 1) != 0 ? -1.0 : 1.0;
    const Eigen::Vector3d axis = (m & 2) != 0 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitY();
    Eigen::Isometry3d move = Eigen::Isometry3d::Identity();
    if (m < 4) {
      move.translation() = sign * step * axis;
    } else {
      move.linear() = Eigen::AngleAxisd(sign * step / arm, axis).toRotationMatrix();
      move.translation() = p - move.linear() * p;
    }
    return move;
  }

  /// Rays over pad @p i's inner face along its closing direction.
  [[nodiscard]] OraclePatch cast_pad(const Eigen::Isometry3d& T, const GripperGeometry& g,
                                     std::size_t i) const {
    const double side = i == 0 ? -1.0 : 1.0;
    const Eigen::Vector3d dir_g(-side, 0.0, 0.0);  // finger 0 at −x closes along +x
    const Eigen::Vector3d dir = T.linear() * dir_g;
    std::vector<double> gap;
    std::vector<Eigen::Vector3d> point;
    std::vector<Eigen::Vector3d> normal;
    const double range = g.opening + params_.ray_backoff;
    for (int a = 0; a < params_.rays_y; ++a) {
      for (int b = 0; b < params_.rays_z; ++b) {
        const double y = g.finger_width * (static_cast<double>(a) / (params_.rays_y - 1) - 0.5);
        const double z = -g.finger_length * static_cast<double>(b) / (params_.rays_z - 1);
        const Eigen::Vector3d start(side * (0.5 * g.opening + params_.ray_backoff), y, z);
        const auto hit = bvh_.raycast(T * start, dir, 0.0, range);
        if (!hit) continue;
        gap.push_back(hit->distance - params_.ray_backoff);
        const Eigen::Vector3d p_g = start + hit->distance * dir_g;
        point.push_back(p_g);
        Eigen::Vector3d n = T.linear().transpose() * hit->normal;
        if (n.dot(dir_g) > 0.0) n = -n;  // face the finger (shells: any winding)
        normal.push_back(n);
      }
    }
    OraclePatch patch;
    for (std::size_t k = 0; k < gap.size(); ++k) {
      patch.candidates.push_back(point[k]);
      patch.candidate_gaps.push_back(gap[k]);
      patch.candidate_normals.push_back({normal[k]});
    }
    make_patch(patch, -dir_g, g);
    return patch;
  }

  /// The patch of @p patch's candidates: those within patch_depth of the
  /// smallest gap, their centroid and contact normal (@p pad: the pad's
  /// normal, towards the finger; @p g the finger, for its rim).
  void make_patch(OraclePatch& patch, const Eigen::Vector3d& pad, const GripperGeometry& g) const {
    patch.points.clear();
    patch.centroid.setZero();
    if (patch.candidates.empty()) return;
    patch.gap = *std::min_element(patch.candidate_gaps.begin(), patch.candidate_gaps.end());
    std::vector<std::vector<Eigen::Vector3d>> lists;
    std::vector<char> pairable;
    for (std::size_t k = 0; k < patch.candidates.size(); ++k) {
      if (patch.candidate_gaps[k] > patch.gap + params_.patch_depth) continue;
      const Eigen::Vector3d& q = patch.candidates[k];
      patch.points.push_back(q);
      patch.centroid += q;
      const double m = params_.pad_rim_margin;
      const bool rim =
          params_.object_normals_at_pad_rim && (std::fabs(q.y()) >= 0.5 * g.finger_width - m ||
                                                q.z() >= -m || q.z() <= -g.finger_length + m);
      std::vector<Eigen::Vector3d> normals;
      for (const auto& n : patch.candidate_normals[k]) {
        if (!(rim && n == pad)) normals.push_back(n);  // an open edge's pad normal: not at the rim
      }
      if (normals.empty()) normals.push_back(patch.candidate_normals[k].front());
      lists.push_back(std::move(normals));
      pairable.push_back(rim ? 0 : 1);
    }
    patch.centroid /= static_cast<double>(patch.points.size());
    if (params_.object_normals_at_pad_rim) {
      patch.normal = contact_normal(lists, pairable, pad);
    } else {
      std::vector<Eigen::Vector3d> pooled;
      for (const auto& l : lists) pooled.insert(pooled.end(), l.begin(), l.end());
      patch.normal = contact_normal({pooled}, {1}, pad);
    }
  }

  /// Edge contact candidates of pad @p i (see OracleParams::edge_contacts):
  /// each mesh edge clipped to the pad's rectangle, its point nearest to
  /// the pad (the gap is linear along the edge), if in front of the pad
  /// and within patch_depth of the patch's gap; then the patch is remade.
  /// @p local: the mesh's vertices in the gripper frame (Tinv · v).
  void add_edge_contacts(const Eigen::Isometry3d& Tinv, const std::vector<Eigen::Vector3d>& local,
                         const GripperGeometry& g, std::size_t i, OraclePatch& patch) const {
    const double side = i == 0 ? -1.0 : 1.0;
    const Eigen::Vector3d pad(side, 0.0, 0.0);  // the pad's normal, towards finger i
    const double half_w = 0.5 * g.finger_width;
    const auto gap_of = [&](const Eigen::Vector3d& q) { return 0.5 * g.opening - side * q.x(); };
    const double limit = (patch.candidates.empty() ? g.opening : patch.gap) + params_.patch_depth;
    bool added = false;
    for (const detail::MeshEdge& e : edges_.edges) {
      const Eigen::Vector3d& a = local[e.a];
      const Eigen::Vector3d& b = local[e.b];
      if (gap_of(a) > limit && gap_of(b) > limit) continue;  // the gap is linear along the edge
      const auto clipped = detail::clip_to_rectangle(a, b, half_w, g.finger_length);
      if (!clipped) continue;
      const Eigen::Vector3d pa = a + clipped->first * (b - a);
      const Eigen::Vector3d pb = a + clipped->second * (b - a);
      const Eigen::Vector3d q = gap_of(pa) <= gap_of(pb) ? pa : pb;
      const double gq = gap_of(q);
      if (gq < -params_.ray_backoff || gq > limit) continue;
      std::vector<Eigen::Vector3d> normals;
      for (std::uint8_t k = 0; k < e.count; ++k) {
        Eigen::Vector3d n = Tinv.linear() * edges_.normals[e.faces[k]];
        if (n.dot(pad) < -1e-9) {
          if (edges_.closed) continue;  // faces away from the finger: not touched
          n = -n;                       // a shell: either side
        }
        normals.push_back(n);
      }
      if (e.count == 1 && !edges_.closed) normals.push_back(pad);  // an open edge
      if (normals.empty()) continue;
      // An edge (nearly) parallel to the pad touches it along its length:
      // its far end and midpoint too (with object_normals_at_pad_rim, for
      // which the nearest point alone would be an arbitrary end).
      const Eigen::Vector3d far = gap_of(pa) <= gap_of(pb) ? pb : pa;
      const bool along =
          params_.object_normals_at_pad_rim && gap_of(far) - gq <= params_.patch_depth;
      const std::array<Eigen::Vector3d, 3> points{q, 0.5 * (q + far), far};
      for (std::size_t k = 0; k < (along ? 3U : 1U); ++k) {
        const Eigen::Vector3d& point = points[k];
        patch.candidates.push_back(point);
        patch.candidate_gaps.push_back(gap_of(point));
        patch.candidate_normals.push_back(normals);
      }
      added = true;
    }
    if (added) make_patch(patch, pad, g);
  }

  /// The contact normal of a patch with surface normals @p lists (one list
  /// per contact point) against a flat pad whose own normal (towards the
  /// object's side) is @p pad: the direction closest to @p pad among the
  /// normals and, for the lists marked @p pairable, the cones two of a
  /// list's normals span. On a face or a curved surface that is the
  /// best-aligned normal; on a ridge (an object edge against the pad,
  /// normals on both sides) it is the pad's normal itself: the flat pad
  /// presses the edge along its own normal.
  static Eigen::Vector3d contact_normal(const std::vector<std::vector<Eigen::Vector3d>>& lists,
                                        const std::vector<char>& pairable,
                                        const Eigen::Vector3d& pad) {
    Eigen::Vector3d best = pad;  // (replaced: a patch has a point)
    double best_dot = -2.0;
    for (const auto& normals : lists) {
      for (const auto& n : normals) {
        if (n.dot(pad) > best_dot) {
          best = n;
          best_dot = n.dot(pad);
        }
      }
    }
    for (std::size_t l = 0; l < lists.size(); ++l) {
      if (pairable[l] == 0) continue;
      const auto& normals = lists[l];
      for (std::size_t a = 0; a < normals.size(); ++a) {
        for (std::size_t b = a + 1; b < normals.size(); ++b) {
          // pad projected on span{n_a, n_b}: inside the cone iff both
          // coefficients are positive.
          const Eigen::Vector3d& na = normals[a];
          const Eigen::Vector3d& nb = normals[b];
          const double c = na.dot(nb);
          if (c > 0.9998) continue;  // the same facet
          const double pa = pad.dot(na);
          const double pb = pad.dot(nb);
          const double det = 1.0 - c * c;
          const double ca = (pa - c * pb) / det;
          const double cb = (pb - c * pa) / det;
          if (!(ca > 0.0 && cb > 0.0)) continue;
          const Eigen::Vector3d q = (ca * na + cb * nb).normalized();
          if (q.dot(pad) > best_dot) {
            best = q;
            best_dot = q.dot(pad);
          }
        }
      }
    }
    return best;
  }

  /// Steps 3 of the file comment for the six load directions.
  OracleVerdict load_verdict(const Eigen::Isometry3d& T, const GripperGeometry& g,
                             OracleResult& r) const {
    const Eigen::Vector3d com = rigid_inverse(T) * com_;
    const Eigen::Vector3d p = 0.5 * (r.patch[0].centroid + r.patch[1].centroid);
    const Eigen::Vector3d lever = com - p;
    double rho = 0.0;
    std::size_t count = 0;
    for (const auto& patch : r.patch) {
      for (const auto& q : patch.points) {
        rho += Eigen::Vector2d(q.y() - patch.centroid.y(), q.z() - patch.centroid.z()).norm();
        ++count;
      }
    }
    rho /= static_cast<double>(std::max<std::size_t>(count, 1));
    const double F = g.max_finger_force;
    const double mu = params_.friction;
    const double W = params_.pull_factor * mass_ * params_.gravity_reference;
    // Normal forces N_i = F / cos α_i and their tangential parts (the wedge
    // forces) at the patch centroids, with their torque about p.
    double normal_sum = 2.0 * F;
    Eigen::Vector3d wedge = Eigen::Vector3d::Zero();
    Eigen::Vector3d wedge_torque = Eigen::Vector3d::Zero();
    if (params_.wedge_forces) {
      normal_sum = 0.0;
      for (const auto& patch : r.patch) {
        const double cos_a = std::max(std::fabs(patch.normal.x()), 1e-6);
        const double N = F / cos_a;
        normal_sum += N;
        // The pad presses the object along −normal; its part ⊥ x.
        const Eigen::Vector3d w(0.0, -N * patch.normal.y(), -N * patch.normal.z());
        wedge += w;
        if (params_.wedge_torque) wedge_torque += (patch.centroid - p).cross(w);
      }
    }
    static constexpr std::array<std::array<double, 3>, 6> directions{
        {{0, 0, 1}, {0, 0, -1}, {1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}}};
    const double width = std::fabs(r.patch[1].centroid.x() - r.patch[0].centroid.x());
    OracleVerdict verdict = OracleVerdict::holds;
    for (const auto& d : directions) {
      const Eigen::Vector3d load = W * Eigen::Vector3d(d[0], d[1], d[2]);
      const Eigen::Vector3d f = load + wedge;
      const double ft = Eigen::Vector2d(f.y(), f.z()).norm();
      const Eigen::Vector3d tau = lever.cross(load) + wedge_torque;
      const double tx = std::fabs(tau.x());
      const double tn = Eigen::Vector2d(tau.y(), tau.z()).norm();
      double excess = 0.0;  // τ_⊥ beyond what the normal forces carry
      if (tn > 0.0) {
        const Eigen::Vector3d v =
            Eigen::Vector3d::UnitX().cross(Eigen::Vector3d(0.0, tau.y(), tau.z()) / tn);
        // The pads' centres of pressure may lie anywhere on their patches
        // (the free object turns until the squeeze is collinear): the normal
        // forces carry a moment up to F times the patches' mean extent along v.
        const auto extent = [&v](const OraclePatch& patch) {
          double lo = 1e300;
          double hi = -1e300;
          for (const auto& q : patch.points) {
            lo = std::min(lo, q.dot(v));
            hi = std::max(hi, q.dot(v));
          }
          return hi - lo;
        };
        const double capacity = 0.5 * F * (extent(r.patch[0]) + extent(r.patch[1]));
        r.torque_use = std::max(r.torque_use, tn / std::max(capacity, 1e-12));
        excess = std::max(0.0, tn - capacity);
      }
      // Friction shared by the tangential load, the torsion about x and the
      // rest of τ_⊥ (opposite friction forces at the two pads, width apart).
      const double a = ft / (mu * normal_sum);
      const double b = tx / std::max(mu * normal_sum * rho, 1e-12);
      const double c = excess / std::max(0.5 * mu * normal_sum * width, 1e-12);
      const double use = a * a + b * b + c * c;
      r.friction_use = std::max(r.friction_use, use);
      if (use > 1.0 && verdict == OracleVerdict::holds) {
        verdict = c > 0.0 ? OracleVerdict::torque : OracleVerdict::force;
        r.failed_direction = static_cast<int>(&d - directions.data());
      }
    }
    return verdict;
  }

  OracleParams params_;
  TriangleBvh bvh_;
  detail::MeshEdges edges_;
  double mass_;
  Eigen::Vector3d com_;
};

/// Cohen's κ of two binary labelings given as a 2 × 2 count table
/// n[a][b] (a: first rater's label, b: second's): κ = (p_o − p_e) / (1 − p_e),
/// p_o the observed agreement, p_e the agreement expected by chance from
/// the marginals. 1 when both raters are constant and agree (p_e = 1).
inline double cohens_kappa(const std::array<std::array<std::size_t, 2>, 2>& n) {
  const double total = static_cast<double>(n[0][0] + n[0][1] + n[1][0] + n[1][1]);
  if (!(total > 0.0)) return 0.0;
  const double po = static_cast<double>(n[0][0] + n[1][1]) / total;
  const double a1 = static_cast<double>(n[1][0] + n[1][1]) / total;
  const double b1 = static_cast<double>(n[0][1] + n[1][1]) / total;
  const double pe = a1 * b1 + (1.0 - a1) * (1.0 - b1);
  return pe >= 1.0 ? 1.0 : (po - pe) / (1.0 - pe);
}

}  // namespace afford::ode
