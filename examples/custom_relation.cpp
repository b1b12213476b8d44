// SPDX-License-Identifier: MIT
// A user-defined feature relation and action plugged into afford's learning:
// a first-order "curvature" relation with one parameter (the principal
// curvature κ at a surface point, 1/m) and a "push" action with two tools.
// Both model the concepts, so combination (Alg. 1), Scott thresholds, the
// exact neighbourhood analysis (Alg. 2), the database and its file format
// work unchanged.
#include <Eigen/Geometry>
#include <array>
#include <cstdio>
#include <string_view>
#include <vector>

#include "afford/core/pose.hpp"
#include "afford/core/random.hpp"
#include "afford/learning/combine.hpp"
#include "afford/learning/database.hpp"
#include "afford/learning/neighbourhood.hpp"
#include "afford/learning/thresholds.hpp"

// The relation: a frame and a fixed-size parameter vector whose metric kinds
// are known at compile time (relation_traits reads these members).
struct CurvatureRelation {
  static constexpr int order = 1;
  static constexpr std::string_view name = "curvature";
  static constexpr bool has_boundary = false;
  static constexpr bool has_boundary_direction = false;
  static constexpr std::array<afford::ParameterKind, 1> parameter_kinds{
      afford::ParameterKind::length};  // |Δκ|
  static constexpr std::array<std::string_view, 1> parameter_names{"kappa"};
  Eigen::Isometry3d T_world_relation = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 1, 1> parameters = Eigen::Matrix<double, 1, 1>::Zero();
};

// The action: a pose, a discrete kind and an evaluation (did it move?).
struct Push {
  Eigen::Isometry3d T_world_tool = Eigen::Isometry3d::Identity();
  int tool = 0;  // 0 = finger, 1 = spatula
  bool moved = false;
  [[nodiscard]] Eigen::Isometry3d pose() const { return T_world_tool; }
  [[nodiscard]] int kind() const { return tool; }
  [[nodiscard]] double evaluation() const { return moved ? 1.0 : 0.0; }
};

static_assert(afford::FeatureRelation<CurvatureRelation>,
              "CurvatureRelation must model FeatureRelation");
static_assert(afford::Action<Push>, "Push must model Action");
static_assert(afford::ThresholdPolicy<afford::Scott, CurvatureRelation, Push>);

int main() {
  // A toy object: relations on a sphere of radius 5 cm (κ = 20) and a flat
  // patch (κ = 0); pushes succeed when applied along the normal of the flat part.
  afford::RandomStream rng(7);
  std::vector<CurvatureRelation> relations(300);
  for (auto& r : relations) {
    const bool flat = rng.uniform() < 0.5;
    const Eigen::Vector3d n =
        flat ? Eigen::Vector3d::UnitZ()
             : Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized();
    const Eigen::Vector3d c =
        flat ? Eigen::Vector3d(rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), 0.0)
             : Eigen::Vector3d(0.0, 0.0, 0.1) + 0.05 * n;
    r.T_world_relation = afford::make_pose(c, n, Eigen::Vector3d::UnitX());
    r.parameters[0] = flat ? rng.normal(0.0, 0.5) : rng.normal(20.0, 0.5);
  }
  std::vector<Push> pushes(400);
  for (auto& p : pushes) {
    const Eigen::Vector3d at(rng.uniform(-0.06, 0.06), rng.uniform(-0.06, 0.06),
                             rng.uniform(0.0, 0.15));
    const Eigen::Vector3d dir =
        Eigen::Vector3d(rng.normal(0, 0.3), rng.normal(0, 0.3), -1.0).normalized();
    p.T_world_tool = afford::make_pose(at, dir, Eigen::Vector3d::UnitX());
    p.tool = static_cast<int>(rng.below(2));
    p.moved = at.z() < 0.03 && dir.z() < -0.9 && rng.uniform() < 0.8;
  }

  afford::CombineOptions co;
  co.particles = 5000;
  co.seed = 1;
  const auto particles = afford::combine<CurvatureRelation, Push>(relations, pushes, co);
  const auto analysis = afford::analyse<CurvatureRelation, Push>(
      std::span<const afford::Particle<CurvatureRelation, Push>>(particles), afford::Scott{1.0});
  const afford::ActionPerceptionDB<CurvatureRelation, Push> db(particles, analysis.neighbourhoods,
                                                               analysis.thresholds);
  std::printf("particles %zu, thresholds", particles.size());
  for (Eigen::Index d = 0; d < analysis.thresholds.size(); ++d) {
    std::printf(" %.4g", analysis.thresholds[d]);
  }
  std::size_t best = 0;
  for (std::size_t i = 1; i < particles.size(); ++i) {
    const auto& a = analysis.neighbourhoods[i];
    const auto& b = analysis.neighbourhoods[best];
    if (a.probability > b.probability || (a.probability == b.probability && a.support > b.support))
      best = i;
  }
  std::printf("\nbest particle: kappa %.2f, P %.3f, s %u\n", particles[best].parameters[0],
              analysis.neighbourhoods[best].probability, analysis.neighbourhoods[best].support);
  const auto q = db.query(particles[best]);
  std::printf("its database query: s %u, P %.3f\n", q.support, q.probability);
  return 0;
}
