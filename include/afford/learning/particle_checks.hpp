// SPDX-License-Identifier: MIT
/// @file
/// Checks of a particle's values for meaning, not just form, where particles
/// enter from files (particle CSV, database file): finite coordinates within
/// a sane range, parameters within their kind's range, a unit quaternion, a
/// known action kind and E within the action type's range (action_limits).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <string>

#include "afford/core/angles.hpp"
#include "afford/core/concepts.hpp"
#include "afford/core/error.hpp"
#include "afford/learning/particle.hpp"

namespace afford {

/// The largest |coordinate| (metres) and |length parameter| a particle may
/// carry: far beyond any graspable object, yet small enough that variances
/// (Scott's thresholds, eq. 16) stay finite.
inline constexpr double max_particle_coordinate = 1000.0;
/// How far from 1 a stored quaternion's norm may be (10 significant digits,
/// as other tools commonly write them, stay well within it).
inline constexpr double quaternion_unit_tolerance = 1e-6;
/// Slack on the angle ranges [0, π] and [−π, π] for rounded decimal files.
inline constexpr double angle_range_tolerance = 1e-6;

/// One defect of a particle: the field and what is wrong with it.
struct ParticleDefect {
  std::string field;   ///< "x", "qw", "a1", "gripper", "E", …
  std::string reason;  ///< e.g. "must be in [0, 1], got 2"
};

namespace detail {
inline std::string format_g(double v) { return format_number(v); }
}  // namespace detail

/// The first defect of @p p's values, or an empty field when there is none.
/// Checks, in order: x, y, z finite with |·| ≤ max_particle_coordinate; the
/// quaternion's norm within quaternion_unit_tolerance of 1; each parameter
/// finite and within its kind's range (length [0, max_particle_coordinate],
/// angle [0, π], azimuth [−π, π], angles with angle_range_tolerance); kind in
/// [0, action_limits<A>::kind_count); E within action_limits<A>.
template <FeatureRelation R, Action A>
ParticleDefect particle_defect(const Particle<R, A>& p) {
  using detail::format_g;
  const char* axes[3] = {"x", "y", "z"};
  for (int c = 0; c < 3; ++c) {
    const double v = p.position[c];
    if (!std::isfinite(v) || std::fabs(v) > max_particle_coordinate) {
      return {axes[c], "must be finite with |value| <= " + format_g(max_particle_coordinate) +
                           " m, got " + format_g(v)};
    }
  }
  const double n = p.rotation.coeffs().norm();
  if (!std::isfinite(n) || std::fabs(n - 1.0) > quaternion_unit_tolerance) {
    return {"qw", "quaternion (qw, qx, qy, qz) must have unit norm, has norm " + format_g(n)};
  }
  for (std::size_t j = 0; j < relation_traits<R>::parameter_count; ++j) {
    const double v = p.parameters[static_cast<Eigen::Index>(j)];
    double lo = 0.0;
    double hi = max_particle_coordinate;
    switch (relation_traits<R>::parameter_kinds[j]) {
      case ParameterKind::length:
        break;
      case ParameterKind::angle:
        lo = -angle_range_tolerance;
        hi = pi + angle_range_tolerance;
        break;
      case ParameterKind::azimuth:
        lo = -pi - angle_range_tolerance;
        hi = pi + angle_range_tolerance;
        break;
    }
    if (!std::isfinite(v) || v < lo || v > hi) {
      return {std::string(relation_traits<R>::parameter_names[j]),
              "must be in [" + format_g(lo) + ", " + format_g(hi) + "], got " + format_g(v)};
    }
  }
  constexpr int kinds = action_limits<A>::kind_count;
  if (p.kind < 0 || p.kind >= kinds) {
    return {"gripper", "unknown action kind " + std::to_string(p.kind) + ", known kinds are 0.." +
                           std::to_string(kinds - 1)};
  }
  constexpr double lo = action_limits<A>::min_evaluation;
  constexpr double hi = action_limits<A>::max_evaluation;
  if (!(p.evaluation >= lo && p.evaluation <= hi)) {
    return {"E", "must be in [" + format_g(lo) + ", " + format_g(hi) + "], got " +
                     format_g(p.evaluation)};
  }
  return {};
}

}  // namespace afford
