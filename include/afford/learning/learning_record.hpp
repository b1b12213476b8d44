// SPDX-License-Identifier: MIT
/// @file
/// How a database was learned: the typed header fields of database formats 3
/// and 4 (granularity σ, locality radius r_loc, threshold policy and
/// multiplier, voting particles, training objects; format 4 adds the
/// candidate selection chosen at learning), so that prediction rebuilds
/// relations, votes and selects the way learning did.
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

/// Which candidates a prediction selects (evaluation/rank_selection.hpp,
/// selection_masks()): none recorded, each object's top 1 − ρ fraction by P
/// (per-object rank level ρ), or every candidate with P ≥ τ (absolute τ).
enum class SelectionKind : std::uint8_t { none = 0, rank = 1, tau = 2 };

/// How a recorded selection was set: given by the user (`afford learn
/// --select-level` / `--select-tau`) or chosen on the training objects by an
/// inner cross-validation (`--choose-selection`).
enum class SelectionSource : std::uint8_t { given = 0, chosen_on_training = 1 };

/// "none", "rank" or "tau".
constexpr std::string_view format_selection_kind(SelectionKind kind) {
  return kind == SelectionKind::rank  ? std::string_view{"rank"}
         : kind == SelectionKind::tau ? std::string_view{"tau"}
                                      : std::string_view{"none"};
}

/// "given" or "chosen_on_training".
constexpr std::string_view format_selection_source(SelectionSource source) {
  return source == SelectionSource::chosen_on_training ? std::string_view{"chosen_on_training"}
                                                       : std::string_view{"given"};
}

/// How a database was learned (format 3 and 4 header fields): what prediction
/// needs to rebuild relations, votes and the selection as learning did.
///
/// Invariants (validate()): granularity in [1, 1000]; locality_radius finite
/// in (0, 10]; multiplier finite and > 0; voting_particles in [1, 100000];
/// training_objects at most max_training_objects bytes; selection a
/// SelectionKind, selection_source a SelectionSource, selection_value in
/// [0, 1] (0 when selection is none). A format-3 file has no selection
/// (none, 0, given).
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
  SelectionKind selection = SelectionKind::none;              ///< format 4: the selection to apply
  double selection_value = 0.0;                               ///< ρ or τ in [0, 1] (0 for none)
  SelectionSource selection_source = SelectionSource::given;  ///< how it was set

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
    if (selection != SelectionKind::none && selection != SelectionKind::rank &&
        selection != SelectionKind::tau) {
      fail("selection", "none (0), rank (1) or tau (2)",
           std::to_string(static_cast<unsigned>(selection)));
    }
    if (selection_source != SelectionSource::given &&
        selection_source != SelectionSource::chosen_on_training) {
      fail("selection_source", "given (0) or chosen_on_training (1)",
           std::to_string(static_cast<unsigned>(selection_source)));
    }
    if (!(selection_value >= 0.0 && selection_value <= 1.0)) {
      fail("selection_value", "in [0, 1]", num(selection_value));
    }
    if (selection == SelectionKind::none && selection_value != 0.0) {
      fail("selection_value", "0 without a selection", num(selection_value));
    }
  }

  friend bool operator==(const LearningRecord&, const LearningRecord&) = default;
};

}  // namespace afford
