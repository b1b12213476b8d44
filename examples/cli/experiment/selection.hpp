// SPDX-License-Identifier: MIT
/// @file
/// The inner cross-validation of one outer split (select_parameters()): the
/// multiplier, voting particles and selection levels chosen on its training
/// objects alone, cached under a key that names everything it sees.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "../cli_pipeline.hpp"
#include "afford/evaluation/baselines/fusion.hpp"
#include "afford/evaluation/baselines/geometric_rule.hpp"
#include "afford/evaluation/baselines/template_prior.hpp"
#include "afford/evaluation/curves.hpp"
#include "afford/evaluation/folds.hpp"
#include "afford/evaluation/held_out.hpp"
#include "afford/evaluation/histogram.hpp"
#include "afford/evaluation/rank_selection.hpp"
#include "afford/evaluation/relative_action_map.hpp"
#include "cell.hpp"
#include "rule.hpp"

namespace afford::cli {

/// The rank levels, the rule-gated and the fused (learning × rule) levels of
/// an inner choice (SelectedParameters), from the inner test predictions of its grid point:
/// @p predictions[k] of training object @p object[k], voted by inner split
/// @p split[k]'s database; pooled ranks pool within an inner split.
inline void choose_inner_levels(SelectedParameters& best,
                                const std::vector<ObjectPredictions>& predictions,
                                const std::vector<std::size_t>& object,
                                const std::vector<std::size_t>& split, std::size_t splits,
                                const std::vector<PipelineObject*>& train,
                                const CliPipeline& config) {
  if (predictions.empty()) return;
  best.inner_rank_level =
      choose_threshold(grouped_rank_curve(predictions, split, splits, RankScope::per_object));
  best.inner_pooled_level =
      choose_threshold(grouped_rank_curve(predictions, split, splits, RankScope::pooled));
  // The rule once per prediction: its gate and its score come from one verdict.
  std::vector<ObjectPredictions> gated_predictions, fused;
  const ode::HandRules rules(config.simulator.params());
  for (std::size_t k = 0; k < predictions.size(); ++k) {
    const PipelineObject& o = *train[object[k]];
    const std::vector<RuleVerdict> verdicts = rule_verdicts(o, rules);
    gated_predictions.push_back(gated(predictions[k], rule_gate(verdicts)));
    fused.push_back(rule_times_learned(predictions[k], rule_predictions(o, verdicts)));
  }
  best.inner_gated_tau = choose_threshold(selection_curve(gated_predictions));
  best.inner_gated_rank_level =
      choose_threshold(grouped_rank_curve(gated_predictions, split, splits, RankScope::per_object));
  best.inner_fused_tau = choose_threshold(selection_curve(fused));
  best.inner_fused_rank_level =
      choose_threshold(grouped_rank_curve(fused, split, splits, RankScope::per_object));
}

namespace detail {

/// Hashes what the inner selection sees of one training object: its
/// identity (name, category, id, set: the inner folds and the random
/// streams), its candidates with their poses, templates and outcomes (what
/// the inner votes are scored against; its training candidates when it has
/// its own), its sensed sub-features (the
/// geometric rule's gate) and its relations of type R at @p sigma (what
/// votes), so that a change anywhere upstream (sensor, perception, candidate
/// generation, simulator, densities, relation sampling) misses the cache.
template <FeatureRelation R>
void hash_select_object(Fnv1a& h, PipelineObject& o, std::size_t sigma, const CliPipeline& config) {
  h.str(o.name).str(o.category).str(o.set).u64(static_cast<std::uint64_t>(o.id)).u64(o.key());
  h.f64(o.density);
  afford::detail::pipeline::hash_grasps(h, o.grasps);
  for (const auto& g : o.grasps) h.u64(static_cast<std::uint64_t>(g.outcome));
  if (o.training_grasps) {  // training candidates of their own (none: the keys of runs before)
    h.str("training");
    afford::detail::pipeline::hash_grasps(h, *o.training_grasps);
    for (const auto& g : *o.training_grasps) h.u64(static_cast<std::uint64_t>(g.outcome));
  }
  h.u64(o.subfeatures.size());
  for (const auto& f : o.subfeatures.features) {
    h.f64(f.position.x()).f64(f.position.y()).f64(f.position.z());
    h.f64(f.normal.x()).f64(f.normal.y()).f64(f.normal.z());
  }
  const std::vector<R> rel = config.relations<R>(o, sigma);
  h.u64(rel.size());
  for (const R& r : rel) {
    const Eigen::Matrix4d m = relation_traits<R>::frame(r).matrix();
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 4; ++j) h.f64(m(i, j));
    }
    const auto par = relation_traits<R>::parameters(r);
    for (Eigen::Index j = 0; j < par.size(); ++j) h.f64(par[j]);
  }
}

}  // namespace detail

/// The `select/` cache text of @p c: one line of its numbers (17 digits;
/// a level no inner database reached is NaN, written "nan"), then its grid
/// scores.
inline std::string select_entry_text(const SelectedParameters& c) {
  char buf[320];
  std::snprintf(buf, sizeof buf, "%.17g %zu %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
                c.multiplier, c.voting_particles, c.inner_avg1, c.inner_tau, c.inner_rank_level,
                c.inner_pooled_level, c.inner_gated_tau, c.inner_gated_rank_level,
                c.inner_fused_tau, c.inner_fused_rank_level);
  return std::string(buf) + c.scores + "\n";
}

/// Reads select_entry_text() into @p c (from_cache set). The numbers are
/// read as words through std::strtod, so that "nan" (and "-nan", "inf")
/// read back as written, which `istream >> double` refuses.
/// @return false when @p text is not such an entry (it is then recomputed).
inline bool read_select_entry(const std::string& text, SelectedParameters& c) {
  std::istringstream in(text);
  std::string word;
  const auto number = [&](double& v) {
    if (!(in >> word)) return false;
    char* end = nullptr;
    v = std::strtod(word.c_str(), &end);
    return end == word.c_str() + word.size();
  };
  double vp = 0.0;
  const bool ok = number(c.multiplier) && number(vp) && number(c.inner_avg1) &&
                  number(c.inner_tau) && number(c.inner_rank_level) &&
                  number(c.inner_pooled_level) && number(c.inner_gated_tau) &&
                  number(c.inner_gated_rank_level) && number(c.inner_fused_tau) &&
                  number(c.inner_fused_rank_level) && std::getline(in >> std::ws, c.scores);
  if (!ok || !(vp >= 1.0 && vp <= 1e9) || vp != static_cast<double>(static_cast<std::size_t>(vp))) {
    return false;
  }
  c.voting_particles = static_cast<std::size_t>(vp);
  c.from_cache = true;
  return true;
}

/// The cache key of select_parameters(): every input that changes its
/// choice — the relation, σ, the learning parameters (LearnOptions::key(),
/// exact), the voting value and the voting parameters the pipeline uses
/// (aggregation, pairing, prior, seed), the grid (@p ms, @p vps), the
/// simulator's description and the hands the geometric rule's gate sees,
/// @p rule's parameters, the τ sweep of the inner curves (@p curve), every
/// training object (detail::hash_select_object()) and the training particles.
template <FeatureRelation R>
std::uint64_t select_key(const std::vector<PipelineObject*>& train,
                         const std::vector<std::vector<Particle<R, Grasp>>>& particles,
                         std::size_t sigma, const CliPipeline& config, const LearnConfig& learn,
                         const std::vector<double>& ms, const std::vector<std::size_t>& vps,
                         const GeometricRuleParams& rule = {}, const CurveOptions& curve = {},
                         InnerStrata strata = InnerStrata::category) {
  Fnv1a h;
  h.str("afford-select-v5").str(relation_traits<R>::name).u64(sigma).str(learn.key());
  // The default inner folds add nothing, so the per-class cells keep their keys.
  if (strata != InnerStrata::category) h.str("strata").u64(static_cast<std::uint64_t>(strata));
  h.u64(learn.database_probability ? 1 : 0);
  h.u64(ms.size());
  for (const double m : ms) h.f64(m);
  h.u64(vps.size());
  for (const auto v : vps) h.u64(v);
  h.u64(config.options.seed);
  h.str(describe_simulator(config.simulator));
  config.hash_hand(h);  // the SDH-2's rule: its hand (parallel adds nothing)
  for (const auto t : all_gripper_templates) {
    const RuleHand hand = ode::parallel_rule_hand(config.simulator.params().grippers[t]);
    h.f64(hand.opening).f64(hand.finger_length).f64(hand.finger_width).f64(hand.finger_thickness);
    h.f64(hand.palm_width).f64(hand.palm_depth).f64(hand.palm_thickness);
  }
  h.f64(rule.contact_band);
  h.f64(curve.step).f64(curve.tolerance);
  h.u64(train.size());
  for (auto* o : train) {
    const VotingParams vp = config.voting_params(*o, learn, 1);
    h.f64(vp.locality_radius).u64(vp.seed).u64(vp.object_id);
    h.u64(static_cast<std::uint64_t>(vp.aggregation)).f64(vp.prior).f64(vp.prior_weight);
    h.u64(static_cast<std::uint64_t>(vp.pairing)).u64(vp.max_attempts);
    detail::hash_select_object<R>(h, *o, sigma, config);
  }
  afford::detail::pipeline::hash_particles<R>(h, particles);
  return h.value();
}

/// Chooses the multiplier and the voting particles for one outer split from
/// its training objects alone: they are split in two (inner_fold_labels()
/// under @p strata), a database is learned on each half for every grid
/// multiplier and votes on the other half for every grid particle count, and
/// the grid point with the highest top Avg-1 over both inner test halves
/// wins (ties: the earlier grid point); the τ of its inner top point (ties:
/// the smaller τ) is the split's selection threshold. The test objects of the outer split
/// are never seen. The choice is cached under config.cache.directory/select keyed
/// by select_key(): every input that changes it.
/// @param particles per training object, aligned with @p train
template <FeatureRelation R>
SelectedParameters select_parameters(const std::vector<PipelineObject*>& train,
                                     const std::vector<std::vector<Particle<R, Grasp>>>& particles,
                                     std::size_t sigma, const CliPipeline& config,
                                     const LearnConfig& learn, const SelectionGrid& grid,
                                     InnerStrata strata = InnerStrata::category) {
  const std::vector<double> ms =
      grid.multipliers.empty() ? std::vector<double>{learn.multiplier} : grid.multipliers;
  const std::vector<std::size_t> vps = grid.voting_particles.empty()
                                           ? std::vector<std::size_t>{learn.voting_particles}
                                           : grid.voting_particles;
  SelectedParameters best;
  best.multiplier = ms.front();
  best.voting_particles = vps.front();
  best.inner_avg1 = -1.0;
  const std::uint64_t key =
      select_key<R>(train, particles, sigma, config, learn, ms, vps, {}, {}, strata);
  if (const auto text = config.cache.load("select", key)) {
    SelectedParameters c;
    if (read_select_entry(*text, c)) return c;
  }
  const std::vector<int> labels = inner_fold_labels(train, strata);
  CliPipeline inner = config;
  inner.cache.directory.clear();
  inner.times = nullptr;
  inner.progress = nullptr;
  ScopedStage stage(config.times, "select");
  const std::vector<FoldSplit> splits = fold_splits(labels);
  std::vector<std::vector<std::vector<Particle<R, Grasp>>>> split_particles;
  for (const FoldSplit& split : splits) {
    auto& sub = split_particles.emplace_back();
    for (const auto i : split.train) sub.push_back(particles[i]);
  }
  std::vector<ObjectPredictions> best_predictions;
  std::vector<std::size_t> inner_object;  // train index of each prediction (same for every m, v)
  std::vector<std::size_t> inner_split;   // its inner split
  for (const double m : ms) {
    LearnConfig l = learn;
    l.multiplier = m;
    std::vector<std::vector<ObjectPredictions>> predictions(vps.size());
    inner_object.clear();
    inner_split.clear();
    for (std::size_t k = 0; k < splits.size(); ++k) {
      std::optional<LearnedModel<R>> model;
      try {
        model = inner.learn_from_particles<R>(split_particles[k], l);
      } catch (const invalid_argument&) {
        model.reset();  // no particles: the inner test objects get no prediction
      }
      std::optional<DatabaseVoter<R>> voter;
      if (model) voter.emplace(model->db, l.database_probability);
      // Every particle count from one draw (the smaller draws are prefixes).
      for (const auto i : splits[k].test) {
        inner_object.push_back(i);
        inner_split.push_back(k);
        if (!voter) {
          for (auto& p : predictions) p.push_back(unpredicted(*train[i]));
          continue;
        }
        auto per_count = inner.predict_counts<R>(*voter, *train[i], sigma, l,
                                                 config.options.threads, std::span(vps));
        for (std::size_t v = 0; v < vps.size(); ++v)
          predictions[v].push_back(std::move(per_count[v]));
      }
    }
    for (std::size_t v = 0; v < vps.size(); ++v) {
      const TopPoint top = top_point(selection_curve(predictions[v]));
      const double a = top.avg1;
      char buf[96];
      std::snprintf(buf, sizeof buf, "%sM=%g vp=%zu: %.3f", best.scores.empty() ? "" : "; ", m,
                    vps[v], a);
      best.scores += buf;
      if (a > best.inner_avg1) {
        best.inner_avg1 = a;
        best.inner_tau = top.tau;
        best.multiplier = m;
        best.voting_particles = vps[v];
        best_predictions = predictions[v];
      }
    }
  }
  choose_inner_levels(best, best_predictions, inner_object, inner_split, splits.size(), train,
                      config);
  config.cache.store("select", key, select_entry_text(best));
  return best;
}

}  // namespace afford::cli
