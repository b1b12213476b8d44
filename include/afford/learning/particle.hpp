// SPDX-License-Identifier: MIT
/// @file
/// The particle ρ = ρP × ρA of the paper (eq. 4–6): the perception parameters
/// of one feature relation, the action pose expressed in the relation's frame,
/// the action kind and the evaluation E, plus where it came from.
///
/// A particle is generic over the relation type R (afford::FeatureRelation)
/// and the action type A (afford::Action): a user's own relation and action
/// types get combination, analysis, the database and its file format for free
/// (see examples/custom_relation.cpp). The types are tags: the particle stores
/// plain numbers only, never an R or an A.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "afford/core/concepts.hpp"

namespace afford {

/// Number of distance dimensions of a particle of relation R (eq. 13):
/// x, y, z, the rotation angle, then one per relation parameter.
template <FeatureRelation R>
inline constexpr std::size_t distance_dimension = 4 + relation_traits<R>::parameter_count;

/// One particle ρ (eq. 6): {SE(3)_AP, α…, d1, E}.
///
/// Invariants: @ref rotation is a unit quaternion (combine() normalises it and
/// makes w ≥ 0; particles read from files keep the values as written, the
/// neighbourhood predicate uses them raw, exactly like the brute-force reference);
/// @ref parameters holds relation_traits<R>::parameter_names in order.
/// @tparam R the relation type the perception part comes from
/// @tparam A the action type the action part comes from
template <FeatureRelation R, Action A>
struct Particle {
  using relation_type = R;
  using action_type = A;
  /// Fixed-size vector of the relation's parameters (size 0 for order-1 relations).
  using parameter_vector = typename relation_traits<R>::parameter_vector;
  static constexpr std::size_t parameter_count = relation_traits<R>::parameter_count;
  static constexpr std::size_t dimension = distance_dimension<R>;

  /// ρP: the relation's parameters α1, α2, (α3, α4,) d1 in the relation's order.
  parameter_vector parameters = parameter_vector::Zero();
  /// Action position in the relation frame (translation of T_relation_action), metres.
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  /// Action rotation in the relation frame (rotation of T_relation_action).
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  /// Action kind (gripper template id). Particles of different kinds are never neighbours.
  int kind = 0;
  /// E: the action's evaluation (0 or 1 for grasps).
  double evaluation = 0.0;
  /// Index of the origin relation in the list combine() drew from.
  std::uint32_t relation_index = 0;
  /// Index of the origin action in the list combine() drew from (the voting
  /// scheme, Alg. 3, projects predictions back to it).
  std::uint32_t action_index = 0;
  /// Object the particle was made from (two-stage analysis, CSV `object`).
  std::int32_t object = 0;

  /// T_relation_action as an isometry (normalises a copy of the quaternion).
  [[nodiscard]] Eigen::Isometry3d relative_pose() const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = rotation.normalized().toRotationMatrix();
    T.translation() = position;
    return T;
  }
};

/// Support s_k and probability P_k of one particle (eq. 8–9) or of one query
/// against a database.
struct Neighbourhood {
  /// s_k = |A_k|, the number of particles in the neighbourhood (itself included
  /// when the particle belongs to the analysed set).
  std::uint32_t support = 0;
  /// P_k = mean E over A_k; NaN when support is 0 (a query that found nothing).
  double probability = 0.0;
};

/// A plain action: a pose, a kind and an evaluation. It models
/// afford::Action and serves where no richer action type is at hand (the CLI,
/// particles read from CSV files, tests).
struct PoseAction {
  Eigen::Isometry3d T_world_action = Eigen::Isometry3d::Identity();
  int template_id = 0;
  double outcome = 0.0;

  [[nodiscard]] Eigen::Isometry3d pose() const { return T_world_action; }
  [[nodiscard]] int kind() const { return template_id; }
  [[nodiscard]] double evaluation() const { return outcome; }
};
static_assert(Action<PoseAction>);

}  // namespace afford
