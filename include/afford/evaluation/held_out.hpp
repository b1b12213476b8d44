// SPDX-License-Identifier: MIT
/// @file
/// Selection thresholds chosen on training data and applied unchanged to the
/// test objects: the honest counterpart of a curve's top point, whose τ is
/// read off the very objects it is measured on.
#pragma once

#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "afford/core/error.hpp"
#include "afford/evaluation/curves.hpp"
#include "afford/evaluation/folds.hpp"
#include "afford/evaluation/rank_selection.hpp"

namespace afford {

/// The selection threshold chosen from a curve of training data: the τ of
/// its top point (the highest Avg-1; ties go to the smaller τ, top_point()).
/// Deterministic for a given curve.
/// @throws afford::invalid_argument for a curve without points.
inline double choose_threshold(const SelectionCurve& training) {
  if (training.points.empty()) {
    throw invalid_argument("choose_threshold: the training curve has no points");
  }
  return top_point(training).tau;
}

/// Avg-1, Avg-2 and coverage of @p objects when object i is selected at its
/// own threshold taus[i], fixed in advance: candidate k of object i is
/// selected iff P_k ≥ taus[i] − tolerance (as selection_curve()). Avg-1 is
/// the mean over all objects of the success rate of their selected
/// candidates (0 for an object with none), Avg-2 the mean over the objects
/// with at least one (NaN when none has). tau is the common threshold when
/// every object has the same one, else NaN.
/// When every taus[i] equals a grid τ, the result equals that point of
/// selection_curve() (tested).
/// @throws afford::invalid_argument when the sizes differ, a τ is not finite,
///         or an object breaks its invariant (validate()).
inline CurvePoint held_out_point(const std::vector<ObjectPredictions>& objects,
                                 const std::vector<double>& taus, double tolerance = 1e-12) {
  if (taus.size() != objects.size()) {
    throw invalid_argument("held_out_point: " + std::to_string(taus.size()) + " thresholds for " +
                           std::to_string(objects.size()) + " objects");
  }
  for (std::size_t i = 0; i < objects.size(); ++i) {
    validate(objects[i]);
    if (!std::isfinite(taus[i])) {
      throw invalid_argument("held_out_point: object '" + objects[i].name +
                             "': threshold is not finite");
    }
  }
  CurvePoint pt = detail::selection_point(
      objects, [&taus](std::size_t i) { return taus[i]; }, tolerance);
  pt.tau = taus.empty() ? std::numeric_limits<double>::quiet_NaN() : taus.front();
  for (const double t : taus) {
    if (t != pt.tau) pt.tau = std::numeric_limits<double>::quiet_NaN();
  }
  return pt;
}

/// A predictor's result under 2-fold cross-validation with τ chosen on the
/// training fold (held_out_by_folds()).
struct HeldOutResult {
  /// τ per test fold (index = fold), chosen on the other fold; NaN for a
  /// fold without test objects.
  std::vector<double> tau;
  CurvePoint point;      ///< every object at its split's τ (held_out_point())
  SelectionCurve curve;  ///< the curve over all objects (the paper's protocol)
};

/// Scores a predictor whose predictions need no learning (a fixed rule, a
/// prior) the way the experiment scores a learned one: for each split
/// (fold_splits()), τ = choose_threshold() of the curve of its training
/// objects, applied unchanged to its test objects. Only the training
/// objects' evaluations decide a split's τ, so changing an outcome of a test
/// object can change Avg-1 but never the τ it is measured at (tested).
/// @param folds fold label per object, in [0, 2)
/// @throws afford::invalid_argument when the sizes differ, a label is out of
///         range or a fold with test objects has no training object.
inline HeldOutResult held_out_by_folds(const std::vector<ObjectPredictions>& objects,
                                       const std::vector<int>& folds) {
  if (folds.size() != objects.size()) {
    throw invalid_argument("held_out_by_folds: " + std::to_string(folds.size()) +
                           " fold labels for " + std::to_string(objects.size()) + " objects");
  }
  HeldOutResult r;
  r.tau.assign(2, std::numeric_limits<double>::quiet_NaN());
  std::vector<double> taus(objects.size(), 0.0);
  for (const FoldSplit& split : fold_splits(folds)) {
    if (split.train.empty()) {
      throw invalid_argument("held_out_by_folds: test fold " + std::to_string(split.test_fold) +
                             " has no training object to choose its threshold on");
    }
    std::vector<ObjectPredictions> train;
    for (const auto i : split.train) train.push_back(objects[i]);
    const double tau = choose_threshold(selection_curve(train));
    r.tau[static_cast<std::size_t>(split.test_fold)] = tau;
    for (const auto i : split.test) taus[i] = tau;
  }
  r.point = held_out_point(objects, taus);
  r.curve = selection_curve(objects);
  return r;
}

/// held_out_by_folds() with selection by rank: for each split the per-object
/// rank level ρ (RankScope::per_object) at the top of its training objects'
/// rank_curve() (ties: the smaller ρ), applied unchanged to its test objects
/// (each keeps its top 1 − ρ fraction by P). tau holds ρ per test fold;
/// curve is the rank curve over all objects (the protocol read off the test
/// folds). Only the training objects decide a split's ρ (tested).
/// @throws afford::invalid_argument as held_out_by_folds().
inline HeldOutResult held_out_rank_by_folds(const std::vector<ObjectPredictions>& objects,
                                            const std::vector<int>& folds) {
  if (folds.size() != objects.size()) {
    throw invalid_argument("held_out_rank_by_folds: " + std::to_string(folds.size()) +
                           " fold labels for " + std::to_string(objects.size()) + " objects");
  }
  HeldOutResult r;
  r.tau.assign(2, std::numeric_limits<double>::quiet_NaN());
  std::vector<std::size_t> group(objects.size(), 0);
  for (const FoldSplit& split : fold_splits(folds)) {
    if (split.train.empty()) {
      throw invalid_argument("held_out_rank_by_folds: test fold " +
                             std::to_string(split.test_fold) +
                             " has no training object to choose its level on");
    }
    std::vector<ObjectPredictions> train;
    for (const auto i : split.train) train.push_back(objects[i]);
    const auto f = static_cast<std::size_t>(split.test_fold);
    r.tau[f] = choose_threshold(rank_curve(train, RankScope::per_object));
    for (const auto i : split.test) group[i] = f;
  }
  std::vector<double> levels = r.tau;
  for (auto& l : levels) {
    if (std::isnan(l)) l = 0.0;  // a fold without test objects: no object uses it
  }
  r.point = grouped_rank_point(objects, group, levels, RankScope::per_object);
  if (std::isnan(r.tau[0]) || std::isnan(r.tau[1]) || r.tau[0] != r.tau[1]) {
    r.point.tau = std::numeric_limits<double>::quiet_NaN();
  }
  r.curve = rank_curve(objects, RankScope::per_object);
  return r;
}

}  // namespace afford
