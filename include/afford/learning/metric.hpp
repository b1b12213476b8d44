// SPDX-License-Identifier: MIT
/// @file
/// The element-wise particle distance of eq. 11–13 and the neighbourhood
/// predicate of eq. 7, generated at compile time from the relation's
/// parameter kinds.
///
/// Distance order (also the order of every threshold vector and of the CLI's
/// `--thresholds`): |Δx|, |Δy|, |Δz|, θ = 2·acos(min(1, |⟨q_i, q_k⟩|)), then
/// one entry per relation parameter: |Δ| for lengths and plain angles,
/// min(|Δ|, 2π − |Δ|) for azimuths. Two particles are neighbours iff they
/// have the same kind and every component is strictly below its threshold.
/// The expressions are kept bit-for-bit stable (the same operations in the
/// same order as the brute-force reference), so supports agree to the
/// particle with any implementation of eq. 7 that evaluates it this way.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <type_traits>
#include <utility>

#include "afford/core/angles.hpp"
#include "afford/core/concepts.hpp"
#include "afford/core/rotation.hpp"
#include "afford/learning/particle.hpp"

namespace afford {

/// The per-dimension metrics of eq. 13. They are chosen at compile time by
/// each relation parameter's ParameterKind (metric_for): the index trees
/// prune with exactly these two shapes, so a relation brings its own
/// parameters through FeatureRelation, not its own metric.
/// |Δ|: lengths (x, y, z, d1) and angles in [0, π] (α1, α2).
struct LinearMetric {
  static double distance(double a, double b) { return std::fabs(a - b); }
};

/// min(|Δ|, 2π − |Δ|): azimuths in (−π, π] (α3, α4).
struct AzimuthMetric {
  static double distance(double a, double b) { return azimuth_distance(a, b); }
};

/// The metric type of one parameter kind.
template <ParameterKind K>
using metric_for = std::conditional_t<K == ParameterKind::azimuth, AzimuthMetric, LinearMetric>;

/// Threshold vector t of relation R in distance order (x, y, z, rotation, parameters…).
template <FeatureRelation R>
using threshold_vector = Eigen::Matrix<double, static_cast<int>(distance_dimension<R>), 1>;

/// Compile-time description of a particle distance for relation R (eq. 13).
/// @tparam R the relation type; its parameter kinds pick the metrics
template <FeatureRelation R>
struct ParticleMetric {
  static constexpr std::size_t parameter_count = relation_traits<R>::parameter_count;
  static constexpr std::size_t dimension = distance_dimension<R>;
  /// Index of the rotation component in the distance vector.
  static constexpr std::size_t rotation_index = 3;

  /// Whether distance component @p d is wrapped (an azimuth).
  static constexpr bool is_wrapped(std::size_t d) {
    return d >= 4 && relation_traits<R>::parameter_kinds[d - 4] == ParameterKind::azimuth;
  }
  /// Kind of every parameter, as a plain array (for files and messages).
  static constexpr std::array<ParameterKind, parameter_count> kinds =
      relation_traits<R>::parameter_kinds;

  /// The distance vector Dist(ρ_i, ρ_k) of eq. 13 (the kind is not part of it:
  /// different kinds are never neighbours, see neighbours()).
  template <Action A>
  static threshold_vector<R> distance(const Particle<R, A>& a, const Particle<R, A>& b) {
    threshold_vector<R> d;
    d[0] = std::fabs(a.position.x() - b.position.x());
    d[1] = std::fabs(a.position.y() - b.position.y());
    d[2] = std::fabs(a.position.z() - b.position.z());
    d[3] = rotation_distance(a.rotation.w(), a.rotation.x(), a.rotation.y(), a.rotation.z(),
                             b.rotation.w(), b.rotation.x(), b.rotation.y(), b.rotation.z());
    fill_parameters(a, b, d, std::make_index_sequence<parameter_count>{});
    return d;
  }

  /// Eq. 7: ρ_i ∈ A_k iff same kind and every component of Dist < t (strict).
  /// Decided on the raw doubles in the reference order (linear, parameters,
  /// then rotation), with early exit.
  template <Action A>
  static bool neighbours(const Particle<R, A>& a, const Particle<R, A>& b,
                         const threshold_vector<R>& t) {
    if (a.kind != b.kind) return false;
    if (!(std::fabs(a.position.x() - b.position.x()) < t[0])) return false;
    if (!(std::fabs(a.position.y() - b.position.y()) < t[1])) return false;
    if (!(std::fabs(a.position.z() - b.position.z()) < t[2])) return false;
    if (!parameters_within(a, b, t, std::make_index_sequence<parameter_count>{})) return false;
    return rotation_distance(a.rotation.w(), a.rotation.x(), a.rotation.y(), a.rotation.z(),
                             b.rotation.w(), b.rotation.x(), b.rotation.y(), b.rotation.z()) < t[3];
  }

  /// Perception-only part of eq. 7: every parameter component strictly below
  /// its threshold (t in distance order; the action components are ignored).
  template <Action A>
  static bool perception_neighbours(const typename Particle<R, A>::parameter_vector& a,
                                    const typename Particle<R, A>::parameter_vector& b,
                                    const threshold_vector<R>& t) {
    return parameters_within_vec(a, b, t, std::make_index_sequence<parameter_count>{});
  }

 private:
  template <Action A, std::size_t... J>
  static void fill_parameters(const Particle<R, A>& a, const Particle<R, A>& b,
                              threshold_vector<R>& d, std::index_sequence<J...> /*unused*/) {
    ((d[static_cast<Eigen::Index>(4 + J)] =
          metric_for<relation_traits<R>::parameter_kinds[J]>::distance(
              a.parameters[static_cast<Eigen::Index>(J)],
              b.parameters[static_cast<Eigen::Index>(J)])),
     ...);
  }
  template <Action A, std::size_t... J>
  static bool parameters_within(const Particle<R, A>& a, const Particle<R, A>& b,
                                const threshold_vector<R>& t, std::index_sequence<J...> seq) {
    return parameters_within_vec(a.parameters, b.parameters, t, seq);
  }
  template <class V, std::size_t... J>
  static bool parameters_within_vec(const V& a, const V& b, const threshold_vector<R>& t,
                                    std::index_sequence<J...> /*unused*/) {
    return ((component_within<relation_traits<R>::parameter_kinds[J] == ParameterKind::azimuth>(
                 std::fabs(a[static_cast<Eigen::Index>(J)] - b[static_cast<Eigen::Index>(J)]),
                 t[static_cast<Eigen::Index>(4 + J)]) != 0U) &&
            ...);
  }
};

}  // namespace afford
