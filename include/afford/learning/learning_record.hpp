// SPDX-License-Identifier: MIT
/// @file
/// How a database was learned: the typed header fields of database format 3
/// (granularity σ, locality radius r_loc, threshold policy and multiplier,
/// voting particles, training objects), so that prediction rebuilds relations
/// and votes the way learning did.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

#include "afford/core/error.hpp"

namespace afford {

/// Which threshold policy a database was analysed with (eq. 14 or eqs. 15-16).
enum class ThresholdPolicyKind : std::uint8_t { manual = 0, scott = 1 };

/// The name of @p kind: "manual" or "scott".
constexpr std::string_view format_threshold_policy(ThresholdPolicyKind kind) {
  return kind == ThresholdPolicyKind::scott ? std::string_view{"scott"}
                                            : std::string_view{"manual"};
}

/// The policy named @p name ("manual" or "scott", as format_threshold_policy writes).
/// @throws afford::invalid_argument listing the valid names.
inline ThresholdPolicyKind parse_threshold_policy(std::string_view name) {
  if (name == "manual") return ThresholdPolicyKind::manual;
  if (name == "scott") return ThresholdPolicyKind::scott;
  throw invalid_argument("unknown threshold policy '" + std::string(name) +
                         "': valid policies are manual, scott");
}

/// How a database was learned (format 3 header fields): what prediction needs
/// to rebuild relations and votes as learning did.
///
/// Invariants (validate()): granularity in [1, 1000]; locality_radius finite
/// in (0, 10]; multiplier finite and > 0; voting_particles in [1, 100000];
/// training_objects at most max_training_objects bytes.
struct LearningRecord {
  /// The largest training_objects description (bytes).
  static constexpr std::size_t max_training_objects = 65536;

  std::uint32_t granularity = 5;  ///< σ of the relations' surflings
  double locality_radius = 0.12;  ///< r_loc (m), Alg. 1
  ThresholdPolicyKind policy = ThresholdPolicyKind::manual;
  double multiplier = 2.0;  ///< M_m or M_s
  std::uint32_t voting_particles =
      16;                        ///< voting particles per candidate chosen at learning (Alg. 3)
  std::string training_objects;  ///< free description of the training objects (≤ 64 KiB)

  /// Checks the invariants above. @param source names the file (or caller) in messages.
  /// @throws afford::io_error naming the first field out of range.
  void validate(const std::string& source) const {
    auto fail = [&](const char* field, const std::string& want, const std::string& got) {
      throw io_error(where(source, 0, field) + ": must be " + want + ", got " + got);
    };
    auto num = [](double v) { return format_number(v); };
    if (granularity < 1 || granularity > 1000) {
      fail("granularity", "in 1..1000", std::to_string(granularity));
    }
    if (!std::isfinite(locality_radius) || !(locality_radius > 0.0) || locality_radius > 10.0) {
      fail("locality_radius", "finite in (0, 10] m", num(locality_radius));
    }
    if (policy != ThresholdPolicyKind::manual && policy != ThresholdPolicyKind::scott) {
      fail("policy", "manual (0) or scott (1)", std::to_string(static_cast<unsigned>(policy)));
    }
    if (!std::isfinite(multiplier) || !(multiplier > 0.0)) {
      fail("multiplier", "finite and > 0", num(multiplier));
    }
    if (voting_particles < 1 || voting_particles > 100000) {
      fail("voting_particles", "in 1..100000", std::to_string(voting_particles));
    }
    if (training_objects.size() > max_training_objects) {
      fail("training_objects", "at most " + std::to_string(max_training_objects) + " bytes",
           std::to_string(training_objects.size()) + " bytes");
    }
  }

  friend bool operator==(const LearningRecord&, const LearningRecord&) = default;
};

}  // namespace afford
