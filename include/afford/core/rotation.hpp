// SPDX-License-Identifier: MIT
/// @file
/// The rotation distance of eq. 12, made robust: θ = 2·acos(min(1, |⟨q1, q2⟩|)).
#pragma once

#include <Eigen/Geometry>
#include <cmath>

#include "afford/core/error.hpp"

namespace afford {

/// θ of eq. 12 from the quaternion dot product ⟨q_i, q_k⟩ (in this order of
/// operations: the one expression every exact neighbourhood test uses, so
/// the index trees and the brute force decide ties alike).
inline double rotation_distance_from_dot(double dot) {
  return 2.0 * std::acos(std::fmin(1.0, std::fabs(dot)));
}

/// Angle of the relative rotation between two unit quaternions, in [0, π].
///
/// Implements eq. 12 with the absolute value of the inner product so that q
/// and −q (the same rotation) are at distance 0, and the clamp to 1 so that
/// rounding never yields NaN. This exact expression is the neighbourhood
/// predicate of the learning code: keep it bit-for-bit stable.
/// @param qw1,qx1,qy1,qz1 first quaternion components (unit norm)
/// @param qw2,qx2,qy2,qz2 second quaternion components (unit norm)
inline double rotation_distance(double qw1, double qx1, double qy1, double qz1, double qw2,
                                double qx2, double qy2, double qz2) {
  return rotation_distance_from_dot(qw1 * qw2 + qx1 * qx2 + qy1 * qy2 + qz1 * qz2);
}

/// @overload for Eigen quaternions (need not be normalised by the caller if
/// they already are; no normalisation is done here).
inline double rotation_distance(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  AFFORD_ASSERT(std::fabs(a.squaredNorm() - 1.0) < 1e-6 && std::fabs(b.squaredNorm() - 1.0) < 1e-6,
                "rotation_distance: quaternions must have unit norm");
  return rotation_distance(a.w(), a.x(), a.y(), a.z(), b.w(), b.x(), b.y(), b.z());
}

/// Precise relative angle for two unit quaternions, accurate near 0 and π
/// (uses atan2 of the vector and scalar part of q1⁻¹q2). Use it where
/// accuracy matters more than agreement with the eq. 12 predicate, e.g. for
/// slip angles in the simulator.
inline double rotation_angle_between(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  AFFORD_ASSERT(std::fabs(a.squaredNorm() - 1.0) < 1e-6 && std::fabs(b.squaredNorm() - 1.0) < 1e-6,
                "rotation_angle_between: quaternions must have unit norm");
  const Eigen::Quaterniond r = a.conjugate() * b;
  return 2.0 * std::atan2(r.vec().norm(), std::fabs(r.w()));
}

}  // namespace afford
