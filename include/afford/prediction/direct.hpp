// SPDX-License-Identifier: MIT
/// @file
/// Direct action proposition (paper §4.3.1, appendix A.1, Table 1): for a
/// relation of the novel object, look for database particles whose
/// perception part is similar, whose probability is high and whose support
/// is large enough; carry such a particle's action (its pose relative to the
/// relation) into the novel relation's frame. The proposed grasps are then
/// executed (simulated) to score the method.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "afford/core/concepts.hpp"
#include "afford/core/error.hpp"
#include "afford/core/parallel.hpp"
#include "afford/core/random.hpp"
#include "afford/learning/metric.hpp"
#include "afford/learning/particle.hpp"

namespace afford {

/// Parameters of propose_actions().
struct DirectParams {
  /// Only database particles with P ≥ min_probability propose ("high probability").
  double min_probability = 0.8;
  /// ... and with support at or above this quantile of the database's
  /// supports ("high level of support"), in [0, 1]; 0.5 = the median.
  double min_support_quantile = 0.5;
  /// At most this many proposals per novel object (one per relation, the
  /// relations visited in a random order).
  std::size_t max_proposals = 64;
  std::uint64_t seed = 1;       ///< base seed
  std::uint64_t object_id = 0;  ///< key of the per-object stream
  unsigned threads = 0;         ///< 0 = all cores

  /// @throws afford::invalid_argument naming the bad field.
  void validate() const {
    if (!(min_probability >= 0.0 && min_probability <= 1.0)) {
      throw invalid_argument("DirectParams: field 'min_probability' must be in [0, 1]");
    }
    if (!(min_support_quantile >= 0.0 && min_support_quantile <= 1.0)) {
      throw invalid_argument("DirectParams: field 'min_support_quantile' must be in [0, 1]");
    }
  }
};

/// One proposed action: where, which template, and where it came from.
struct ProposedAction {
  Eigen::Isometry3d T_world_action =
      Eigen::Isometry3d::Identity();  ///< T_world_relation · T_relation_action
  int kind = 0;                       ///< the database particle's action kind (gripper template)
  std::uint32_t relation_index = 0;   ///< the novel relation it was attached to
  std::uint32_t database_index = 0;   ///< the database particle it came from
  double probability = 0.0;           ///< that particle's P
  std::uint32_t support = 0;          ///< that particle's s
};

/// The support at quantile @p q of @p stats (nearest rank; 0 when empty).
inline std::uint32_t support_quantile(std::span<const Neighbourhood> stats, double q) {
  if (stats.empty()) return 0;
  std::vector<std::uint32_t> s;
  s.reserve(stats.size());
  for (const auto& n : stats) s.push_back(n.support);
  std::sort(s.begin(), s.end());
  const double pos = std::clamp(q, 0.0, 1.0) * static_cast<double>(s.size() - 1);
  return s[static_cast<std::size_t>(std::floor(pos))];
}

/// §4.3.1: proposes actions for the relations of a novel object.
///
/// Eligible database particles: P ≥ min_probability and s ≥ the
/// min_support_quantile quantile of all supports. The novel relations are
/// visited in a random order (stream (seed, {object_id})); for each, the
/// eligible particles whose perception parameters are within @p t
/// (ParticleMetric::perception_neighbours, the parameter components of t
/// only; order-1 relations have none, so every eligible particle matches)
/// are candidates, and one of them, drawn uniformly from the relation's own
/// stream, gives the proposal. Stops after max_proposals proposals.
///
/// Deterministic for any thread count.
/// @param database the learned particles (relative actions, eq. 6)
/// @param stats their {s, P}, same order
/// @param t thresholds in distance order (the database's)
/// @param relations the novel object's relations
/// @throws afford::invalid_argument on a size mismatch or bad params.
template <FeatureRelation R, Action A>
std::vector<ProposedAction> propose_actions(std::span<const Particle<R, A>> database,
                                            std::span<const Neighbourhood> stats,
                                            const threshold_vector<R>& t,
                                            std::span<const R> relations,
                                            const DirectParams& params = {}) {
  params.validate();
  if (database.size() != stats.size()) {
    throw invalid_argument("propose_actions: " + std::to_string(database.size()) +
                           " particles but " + std::to_string(stats.size()) + " statistics");
  }
  const std::uint32_t min_support =
      std::max<std::uint32_t>(1, support_quantile(stats, params.min_support_quantile));
  std::vector<std::uint32_t> eligible;
  for (std::size_t i = 0; i < database.size(); ++i) {
    if (stats[i].support >= min_support && stats[i].probability >= params.min_probability) {
      eligible.push_back(static_cast<std::uint32_t>(i));
    }
  }
  std::vector<ProposedAction> out;
  if (eligible.empty() || relations.empty()) return out;
  // Relation visiting order.
  std::vector<std::uint32_t> order(relations.size());
  for (std::uint32_t i = 0; i < order.size(); ++i) order[i] = i;
  RandomStream rng(params.seed, {0x646972ULL /* dir */, params.object_id});
  for (std::size_t k = 0; k + 1 < order.size(); ++k) {
    const std::size_t j = k + static_cast<std::size_t>(rng.below(order.size() - k));
    std::swap(order[k], order[j]);
  }
  // Matches per relation, computed in parallel in chunks until enough proposals exist.
  const std::size_t chunk = std::max<std::size_t>(params.max_proposals, 16);
  for (std::size_t begin = 0; begin < order.size() && out.size() < params.max_proposals;
       begin += chunk) {
    const std::size_t end = std::min(order.size(), begin + chunk);
    std::vector<std::int64_t> pick(end - begin, -1);
    parallel_for(
        end - begin,
        [&](std::size_t c) {
          const std::uint32_t ri = order[begin + c];
          const auto params_r = relation_traits<R>::parameters(relations[ri]);
          std::vector<std::uint32_t> matches;
          for (const auto i : eligible) {
            if (ParticleMetric<R>::template perception_neighbours<A>(database[i].parameters,
                                                                     params_r, t)) {
              matches.push_back(i);
            }
          }
          if (matches.empty()) return;
          RandomStream r(params.seed, {0x646972ULL, params.object_id, ri});
          pick[c] = matches[static_cast<std::size_t>(r.below(matches.size()))];
        },
        params.threads, 4);
    for (std::size_t c = 0; c < pick.size() && out.size() < params.max_proposals; ++c) {
      if (pick[c] < 0) continue;
      const auto di = static_cast<std::uint32_t>(pick[c]);
      const std::uint32_t ri = order[begin + c];
      ProposedAction p;
      p.T_world_action = relation_traits<R>::frame(relations[ri]) * database[di].relative_pose();
      p.kind = database[di].kind;
      p.relation_index = ri;
      p.database_index = di;
      p.probability = stats[di].probability;
      p.support = stats[di].support;
      out.push_back(p);
    }
  }
  return out;
}

}  // namespace afford
