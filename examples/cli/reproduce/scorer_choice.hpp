// SPDX-License-Identifier: MIT
/// @file
/// `afford reproduce`: the scorer chosen on training, as `afford learn`
/// chooses it. Per set and outer split, on the chosen cell (relation, σ,
/// M, voting particles: choose_cells_on_training()), the scorer — the
/// learned P, the geometric rule's s or learning × rule F = P · s — and its
/// selection (a per-object rank level ρ or an absolute τ) are chosen by
/// choose_scorer_cached() (learn_choice.hpp: the same criterion, inner
/// folds, tie rule and cache) on the split's training fold alone, then
/// applied unchanged to its test fold.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "../experiment.hpp"
#include "../learn_choice.hpp"
#include "afford/evaluation/baselines/fusion.hpp"
#include "afford/evaluation/rank_selection.hpp"

namespace afford::cli {

/// One outer split's scorer and selection, chosen on its training fold.
struct ScorerSplit {
  int test_fold = 0;      ///< the outer split
  std::string relation;   ///< of the chosen cell
  std::size_t sigma = 0;  ///< of the chosen cell
  /// The scorer, its selection (kind and level) and their inner Avg-1, and
  /// every line of the choice (choose_scorer_and_selection()).
  TrainingChoices choice;
  /// The best inner Avg-1 over the rank levels of each scorer, in
  /// scorer_preference order (learned, fused, rule).
  std::array<double, 3> inner_best{std::nan(""), std::nan(""), std::nan("")};
  /// The inner Avg-1 of the chosen scorer at the τ of its inner top point
  /// (the alternative to ρ; NaN when not tried) and that τ.
  double inner_tau_avg1 = std::numeric_limits<double>::quiet_NaN();
  double inner_tau = std::numeric_limits<double>::quiet_NaN();
};

/// A set's scorer chosen on training (choose_scorers_on_training()).
struct ScorerChoiceResult {
  std::vector<ScorerSplit> splits;  ///< one per outer split, fold 0 first
  /// Every test object under its split's scorer at its split's selection;
  /// tau holds the common level, NaN when the splits' levels or kinds differ.
  CurvePoint point;
};

/// The training objects of the outer split testing @p test_fold: the
/// objects of the other fold, in order.
inline std::vector<PipelineObject*> training_of(std::vector<PipelineObject>& objects,
                                                int test_fold) {
  std::vector<PipelineObject*> train;
  for (auto& o : objects) {
    if (o.fold != test_fold) train.push_back(&o);
  }
  return train;
}

/// The scorer and selection of the outer split testing @p test_fold of
/// @p objects (a set, prepared), chosen on its training objects alone
/// (training_of()) for the cell @p relation at @p sigma with @p learn's M
/// and voting particles (those chosen for the cell on the same training
/// fold), the inner folds alternating within the set (InnerStrata::set, as
/// the cells' inner cross-validation and `learn`). The test objects' outcomes
/// are never read.
inline TrainingChoices split_scorer_choice(std::vector<PipelineObject>& objects, int test_fold,
                                           const std::string& relation, std::size_t sigma,
                                           const CliPipeline& config, const LearnConfig& learn) {
  const std::vector<PipelineObject*> train = training_of(objects, test_fold);
  if (train.size() < 2) {
    throw invalid_argument("reproduce: choosing the scorer of test fold " +
                           std::to_string(test_fold) + " needs 2 training objects, got " +
                           std::to_string(train.size()));
  }
  ChoiceGrid grid;
  grid.strata = InnerStrata::set;
  TrainingChoices out;
  with_relation(relation, [&]<class R>() {
    const auto particles = config.training_particles<R>(train, sigma, learn);
    choose_scorer_cached<R>(train, particles, sigma, config, learn, grid, out);
  });
  return out;
}

/// The inner scores of @p split.choice's lines into @p split: the best
/// rank-level Avg-1 of each scorer (`scorer_choice.inner_avg1.<scorer>.<ρ>=`)
/// and the τ alternative of the winner (`inner_avg1.<scorer>.tau.<τ>=`).
inline void read_inner_scores(ScorerSplit& split) {
  std::istringstream in(split.choice.lines);
  const std::string rank_prefix = "scorer_choice.inner_avg1.";
  const std::string tau_mark = ".tau.";
  for (std::string line; std::getline(in, line);) {
    const auto eq = line.find('=');
    if (eq == std::string::npos) continue;
    const double value = std::strtod(line.c_str() + eq + 1, nullptr);
    if (line.rfind(rank_prefix, 0) == 0) {
      const std::string name =
          line.substr(rank_prefix.size(), line.find('.', rank_prefix.size()) - rank_prefix.size());
      for (std::size_t s = 0; s < scorer_preference.size(); ++s) {
        if (name != format_scorer_kind(scorer_preference[s])) continue;
        if (!(split.inner_best[s] >= value)) split.inner_best[s] = value;
      }
    } else if (line.rfind("inner_avg1.", 0) == 0 && line.find(tau_mark) != std::string::npos) {
      const auto at = line.find(tau_mark) + tau_mark.size();
      split.inner_tau = std::strtod(line.substr(at, eq - at).c_str(), nullptr);
      split.inner_tau_avg1 = value;
    }
  }
}

/// @p learned (the chosen cell's predictions of some test objects) under
/// @p scorer: P itself, the rule's s of each object (@p rule_of, by name) or
/// F = P · s.
/// @throws afford::invalid_argument when an object has no rule scores.
inline std::vector<ObjectPredictions> scored_as(
    const std::vector<ObjectPredictions>& learned, ScorerKind scorer,
    const std::map<std::string, ObjectPredictions>& rule_of) {
  if (scorer == ScorerKind::learned) return learned;
  std::vector<ObjectPredictions> out;
  for (const auto& p : learned) {
    const ObjectPredictions& s = entry_of(rule_of, p.name, "rule scores");
    out.push_back(scorer == ScorerKind::rule ? s : rule_times_learned(p, s));
  }
  return out;
}

/// Every test object of @p splits under its split's scorer at its split's
/// selection (selection_masks(), masked_point()): @p test[k] holds the test
/// objects of splits[k] (the chosen cell's predictions P). tau holds the
/// common level, NaN when the levels or their kinds (ρ, τ) differ.
inline CurvePoint apply_scorer_choices(const std::vector<ScorerSplit>& splits,
                                       const std::vector<std::vector<ObjectPredictions>>& test,
                                       const std::map<std::string, ObjectPredictions>& rule_of) {
  std::vector<ObjectPredictions> objects;
  std::vector<std::vector<unsigned char>> masks;
  for (std::size_t k = 0; k < splits.size(); ++k) {
    const TrainingChoices& c = splits[k].choice;
    const auto scored = scored_as(test[k], c.scorer, rule_of);
    auto m = selection_masks(scored, c.selection, c.selection_value);
    objects.insert(objects.end(), scored.begin(), scored.end());
    masks.insert(masks.end(), m.begin(), m.end());
  }
  CurvePoint pt = masked_point(objects, masks);
  pt.tau = splits.empty() ? std::nan("") : splits.front().choice.selection_value;
  for (const auto& s : splits) {
    if (s.choice.selection_value != pt.tau || s.choice.selection != splits.front().choice.selection)
      pt.tau = std::nan("");
  }
  return pt;
}

/// A set's scorer chosen on training: for each split of @p tc (the chosen
/// cells of @p cells, a set's matrix), split_scorer_choice() at the chosen
/// cell's relation and σ with the M and voting particles its inner
/// cross-validation chose on the same training fold, applied to the cell's
/// predictions of the split's test objects.
/// @param objects the set's prepared objects
/// @param rule_of object name → the geometric rule's scores (rule_predictions())
/// @throws afford::invalid_argument when a chosen cell or its choice is missing.
inline ScorerChoiceResult choose_scorers_on_training(
    const TrainingChoice& tc, const std::vector<const CellResult*>& cells,
    std::vector<PipelineObject>& objects, const std::map<std::string, ObjectPredictions>& rule_of,
    const CliPipeline& config, const LearnConfig& learn) {
  std::map<std::string, int> fold_of;
  for (const auto& o : objects) fold_of[o.name] = o.fold;
  ScorerChoiceResult out;
  std::vector<std::vector<ObjectPredictions>> test;
  for (const ChosenCell& ch : tc.chosen) {
    const CellResult* cell = nullptr;
    for (const CellResult* c : cells) {
      if (c->relation == ch.relation && c->sigma == ch.sigma) cell = c;
    }
    const SelectedParameters* sel = nullptr;
    if (cell != nullptr) {
      for (const auto& s : cell->selected) {
        if (s.test_fold == ch.test_fold) sel = &s;
      }
    }
    if (sel == nullptr) {
      throw invalid_argument("reproduce: no inner choice of " + ch.relation + " sigma " +
                             std::to_string(ch.sigma) + " for test fold " +
                             std::to_string(ch.test_fold));
    }
    LearnConfig l = learn;
    l.multiplier = sel->multiplier;
    l.voting_particles = sel->voting_particles;
    ScorerSplit& split = out.splits.emplace_back();
    split.test_fold = ch.test_fold;
    split.relation = ch.relation;
    split.sigma = ch.sigma;
    split.choice = split_scorer_choice(objects, ch.test_fold, ch.relation, ch.sigma, config, l);
    read_inner_scores(split);
    auto& mine = test.emplace_back();
    for (const auto& p : cell->predictions) {
      if (entry_of(fold_of, p.name, "fold") == ch.test_fold) mine.push_back(p);
    }
  }
  out.point = apply_scorer_choices(out.splits, test, rule_of);
  return out;
}

}  // namespace afford::cli
