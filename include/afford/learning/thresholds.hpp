// SPDX-License-Identifier: MIT
/// @file
/// Threshold policies of the neighbourhood analysis (eq. 14–16): how the
/// threshold vector t (distance order x, y, z, rotation, parameters…) is
/// chosen for a particle set.
///
/// A policy is a type with a member template
/// `threshold_vector<R> thresholds<R, A>(std::span<const Particle<R, A>>) const`
/// (the concept afford::ThresholdPolicy). Two ship with the library:
/// afford::Manual (eq. 14) and afford::Scott (eq. 15–16).
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <array>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "afford/core/angles.hpp"
#include "afford/core/concepts.hpp"
#include "afford/core/error.hpp"
#include "afford/learning/metric.hpp"
#include "afford/learning/particle.hpp"

namespace afford {

/// A threshold policy for particles of relation R and action A.
///
/// Example (a policy that always answers the same vector):
/// @code
/// struct Fixed {
///   std::vector<double> t;
///   template <afford::FeatureRelation R, afford::Action A>
///   afford::threshold_vector<R> thresholds(std::span<const afford::Particle<R, A>>) const {
///     return Eigen::Map<const afford::threshold_vector<R>>(t.data());
///   }
/// };
/// @endcode
template <class P, class R, class A>
concept ThresholdPolicy = FeatureRelation<R> && Action<A> &&
    requires(const P& p, std::span<const Particle<R, A>> s) {
  { p.template thresholds<R, A>(s) } -> std::convertible_to<threshold_vector<R>>;
};

/// Names of the distance components of R, in distance order:
/// "x", "y", "z", "rotation", then the relation's parameter names.
template <FeatureRelation R>
std::array<std::string_view, distance_dimension<R>> threshold_names() {
  std::array<std::string_view, distance_dimension<R>> n{};
  n[0] = "x";
  n[1] = "y";
  n[2] = "z";
  n[3] = "rotation";
  for (std::size_t j = 0; j < relation_traits<R>::parameter_count; ++j) {
    n[4 + j] = relation_traits<R>::parameter_names[j];
  }
  return n;
}

/// Checks a threshold vector: every component positive (> 0) and not NaN
/// (+∞ is allowed: that component then never separates two particles).
/// @throws afford::invalid_argument naming the first bad component.
template <FeatureRelation R>
void validate_thresholds(const threshold_vector<R>& t) {
  const auto names = threshold_names<R>();
  for (std::size_t d = 0; d < distance_dimension<R>; ++d) {
    const double v = t[static_cast<Eigen::Index>(d)];
    if (!(v > 0.0)) {
      throw invalid_argument("threshold '" + std::string(names[d]) + "' must be > 0, got " +
                             format_number(v));
    }
  }
}

/// Sane manual base thresholds for R (used by Manual when its base is empty
/// and by the CLI's `--threshold manual:M`): 1 cm on x, y, z (a third of the
/// SidePinch opening), 0.35 rad (20°, about two of the 32 candidate roll steps)
/// on the rotation, 0.2 rad (11°) on plain angles α1, α2, 0.35 rad on azimuths
/// α3, α4 and 1 cm on lengths d1.
template <FeatureRelation R>
threshold_vector<R> default_manual_thresholds() {
  threshold_vector<R> t;
  t[0] = t[1] = t[2] = 0.01;
  t[3] = 0.35;
  for (std::size_t j = 0; j < relation_traits<R>::parameter_count; ++j) {
    const ParameterKind k = relation_traits<R>::parameter_kinds[j];
    t[static_cast<Eigen::Index>(4 + j)] = k == ParameterKind::length  ? 0.01
                                          : k == ParameterKind::angle ? 0.2
                                                                      : 0.35;
  }
  return t;
}

/// Manual thresholds (eq. 14): t = M_m · t_manual.
/// Invariant: @ref base is empty (use default_manual_thresholds<R>()) or has
/// distance_dimension<R> entries in distance order.
struct Manual {
  /// t_manual in distance order; empty = default_manual_thresholds<R>().
  std::vector<double> base;
  /// M_m, the scalar multiplier.
  double multiplier = 1.0;

  /// @throws afford::invalid_argument when base has the wrong size or a
  /// resulting component is not positive.
  template <FeatureRelation R, Action A>
  threshold_vector<R> thresholds(std::span<const Particle<R, A>> /*particles*/) const {
    threshold_vector<R> t = default_manual_thresholds<R>();
    if (!base.empty()) {
      if (base.size() != distance_dimension<R>) {
        throw invalid_argument("Manual thresholds: expected " +
                               std::to_string(distance_dimension<R>) + " values for " +
                               std::string(relation_traits<R>::name) + ", got " +
                               std::to_string(base.size()));
      }
      for (std::size_t d = 0; d < base.size(); ++d) t[static_cast<Eigen::Index>(d)] = base[d];
    }
    t *= multiplier;
    validate_thresholds<R>(t);
    return t;
  }
};

/// Per-dimension spread σ̂_j used by Scott's rule, in distance order:
/// x, y, z and plain parameters: sample standard deviation (ddof = 1);
/// rotation: RMS angle to the chordal mean rotation (the principal
/// eigenvector of Σ q qᵀ); azimuths: RMS wrapped deviation from the circular
/// mean. Matches the reference implementations' threshold script.
/// @throws afford::invalid_argument for fewer than 2 particles.
template <FeatureRelation R, Action A>
threshold_vector<R> scott_spread(std::span<const Particle<R, A>> p) {
  const std::size_t n = p.size();
  if (n < 2) throw invalid_argument("Scott thresholds need at least 2 particles");
  const double nd = static_cast<double>(n);
  auto sample_std = [&](auto&& get) {
    double mean = 0.0;
    for (const auto& x : p) mean += get(x);
    mean /= nd;
    double ss = 0.0;
    for (const auto& x : p) {
      const double d = get(x) - mean;
      ss += d * d;
    }
    return std::sqrt(ss / (nd - 1.0));
  };
  threshold_vector<R> s;
  for (int c = 0; c < 3; ++c) s[c] = sample_std([c](const auto& x) { return x.position[c]; });
  // Chordal mean rotation: principal eigenvector of Σ q qᵀ (sign-invariant).
  Eigen::Matrix4d qq = Eigen::Matrix4d::Zero();
  for (const auto& x : p) {
    const Eigen::Vector4d q(x.rotation.w(), x.rotation.x(), x.rotation.y(), x.rotation.z());
    qq += q * q.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(qq);
  const Eigen::Vector4d qbar = eig.eigenvectors().col(3);
  double ss = 0.0;
  for (const auto& x : p) {
    const double dot = x.rotation.w() * qbar[0] + x.rotation.x() * qbar[1] +
                       x.rotation.y() * qbar[2] + x.rotation.z() * qbar[3];
    const double th = 2.0 * std::acos(std::fmin(1.0, std::fabs(dot)));
    ss += th * th;
  }
  s[3] = std::sqrt(ss / nd);
  for (std::size_t j = 0; j < relation_traits<R>::parameter_count; ++j) {
    const auto jj = static_cast<Eigen::Index>(j);
    if (relation_traits<R>::parameter_kinds[j] == ParameterKind::azimuth) {
      double sn = 0.0;
      double cs = 0.0;
      for (const auto& x : p) {
        sn += std::sin(x.parameters[jj]);
        cs += std::cos(x.parameters[jj]);
      }
      const double mu = std::atan2(sn / nd, cs / nd);
      double sq = 0.0;
      for (const auto& x : p) {
        double d = std::fmod(std::fabs(x.parameters[jj] - mu), two_pi);
        d = std::fmin(d, two_pi - d);
        sq += d * d;
      }
      s[static_cast<Eigen::Index>(4 + j)] = std::sqrt(sq / nd);
    } else {
      s[static_cast<Eigen::Index>(4 + j)] =
          sample_std([jj](const auto& x) { return x.parameters[jj]; });
    }
  }
  return s;
}

/// Scott's rule (eq. 15–16): t_j = M_s · n^(−1/(d+4)) · σ̂_j with n particles,
/// d = distance_dimension<R> and σ̂_j from scott_spread(). As n grows the
/// thresholds shrink; M_s sets the neighbourhood size (median support).
struct Scott {
  /// M_s, the scalar multiplier.
  double multiplier = 1.0;

  /// @throws afford::invalid_argument for fewer than 2 particles or a
  /// degenerate dimension (σ̂_j = 0 gives a zero threshold).
  template <FeatureRelation R, Action A>
  threshold_vector<R> thresholds(std::span<const Particle<R, A>> particles) const {
    const double d = static_cast<double>(distance_dimension<R>);
    const double factor =
        multiplier * std::pow(static_cast<double>(particles.size()), -1.0 / (d + 4.0));
    threshold_vector<R> t = factor * scott_spread<R, A>(particles);
    validate_thresholds<R>(t);
    return t;
  }
};

}  // namespace afford
