// SPDX-License-Identifier: MIT
/// @file
/// Robust grasp evaluation under pose noise (Dex-Net's robust quality idea):
/// each grasp is simulated at K poses perturbed by seeded Gaussian noise;
/// the mean success is a robust E in [0, 1], and the share of perturbed
/// verdicts that differ from the unperturbed one is the label's flip rate
/// (docs/simulator.md, "Label noise").
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "afford/action/grasp.hpp"
#include "afford/core/error.hpp"
#include "afford/core/random.hpp"
#include "afford/simulation/grasp_simulator.hpp"

namespace afford::ode {

/// Gaussian pose noise in the gripper frame: T' = T · Δ with
/// Δ = (exp([ω]×), δ), δ ~ N(0, translation² I₃) metres and
/// ω ~ N(0, rotation² I₃) radians (rotation vector). trials ≥ 1 perturbed
/// poses per grasp.
struct PoseNoise {
  double translation = 0.0;  ///< m, standard deviation per axis
  double rotation = 0.0;     ///< rad, standard deviation per axis of the rotation vector
  std::size_t trials = 8;    ///< perturbed poses per grasp

  /// @throws afford::invalid_argument naming the bad field.
  void validate() const {
    if (!(translation >= 0.0) || !std::isfinite(translation)) {
      throw invalid_argument("PoseNoise: field 'translation' must be >= 0 and finite");
    }
    if (!(rotation >= 0.0) || !std::isfinite(rotation)) {
      throw invalid_argument("PoseNoise: field 'rotation' must be >= 0 and finite");
    }
    if (trials < 1 || trials > 10000) {
      throw invalid_argument("PoseNoise: field 'trials' must be in [1, 10000]");
    }
  }
};

/// @p T perturbed by one draw of @p noise from @p rng (see PoseNoise).
inline Eigen::Isometry3d perturb_pose(const Eigen::Isometry3d& T, const PoseNoise& noise,
                                      RandomStream& rng) {
  Eigen::Vector3d d;
  Eigen::Vector3d w;
  for (int k = 0; k < 3; ++k) d[k] = rng.normal(0.0, noise.translation);
  for (int k = 0; k < 3; ++k) w[k] = rng.normal(0.0, noise.rotation);
  Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();
  const double angle = w.norm();
  if (angle > 0.0) delta.linear() = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
  delta.translation() = d;
  Eigen::Isometry3d out = T * delta;
  // Re-orthonormalise (the simulator checks the rotation to 1e-6).
  const Eigen::Quaterniond q(out.linear());
  out.linear() = q.normalized().toRotationMatrix();
  return out;
}

/// Robust evaluation of a batch: robust_e[i] is the mean E over the
/// perturbed poses of grasp i whose verdict is usable_for_training (the
/// unperturbed E when none is). A flip is a perturbed verdict (usable) whose
/// E differs from the unperturbed verdict's (usable); counted over all
/// grasps and over those whose unperturbed outcome is not `collision`.
struct RobustResult {
  std::vector<double> robust_e;
  std::size_t compared = 0;               ///< perturbed verdicts compared
  std::size_t flips = 0;                  ///< of those, differing in E
  std::size_t compared_noncolliding = 0;  ///< the same, unperturbed outcome != collision
  std::size_t flips_noncolliding = 0;
};

/// Simulates @p noise.trials perturbed copies of every grasp of @p grasps
/// (unperturbed outcomes @p base, same order) on @p object. Perturbation k of
/// grasp i draws from RandomStream(seed, {"posenoise", key, i, k}), so the
/// result is the same for any @p threads.
/// @throws afford::invalid_argument for invalid noise or mismatched sizes.
template <GraspSimulator S>
RobustResult evaluate_robust(const S& prototype, const typename S::object_type& object,
                             std::span<const Grasp> grasps, std::span<const GraspOutcome> base,
                             const PoseNoise& noise, std::uint64_t seed, std::uint64_t key,
                             unsigned threads = 0) {
  noise.validate();
  if (base.size() != grasps.size()) {
    throw invalid_argument("evaluate_robust: base outcomes and grasps differ in number");
  }
  const std::size_t K = noise.trials;
  std::vector<Grasp> perturbed(grasps.size() * K);
  for (std::size_t i = 0; i < grasps.size(); ++i) {
    for (std::size_t k = 0; k < K; ++k) {
      RandomStream rng(seed, {0x706f73656e6f6973ULL /* "posenois" */, key, i, k});
      Grasp g = grasps[i];
      g.T_world_gripper = perturb_pose(g.T_world_gripper, noise, rng);
      g.outcome = GraspOutcome::unevaluated;
      perturbed[i * K + k] = g;
    }
  }
  const auto results =
      evaluate_batch(prototype, object, std::span<const Grasp>(perturbed), threads);
  RobustResult out;
  out.robust_e.resize(grasps.size());
  for (std::size_t i = 0; i < grasps.size(); ++i) {
    std::size_t usable = 0;
    std::size_t success = 0;
    const bool base_usable = usable_for_training(base[i]);
    const double e0 = evaluation_of(base[i]);
    for (std::size_t k = 0; k < K; ++k) {
      const GraspOutcome o = results[i * K + k].outcome;
      if (!usable_for_training(o)) continue;
      ++usable;
      success += o == GraspOutcome::success ? 1U : 0U;
      if (!base_usable) continue;
      const bool flip = evaluation_of(o) != e0;
      ++out.compared;
      out.flips += flip ? 1U : 0U;
      if (base[i] != GraspOutcome::collision) {
        ++out.compared_noncolliding;
        out.flips_noncolliding += flip ? 1U : 0U;
      }
    }
    out.robust_e[i] = usable > 0 ? static_cast<double>(success) / static_cast<double>(usable) : e0;
  }
  return out;
}

}  // namespace afford::ode
