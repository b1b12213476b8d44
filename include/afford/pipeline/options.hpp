// SPDX-License-Identifier: MIT
/// @file
/// The options of the pipeline facade (pipeline/pipeline.hpp): perception,
/// candidates and relations (PipelineOptions), learning and prediction
/// (LearnOptions); the database header they make (learning_record()) and
/// the progress a long stage reports.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "afford/action/candidates.hpp"
#include "afford/action/hand.hpp"
#include "afford/core/error.hpp"
#include "afford/learning/learning_record.hpp"
#include "afford/learning/two_stage.hpp"
#include "afford/perception/pair_sampling.hpp"
#include "afford/perception/surflings.hpp"
#include "afford/prediction/direct.hpp"

namespace afford {

/// Parameters of the perception, candidate and relation stages.
struct PipelineOptions {
  PerceptionParams perception{};    ///< sub-features, boundaries, surflings (σ set per use)
  std::size_t candidate_sigma = 3;  ///< σ of the surflings that carry candidates (§5.4)
  /// σ = 3 surflings drawn per object for its candidates as a test object
  /// (voted, scored, predicted); 0 = every one.
  std::size_t candidate_frames = 24;
  /// σ = 3 surflings drawn per object for the candidates its particles come
  /// from as a training object (Alg. 1); 0 = every one; nullopt (the
  /// default) = candidate_frames, one candidate set for both roles, as every
  /// run without the field made. The two draws share one stream, so the
  /// smaller is the first part of the larger (docs/architecture.md, §5.2).
  std::optional<std::size_t> training_frames;
  CandidateParams candidates{};  ///< 32 rotations, template depths
  RelationParams relations{};    ///< d_max, caps on relations per object
  std::uint64_t seed = 1;        ///< base seed of every stream
  unsigned threads = 0;          ///< 0 = all cores

  /// The training objects' frame count: training_frames, else candidate_frames.
  [[nodiscard]] std::size_t train_frames() const {
    return training_frames.value_or(candidate_frames);
  }
  /// The frames prepare() simulates: the larger draw of the two (0 = every
  /// surfling), which holds the smaller.
  [[nodiscard]] std::size_t simulated_frames() const {
    const std::size_t t = train_frames();
    return t == 0 || candidate_frames == 0 ? 0 : std::max(t, candidate_frames);
  }

  /// The reduced scale of `afford reproduce --quick`.
  [[nodiscard]] static PipelineOptions quick() {
    PipelineOptions o;
    o.candidate_frames = 10;
    o.relations.max_pairs = 3000;
    return o;
  }
};

/// Parameters of learning (Alg. 1, two-stage analysis) and of prediction.
struct LearnOptions {
  std::size_t particles_per_object = 10000;  ///< N of Alg. 1 per training object
  double locality_radius = 0.12;             ///< r_loc (m): the action within r_loc of the relation
  bool scott = false;                 ///< threshold policy: Scott (eq. 15–16) or Manual (eq. 14)
  double multiplier = 2.0;            ///< M_m or M_s
  double support_level = 0.0;         ///< stage-1 support filter by rank: keep the top 1 − level
  bool database_probability = false;  ///< voting: P_k = mean stored P instead of mean E
  std::size_t voting_particles = 16;  ///< particles combined per candidate (Alg. 3)
  DirectParams direct{};              ///< direct proposition (§4.3.1)
  /// Which thresholds the two stages use (§4.2.2): per_stage (the policy on
  /// each object, then on the pooled survivors) or global (the policy once on
  /// every particle pooled, used in both stages).
  ThresholdScope scope = ThresholdScope::per_stage;

  /// A short text key of everything that changes a learned database, every
  /// number to 17 significant digits (a rounded key let M = 2.00001 reuse
  /// the database of M = 2).
  [[nodiscard]] std::string key() const {
    char buf[160];
    std::snprintf(buf, sizeof buf, "n%zu_r%.17g_%s%.17g_s%.17g%s", particles_per_object,
                  locality_radius, scott ? "scott" : "manual", multiplier, support_level,
                  // per_stage adds nothing, so that earlier keys stay valid
                  scope == ThresholdScope::global ? "_global" : "");
    return buf;
  }
};

/// The LearningRecord (database header) of a database learned at
/// granularity @p sigma with @p learn from the objects @p training describes,
/// from grasps the hand @p hand executed: what prediction needs to rebuild
/// relations and votes as learning did.
inline LearningRecord learning_record(std::size_t sigma, const LearnOptions& learn,
                                      std::string training, Hand hand = Hand::parallel) {
  LearningRecord r;
  r.hand = std::string(name(hand));
  r.granularity = static_cast<std::uint32_t>(sigma);
  r.locality_radius = learn.locality_radius;
  r.policy = learn.scott ? ThresholdPolicyKind::scott : ThresholdPolicyKind::manual;
  r.multiplier = learn.multiplier;
  r.voting_particles = static_cast<std::uint32_t>(learn.voting_particles);
  r.training_objects = std::move(training);
  if (r.training_objects.size() > 60000) r.training_objects.resize(60000);
  return r;
}

/// @p learn as a database recorded it: locality, policy, multiplier and the
/// voting particles chosen at learning (the rest of @p base is kept).
inline LearnOptions learn_options_of(const LearningRecord& record, LearnOptions base = {}) {
  base.locality_radius = record.locality_radius;
  base.scott = record.policy == ThresholdPolicyKind::scott;
  base.multiplier = record.multiplier;
  base.voting_particles = record.voting_particles;
  return base;
}

/// Whether the database whose header is @p record was learned for @p hand
/// (LearningRecord::hand names it; a database is only meaningful for the
/// hand whose grasps it learned).
[[nodiscard]] inline bool learned_for(const LearningRecord& record, Hand hand) {
  return record.hand == name(hand);
}

/// Refuses a database learned for another hand than @p hand.
/// @param source names the database in the message (e.g. its file)
/// @throws afford::invalid_argument naming both hands unless learned_for().
inline void require_learned_for(const LearningRecord& record, Hand hand,
                                const std::string& source) {
  if (learned_for(record, hand)) return;
  throw invalid_argument(source + ": the database was learned for the hand '" + record.hand +
                         "', not for the hand '" + std::string(name(hand)) +
                         "' this run uses; its associations do not carry over to another hand");
}

/// What a long stage reports: @p done of @p total items of @p task
/// ("prepare", …) are finished, the last one being @p item.
struct PipelineProgress {
  std::string_view task;
  std::size_t done = 0;
  std::size_t total = 0;
  std::string_view item;
};

}  // namespace afford
