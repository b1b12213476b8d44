// SPDX-License-Identifier: MIT
// Tests of the prediction headers: the voting scheme (Alg. 3) against a
// brute-force database, its determinism across thread counts and its
// "no prediction" rule.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "afford/core/random.hpp"
#include "afford/learning/database.hpp"
#include "afford/learning/metric.hpp"
#include "afford/learning/neighbourhood.hpp"
#include "afford/learning/particle.hpp"
#include "afford/learning/thresholds.hpp"
#include "afford/perception/relations.hpp"
#include "afford/prediction/direct.hpp"
#include "afford/prediction/voting.hpp"

namespace {

using P2 = afford::Particle<afford::U2, afford::PoseAction>;

// A brute-force database over a particle list with fixed thresholds.
struct BruteDb {
  std::vector<P2> particles;
  afford::threshold_vector<afford::U2> t;
  afford::Neighbourhood query(const P2& q) const {
    afford::Neighbourhood n;
    double sum = 0.0;
    for (const auto& p : particles) {
      if (afford::ParticleMetric<afford::U2>::neighbours(p, q, t)) {
        ++n.support;
        sum += p.evaluation;
      }
    }
    n.probability = n.support > 0 ? sum / n.support : std::nan("");
    return n;
  }
};

// The same database answering in batches (vote() must then use query_batch).
struct BatchDb : BruteDb {
  mutable std::size_t batch_calls = 0;
  std::vector<afford::Neighbourhood> query_batch(std::span<const P2> q,
                                                 unsigned /*threads*/) const {
    ++batch_calls;
    std::vector<afford::Neighbourhood> out;
    for (const auto& p : q) out.push_back(query(p));
    return out;
  }
};
static_assert(afford::BatchVotingDatabase<BatchDb, afford::U2, afford::PoseAction>);
static_assert(!afford::BatchVotingDatabase<BruteDb, afford::U2, afford::PoseAction>);

P2 mp(const afford::U2& r, const afford::PoseAction& a) {
  return afford::make_particle(r, a, 0, 0);
}

afford::U2 relation_at(const Eigen::Vector3d& origin, double d1) {
  afford::U2 r;
  r.T_world_relation.translation() = origin;
  r.parameters << 1.0, 0.5, 0.0, d1;
  return r;
}

afford::PoseAction action_at(const Eigen::Vector3d& p, int kind, double e) {
  afford::PoseAction a;
  a.T_world_action.translation() = p;
  a.template_id = kind;
  a.outcome = e;
  return a;
}

}  // namespace

TEST_CASE("make_particle expresses the action in the relation frame", "[prediction]") {
  afford::U2 r = relation_at({1, 2, 3}, 0.05);
  r.T_world_relation.linear() = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  afford::PoseAction a = action_at({1.1, 2, 3}, 1, 1.0);
  const auto p = mp(r, a);
  CHECK((r.T_world_relation * p.relative_pose())
            .translation()
            .isApprox(a.T_world_action.translation()));
  CHECK(p.rotation.w() >= 0.0);
  CHECK(p.kind == 1);
  CHECK(p.evaluation == 1.0);
  CHECK(p.parameters[3] == 0.05);
}

TEST_CASE("voting: candidates near good particles score high, others get no vote", "[prediction]") {
  // Database: particles with the action 2 cm above the relation, kind 0.
  // Good (E = 1) for d1 = 0.05, bad (E = 0) for d1 = 0.10.
  BruteDb db;
  db.t = afford::default_manual_thresholds<afford::U2>();
  afford::RandomStream rng(3);
  for (int i = 0; i < 200; ++i) {
    const double d1 = i % 2 == 0 ? 0.05 : 0.10;
    afford::U2 r = relation_at({rng.uniform(), 0, 0}, d1);
    afford::PoseAction a = action_at(r.T_world_relation.translation() + Eigen::Vector3d(0, 0, 0.02),
                                     0, i % 2 == 0 ? 1.0 : 0.0);
    db.particles.push_back(mp(r, a));
  }
  // Novel object: two relations, one good-looking (d1 0.05), one bad-looking (d1 0.10), far apart.
  const std::vector<afford::U2> relations{relation_at({0, 0, 0}, 0.05),
                                          relation_at({5, 0, 0}, 0.10)};
  const std::vector<afford::PoseAction> candidates{
      action_at({0, 0, 0.02}, 0, 0),  // above the good relation → P 1
      action_at({5, 0, 0.02}, 0, 0),  // above the bad relation → P 0
      action_at({0, 0, 0.02}, 1, 0),  // wrong kind → no neighbours → no prediction
      action_at({20, 0, 0}, 0, 0),    // no relation within r_loc → no particles
  };
  afford::VotingParams params;
  params.threads = 1;
  const auto pred = afford::vote<afford::U2, afford::PoseAction>(db, relations, candidates, params);
  REQUIRE(pred.size() == 4);
  REQUIRE(pred[0].probability.has_value());
  CHECK(*pred[0].probability == Approx(1.0));
  REQUIRE(pred[1].probability.has_value());
  CHECK(*pred[1].probability == Approx(0.0));
  CHECK_FALSE(pred[2].probability.has_value());
  CHECK(pred[2].particles == 1);
  CHECK(pred[2].votes == 0);
  CHECK_FALSE(pred[3].probability.has_value());
  CHECK(pred[3].particles == 0);
  CHECK(pred[0].mean_support == Approx(100.0));
  const auto p = afford::predicted_probabilities(pred);
  CHECK(p.size() == 4);
  CHECK_FALSE(p[3].has_value());
}

TEST_CASE("voting is deterministic for any thread count and bounded", "[prediction]") {
  BruteDb db;
  db.t = afford::default_manual_thresholds<afford::U2>() * 3.0;
  afford::RandomStream rng(11);
  auto rand_rel = [&] {
    afford::U2 r = relation_at({rng.uniform(0, 0.1), rng.uniform(0, 0.1), 0}, rng.uniform(0, 0.1));
    r.parameters[0] = rng.uniform(0, 3.1);
    return r;
  };
  for (int i = 0; i < 300; ++i) {
    const afford::U2 r = rand_rel();
    db.particles.push_back(
        mp(r, action_at(r.T_world_relation.translation() +
                            Eigen::Vector3d(rng.uniform(-0.02, 0.02), 0, 0.01),
                        static_cast<int>(rng.below(2)), rng.uniform() < 0.5 ? 1.0 : 0.0)));
  }
  std::vector<afford::U2> relations;
  for (int i = 0; i < 60; ++i) relations.push_back(rand_rel());
  std::vector<afford::PoseAction> candidates;
  for (int i = 0; i < 50; ++i) {
    candidates.push_back(action_at({rng.uniform(0, 0.1), rng.uniform(0, 0.1), 0.01},
                                   static_cast<int>(rng.below(2)), 0));
  }
  afford::VotingParams params;
  params.threads = 1;
  const auto a = afford::vote<afford::U2, afford::PoseAction>(db, relations, candidates, params);
  params.threads = 4;
  const auto b = afford::vote<afford::U2, afford::PoseAction>(db, relations, candidates, params);
  std::size_t with = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a[i].probability == b[i].probability);
    CHECK(a[i].votes == b[i].votes);
    CHECK(a[i].particles <= params.particles_per_candidate);
    if (a[i].probability) {
      ++with;
      CHECK(*a[i].probability >= 0.0);
      CHECK(*a[i].probability <= 1.0);
    }
  }
  CHECK(with > 0);
  BatchDb batch;
  batch.particles = db.particles;
  batch.t = db.t;
  const auto d = afford::vote<afford::U2, afford::PoseAction>(batch, relations, candidates, params);
  CHECK(batch.batch_calls == 1);
  for (std::size_t i = 0; i < a.size(); ++i) CHECK(a[i].probability == d[i].probability);
  params.seed = 2;
  const auto c = afford::vote<afford::U2, afford::PoseAction>(db, relations, candidates, params);
  bool differs = false;
  for (std::size_t i = 0; i < a.size(); ++i)
    differs = differs || a[i].probability != c[i].probability;
  CHECK(differs);
  params.particles_per_candidate = 0;
  CHECK_THROWS_AS((afford::vote<afford::U2, afford::PoseAction>(db, relations, candidates, params)),
                  afford::invalid_argument);

  // Several particle counts from one draw equal one vote() per count, bit for bit.
  params.seed = 1;
  const std::vector<std::size_t> counts{16, 3, 48};
  const auto nested = afford::vote_counts<afford::U2, afford::PoseAction>(
      db, relations, candidates, params, std::span<const std::size_t>(counts));
  REQUIRE(nested.size() == counts.size());
  for (std::size_t i = 0; i < counts.size(); ++i) {
    params.particles_per_candidate = counts[i];
    const auto single =
        afford::vote<afford::U2, afford::PoseAction>(db, relations, candidates, params);
    REQUIRE(nested[i].size() == single.size());
    for (std::size_t l = 0; l < single.size(); ++l) {
      INFO("count " << counts[i] << " candidate " << l);
      CHECK(nested[i][l].probability == single[l].probability);
      CHECK(nested[i][l].votes == single[l].votes);
      CHECK(nested[i][l].particles == single[l].particles);
      CHECK(nested[i][l].mean_support == single[l].mean_support);
    }
  }
  CHECK(nested[1][0].particles <= 3);
  const std::vector<std::size_t> bad{4, 0};
  CHECK_THROWS_AS((afford::vote_counts<afford::U2, afford::PoseAction>(
                      db, relations, candidates, params, std::span<const std::size_t>(bad))),
                  afford::invalid_argument);
  CHECK_THROWS_AS((afford::vote_counts<afford::U2, afford::PoseAction>(
                      db, relations, candidates, params, std::span<const std::size_t>())),
                  afford::invalid_argument);
}

namespace {
// Answers by the query's relation: relation 0 → one neighbour, a success;
// relation 1 → nine neighbours, all failures; relation 2 → none.
struct ScriptedDb {
  afford::Neighbourhood query(const P2& q) const {
    afford::Neighbourhood n;
    if (q.relation_index == 0) {
      n.support = 1;
      n.probability = 1.0;
    } else if (q.relation_index == 1) {
      n.support = 9;
      n.probability = 0.0;
    } else {
      n.probability = std::nan("");
    }
    return n;
  }
};
}  // namespace

TEST_CASE("voting: the three ways of combining a candidate's votes", "[prediction]") {
  const std::vector<afford::U2> relations{relation_at({0, 0, 0}, 0.05),
                                          relation_at({0.01, 0, 0}, 0.05),
                                          relation_at({0.02, 0, 0}, 0.05)};
  const std::vector<afford::PoseAction> candidates{action_at({0, 0, 0.02}, 0, 0)};
  afford::VotingParams params;
  params.threads = 1;
  const ScriptedDb db;
  auto p_of = [&](afford::VoteAggregation a) {
    params.aggregation = a;
    const auto pred =
        afford::vote<afford::U2, afford::PoseAction>(db, relations, candidates, params);
    REQUIRE(pred.size() == 1);
    CHECK(pred[0].particles == 3);
    CHECK(pred[0].votes == 2);  // relation 2 found no neighbour
    CHECK(pred[0].mean_support == Approx(5.0));
    REQUIRE(pred[0].probability.has_value());
    return *pred[0].probability;
  };
  // Mean of P_k: (1 + 0) / 2.
  CHECK(p_of(afford::VoteAggregation::mean) == Approx(0.5));
  // Pooled: 1 success among 10 neighbours.
  CHECK(p_of(afford::VoteAggregation::pooled) == Approx(0.1));
  // Log-odds, p0 = 0.5, a = 1: P̃ = 0.75 and 0.05; logit sum ln 3 + ln(0.05/0.95).
  const double lo = std::log(3.0) + std::log(0.05 / 0.95);
  CHECK(p_of(afford::VoteAggregation::log_odds) == Approx(1.0 / (1.0 + std::exp(-lo))));
  // p0 = 0.1: P̃ = (1 + 0.1) / 2 = 0.55 and (0 + 0.1) / 10 = 0.01, each
  // counted against the prior.
  params.prior = 0.1;
  const double lo2 = std::log((1.1 / 2) / (0.9 / 2)) - std::log(0.1 / 0.9) +
                     std::log((0.1 / 10) / (9.9 / 10)) - std::log(0.1 / 0.9) + std::log(0.1 / 0.9);
  CHECK(p_of(afford::VoteAggregation::log_odds) == Approx(1.0 / (1.0 + std::exp(-lo2))));
  params.prior = 1.0;
  CHECK_THROWS_AS((afford::vote<afford::U2, afford::PoseAction>(db, relations, candidates, params)),
                  afford::invalid_argument);
  params.prior = 0.5;
  params.prior_weight = 0.0;
  CHECK_THROWS_AS((afford::vote<afford::U2, afford::PoseAction>(db, relations, candidates, params)),
                  afford::invalid_argument);
}

TEST_CASE("direct proposition carries high-P actions into the novel relation's frame",
          "[prediction]") {
  // Database: three particles; only #1 has high P and enough support.
  std::vector<P2> db(3);
  std::vector<afford::Neighbourhood> stats(3);
  for (std::size_t i = 0; i < 3; ++i) {
    db[i] = mp(relation_at({0, 0, 0}, 0.05),
               action_at({0, 0, 0.02 * static_cast<double>(i + 1)}, 1, 1.0));
    stats[i].support = 10;
  }
  stats[0].probability = 0.2;
  stats[1].probability = 0.9;
  stats[2].probability = 0.95;
  stats[2].support = 1;  // below the median support
  const auto t = afford::default_manual_thresholds<afford::U2>();
  // Novel relations: one similar (d1 0.05) at (1, 0, 0) rotated, one dissimilar (d1 0.2).
  afford::U2 similar = relation_at({1, 0, 0}, 0.05);
  similar.T_world_relation.linear() =
      Eigen::AngleAxisd(0.5 * 3.14159265358979, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const std::vector<afford::U2> relations{similar, relation_at({2, 0, 0}, 0.2)};
  afford::DirectParams params;
  params.threads = 1;
  const auto out =
      afford::propose_actions<afford::U2, afford::PoseAction>(db, stats, t, relations, params);
  REQUIRE(out.size() == 1);
  CHECK(out[0].database_index == 1);
  CHECK(out[0].relation_index == 0);
  CHECK(out[0].kind == 1);
  CHECK(out[0].probability == Approx(0.9));
  // The action sat 4 cm along the relation's z; the novel frame's z is world −y.
  CHECK(out[0].T_world_action.translation().isApprox(Eigen::Vector3d(1, -0.04, 0), 1e-9));
  params.min_probability = 0.99;
  CHECK(afford::propose_actions<afford::U2, afford::PoseAction>(db, stats, t, relations, params)
            .empty());
  params.min_probability = 2.0;
  CHECK_THROWS_AS(
      (afford::propose_actions<afford::U2, afford::PoseAction>(db, stats, t, relations, params)),
      afford::invalid_argument);
  CHECK(afford::support_quantile(stats, 0.5) == 10);
}

namespace {

// The draw of VotePairing::fixed_local as first written: the local list from
// each relation's frame, then a partial Fisher–Yates shuffle.
std::vector<std::uint32_t> reference_draw(const std::vector<afford::U2>& relations,
                                          const afford::PoseAction& candidate, std::uint32_t l,
                                          const afford::VotingParams& params) {
  std::vector<std::uint32_t> local;
  const Eigen::Vector3d position = candidate.T_world_action.translation();
  for (std::size_t i = 0; i < relations.size(); ++i) {
    const Eigen::Vector3d o = relations[i].T_world_relation.translation();
    const double r2 = params.locality_radius * params.locality_radius;
    if ((o - position).squaredNorm() <= r2) local.push_back(static_cast<std::uint32_t>(i));
  }
  afford::RandomStream rng(params.seed, {0x766f7465ULL, params.object_id, l});
  const std::size_t take = std::min(params.particles_per_candidate, local.size());
  for (std::size_t k = 0; k < take; ++k) {
    const std::size_t j = k + static_cast<std::size_t>(rng.below(local.size() - k));
    std::swap(local[k], local[j]);
  }
  local.resize(take);
  return local;
}

// A novel object: relations and candidates scattered in a 12 cm box, plus a
// far candidate and an isolated pair (a candidate with one local relation).
struct NovelObject {
  std::vector<afford::U2> relations;
  std::vector<afford::PoseAction> candidates;
};

NovelObject novel_object(std::uint64_t seed) {
  afford::RandomStream rng(seed);
  NovelObject o;
  for (int i = 0; i < 80; ++i) {
    afford::U2 r = relation_at({rng.uniform(0, 0.12), rng.uniform(0, 0.12), rng.uniform(0, 0.05)},
                               rng.uniform(0.01, 0.1));
    r.parameters[0] = rng.uniform(0, 3.1);
    r.T_world_relation.linear() =
        Eigen::AngleAxisd(rng.uniform(-3, 3), Eigen::Vector3d(0.3, 0.2, 1).normalized())
            .toRotationMatrix();
    o.relations.push_back(r);
  }
  o.relations.push_back(relation_at({3, 3, 3}, 0.05));
  for (int i = 0; i < 60; ++i) {
    o.candidates.push_back(action_at({rng.uniform(0, 0.12), rng.uniform(0, 0.12), 0.02},
                                     static_cast<int>(rng.below(2)), 0));
  }
  o.candidates.push_back(action_at({3, 3, 3.01}, 0, 0));  // one local relation
  o.candidates.push_back(action_at({9, 9, 9}, 0, 0));     // none
  return o;
}

}  // namespace

TEST_CASE("voting against the ActionPerceptionDB equals brute force and the counting tree",
          "[prediction][database]") {
  using R = afford::U2;
  BruteDb brute;
  brute.t = afford::default_manual_thresholds<R>() * 3.0;
  const NovelObject obj = novel_object(21);
  afford::RandomStream rng(12);
  for (int i = 0; i < 3000; ++i) {
    const afford::U2& r = obj.relations[rng.below(obj.relations.size() - 1)];
    brute.particles.push_back(
        mp(r, action_at(r.T_world_relation.translation() + Eigen::Vector3d(rng.uniform(-0.03, 0.03),
                                                                           rng.uniform(-0.03, 0.03),
                                                                           rng.uniform(0.0, 0.04)),
                        static_cast<int>(rng.below(2)), rng.uniform() < 0.4 ? 1.0 : 0.0)));
  }
  const auto ev = afford::analyse_brute_force<R, afford::PoseAction>(brute.particles, brute.t);
  const afford::ActionPerceptionDB<R, afford::PoseAction> db(brute.particles, ev, brute.t);
  afford::IndexOptions tree_only;
  tree_only.query_index = false;
  const afford::ActionPerceptionDB<R, afford::PoseAction> old(brute.particles, ev, brute.t,
                                                              tree_only);
  for (const auto pairing :
       {afford::VotePairing::fixed_local, afford::VotePairing::alg1_rejection}) {
    for (const auto agg : {afford::VoteAggregation::mean, afford::VoteAggregation::pooled,
                           afford::VoteAggregation::log_odds}) {
      afford::VotingParams vp;
      vp.pairing = pairing;
      vp.aggregation = agg;
      vp.threads = 2;
      const auto want =
          afford::vote<R, afford::PoseAction>(brute, obj.relations, obj.candidates, vp);
      const auto got = afford::vote<R, afford::PoseAction>(db, obj.relations, obj.candidates, vp);
      const auto tree = afford::vote<R, afford::PoseAction>(old, obj.relations, obj.candidates, vp);
      std::size_t with = 0;
      for (std::size_t l = 0; l < want.size(); ++l) {
        INFO("candidate " << l);
        CHECK(got[l].probability == want[l].probability);
        CHECK(got[l].votes == want[l].votes);
        CHECK(got[l].mean_support == want[l].mean_support);
        CHECK(tree[l].probability == want[l].probability);
        CHECK(tree[l].votes == want[l].votes);
        with += want[l].probability ? 1U : 0U;
      }
      CHECK(with > want.size() / 2);
    }
  }
  // The draw itself equals the reference draw.
  afford::VotingParams vp;
  vp.object_id = 5;
  for (std::uint32_t l = 0; l < obj.candidates.size(); ++l) {
    const auto ps =
        afford::voting_particles<R, afford::PoseAction>(obj.relations, obj.candidates[l], l, vp);
    const auto ref = reference_draw(obj.relations, obj.candidates[l], l, vp);
    REQUIRE(ps.size() == ref.size());
    for (std::size_t k = 0; k < ps.size(); ++k) CHECK(ps[k].relation_index == ref[k]);
  }
}

TEST_CASE("Alg. 1 pairing: random relations with rejection, local and deterministic",
          "[prediction]") {
  using R = afford::U2;
  const NovelObject obj = novel_object(4);
  afford::VotingParams vp;
  vp.pairing = afford::VotePairing::alg1_rejection;
  vp.locality_radius = 0.05;
  vp.object_id = 9;
  std::size_t repeated = 0;
  std::size_t fewer = 0;
  for (std::uint32_t l = 0; l < obj.candidates.size(); ++l) {
    const auto& c = obj.candidates[l];
    const auto ps = afford::voting_particles<R, afford::PoseAction>(obj.relations, c, l, vp);
    CHECK(ps.size() <= vp.particles_per_candidate);
    fewer += ps.size() < vp.particles_per_candidate ? 1U : 0U;
    std::vector<std::uint32_t> seen;
    for (const auto& p : ps) {
      const Eigen::Vector3d o = obj.relations[p.relation_index].T_world_relation.translation();
      CHECK((o - c.T_world_action.translation()).norm() <= vp.locality_radius * (1 + 1e-12));
      CHECK(p.action_index == l);
      repeated += std::count(seen.begin(), seen.end(), p.relation_index) > 0 ? 1U : 0U;
      seen.push_back(p.relation_index);
    }
  }
  CHECK(repeated > 0);  // with replacement
  CHECK(fewer > 0);     // rejection gives up on candidates with few local relations
  const auto far =
      afford::voting_particles<R, afford::PoseAction>(obj.relations, obj.candidates.back(), 0, vp);
  CHECK(far.empty());
  const auto lone = afford::voting_particles<R, afford::PoseAction>(
      obj.relations, obj.candidates[obj.candidates.size() - 2], 0, vp);
  REQUIRE_FALSE(lone.empty());
  for (const auto& p : lone) CHECK(p.relation_index == obj.relations.size() - 1);

  // Deterministic across thread counts, nested counts equal single votes,
  // different from the fixed scheme.
  BruteDb db;
  db.t = afford::default_manual_thresholds<R>() * 3.0;
  afford::RandomStream rng(8);
  for (int i = 0; i < 800; ++i) {
    const afford::U2& r = obj.relations[rng.below(obj.relations.size())];
    db.particles.push_back(mp(
        r, action_at(r.T_world_relation.translation() + Eigen::Vector3d(0, 0, rng.uniform(0, 0.03)),
                     static_cast<int>(rng.below(2)), rng.uniform() < 0.5 ? 1.0 : 0.0)));
  }
  vp.threads = 1;
  const auto a = afford::vote<R, afford::PoseAction>(db, obj.relations, obj.candidates, vp);
  vp.threads = 3;
  const auto b = afford::vote<R, afford::PoseAction>(db, obj.relations, obj.candidates, vp);
  for (std::size_t l = 0; l < a.size(); ++l) {
    CHECK(a[l].probability == b[l].probability);
    CHECK(a[l].particles == b[l].particles);
  }
  const std::vector<std::size_t> counts{16, 3, 40};
  const auto nested = afford::vote_counts<R, afford::PoseAction>(
      db, obj.relations, obj.candidates, vp, std::span<const std::size_t>(counts));
  for (std::size_t i = 0; i < counts.size(); ++i) {
    vp.particles_per_candidate = counts[i];
    const auto single = afford::vote<R, afford::PoseAction>(db, obj.relations, obj.candidates, vp);
    for (std::size_t l = 0; l < single.size(); ++l) {
      CHECK(nested[i][l].probability == single[l].probability);
      CHECK(nested[i][l].particles == single[l].particles);
    }
  }
  vp.particles_per_candidate = 16;
  vp.pairing = afford::VotePairing::fixed_local;
  const auto fixed = afford::vote<R, afford::PoseAction>(db, obj.relations, obj.candidates, vp);
  bool differs = false;
  for (std::size_t l = 0; l < a.size(); ++l)
    differs = differs || fixed[l].particles != a[l].particles;
  CHECK(differs);
  vp.pairing = afford::VotePairing::alg1_rejection;
  vp.max_attempts = 0;
  CHECK_THROWS_AS((afford::vote<R, afford::PoseAction>(db, obj.relations, obj.candidates, vp)),
                  afford::invalid_argument);
}

namespace {

// A brute-force database for any relation type: eq. 7 pair by pair.
template <class R>
struct BruteDbOf {
  using P = afford::Particle<R, afford::PoseAction>;
  std::vector<P> particles;
  afford::threshold_vector<R> t;
  afford::Neighbourhood query(const P& q) const {
    afford::Neighbourhood n;
    double sum = 0.0;
    for (const auto& p : particles) {
      if (afford::ParticleMetric<R>::neighbours(p, q, t)) {
        ++n.support;
        sum += p.evaluation;
      }
    }
    n.probability = n.support > 0 ? sum / n.support : std::nan("");
    return n;
  }
};

// A value on a dyadic lattice of step @p step (exact differences, so
// distances land exactly on thresholds that are multiples of the step).
double lattice(afford::RandomStream& rng, double step, int cells) {
  return step * static_cast<double>(static_cast<int>(rng.below(static_cast<std::uint64_t>(cells))));
}

// A seeded novel object and database of relation R: relations and
// candidates on a dyadic lattice (identity frames, so a particle's position
// is an exact difference), DB particles made from the object's own relations
// and jittered candidates, with many distances exactly at a threshold.
template <class R>
struct RandomCase {
  std::vector<R> relations;
  std::vector<afford::PoseAction> candidates;
  BruteDbOf<R> brute;
};

template <class R>
RandomCase<R> random_case(std::uint64_t seed, double scale) {
  constexpr std::size_t K = afford::relation_traits<R>::parameter_count;
  afford::RandomStream rng(seed);
  RandomCase<R> c;
  const double step = 1.0 / 64.0;
  for (int i = 0; i < 60; ++i) {
    R r;
    r.T_world_relation.translation() =
        Eigen::Vector3d(lattice(rng, step, 8), lattice(rng, step, 8), lattice(rng, step, 4));
    for (std::size_t j = 0; j < K; ++j) {
      r.parameters[static_cast<Eigen::Index>(j)] =
          afford::relation_traits<R>::parameter_kinds[j] == afford::ParameterKind::azimuth
              ? lattice(rng, 0.125, 50) - 3.0  // straddles the wrap
              : lattice(rng, 0.125, 8);
    }
    c.relations.push_back(r);
  }
  for (int i = 0; i < 50; ++i) {
    afford::PoseAction a;
    a.T_world_action.translation() =
        Eigen::Vector3d(lattice(rng, step, 10), lattice(rng, step, 10), lattice(rng, step, 6));
    if (rng.uniform() < 0.5) {
      a.T_world_action.linear() =
          Eigen::AngleAxisd(lattice(rng, 0.125, 8), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    }
    a.template_id = static_cast<int>(rng.below(3));
    c.candidates.push_back(a);
  }
  // Thresholds: multiples of the lattice steps, so ties are frequent.
  c.brute.t = afford::threshold_vector<R>::Zero();
  c.brute.t[0] = c.brute.t[1] = c.brute.t[2] = 2.0 * step * scale;
  c.brute.t[3] = 0.5 * scale;
  for (std::size_t j = 0; j < K; ++j) c.brute.t[static_cast<Eigen::Index>(4 + j)] = 0.25 * scale;
  for (int i = 0; i < 2500; ++i) {
    const R& r = c.relations[rng.below(c.relations.size())];
    afford::PoseAction a = c.candidates[rng.below(c.candidates.size())];
    a.T_world_action.translation() +=
        Eigen::Vector3d(lattice(rng, step, 5), lattice(rng, step, 5), lattice(rng, step, 3)) -
        Eigen::Vector3d(2 * step, 2 * step, step);
    a.template_id = static_cast<int>(rng.below(3));
    auto p = afford::make_particle(r, a, 0, 0);
    p.evaluation = rng.uniform() < 0.4 ? 1.0 : (rng.uniform() < 0.5 ? 0.0 : 0.25);
    c.brute.particles.push_back(p);
  }
  return c;
}

}  // namespace

TEMPLATE_TEST_CASE("voting by the database index equals brute force on seeded random databases",
                   "[prediction][database]", afford::U1, afford::U2, afford::U2Boundary) {
  using R = TestType;
  std::size_t compared = 0;
  std::size_t voted = 0;
  for (const std::uint64_t seed : {3ULL, 17ULL}) {
    for (const double scale : {0.5, 1.0, 2.0}) {
      const RandomCase<R> c = random_case<R>(seed, scale);
      const auto ev =
          afford::analyse_brute_force<R, afford::PoseAction>(c.brute.particles, c.brute.t);
      const afford::ActionPerceptionDB<R, afford::PoseAction> db(c.brute.particles, ev, c.brute.t);
      for (const double radius : {1.0 / 32.0, 0.0625, 0.125}) {
        for (const auto pairing :
             {afford::VotePairing::fixed_local, afford::VotePairing::alg1_rejection}) {
          for (const auto agg : {afford::VoteAggregation::mean, afford::VoteAggregation::pooled,
                                 afford::VoteAggregation::log_odds}) {
            afford::VotingParams vp;
            vp.locality_radius = radius;
            vp.pairing = pairing;
            vp.aggregation = agg;
            vp.particles_per_candidate = 12;
            vp.threads = 2;
            vp.object_id = seed;
            const std::vector<std::size_t> counts{1, 5, 12};
            const auto want = afford::vote_counts<R, afford::PoseAction>(
                c.brute, c.relations, c.candidates, vp, std::span<const std::size_t>(counts));
            const auto got = afford::vote_counts<R, afford::PoseAction>(
                db, c.relations, c.candidates, vp, std::span<const std::size_t>(counts));
            for (std::size_t i = 0; i < counts.size(); ++i) {
              for (std::size_t l = 0; l < c.candidates.size(); ++l) {
                INFO("seed " << seed << " scale " << scale << " radius " << radius << " count "
                             << counts[i] << " candidate " << l);
                CHECK(got[i][l].probability == want[i][l].probability);
                CHECK(got[i][l].votes == want[i][l].votes);
                CHECK(got[i][l].particles == want[i][l].particles);
                CHECK(got[i][l].mean_support == want[i][l].mean_support);
                ++compared;
                voted += want[i][l].votes > 0 ? 1U : 0U;
              }
            }
          }
        }
      }
    }
  }
  CHECK(voted > compared / 4);  // the comparison is not vacuous
}

TEST_CASE("the voting draw equals the reference draw, origins exactly at the locality radius",
          "[prediction]") {
  // Dyadic coordinates: squared distances are exact, many equal r².
  std::vector<afford::U2> relations;
  const double r = 0.125;
  for (int i = 0; i < 200; ++i) {
    const double x = 0.0625 * static_cast<double>(i % 9);
    const double y = 0.0625 * static_cast<double>((i / 9) % 9);
    relations.push_back(relation_at({x, y, 0.0}, 0.05));
  }
  std::size_t ties = 0;
  for (std::uint32_t l = 0; l < 81; ++l) {
    const afford::PoseAction a = action_at(
        {0.0625 * static_cast<double>(l % 9), 0.0625 * static_cast<double>(l / 9), 0.0}, 0, 0);
    for (const auto& rel : relations) {
      ties += (rel.T_world_relation.translation() - a.T_world_action.translation()).squaredNorm() ==
                      r * r
                  ? 1U
                  : 0U;
    }
    for (const std::size_t k : {std::size_t{3}, std::size_t{16}, std::size_t{400}}) {
      afford::VotingParams vp;
      vp.locality_radius = r;
      vp.particles_per_candidate = k;
      vp.object_id = 9;
      const auto ps = afford::voting_particles<afford::U2, afford::PoseAction>(relations, a, l, vp);
      const auto ref = reference_draw(relations, a, l, vp);
      REQUIRE(ps.size() == ref.size());
      for (std::size_t i = 0; i < ps.size(); ++i) CHECK(ps[i].relation_index == ref[i]);
    }
  }
  CHECK(ties > 100);
}

TEST_CASE("the voting draw's float pre-test equals the reference draw far from the origin",
          "[prediction]") {
  // Origins near a sphere of radius r around each candidate (within a
  // relative 1e-6 .. 1e-12 of r, on both sides), objects placed at 0, 10 m
  // and 10 km, one origin NaN and one infinite, and a candidate at 1e31 m
  // (the reference test for every origin): the local lists must be the ones
  // of Eigen's squaredNorm() <= r², so the draws are equal.
  afford::RandomStream rng(41);
  const double r = 0.12;
  for (const double offset : {0.0, 10.0, 1e4}) {
    const Eigen::Vector3d base(offset, -0.5 * offset, 0.25 * offset);
    std::vector<afford::PoseAction> candidates;
    for (int l = 0; l < 12; ++l) {
      candidates.push_back(action_at(
          base + Eigen::Vector3d(rng.uniform(0, 0.2), rng.uniform(0, 0.2), rng.uniform(0, 0.2)), 0,
          0.0));
    }
    std::vector<afford::U2> relations;
    for (int i = 0; i < 301; ++i) {
      const Eigen::Vector3d c =
          candidates[static_cast<std::size_t>(i) % candidates.size()].T_world_action.translation();
      Eigen::Vector3d u(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
      u.normalize();
      const double rel = i % 3 == 0 ? 1e-12 : i % 3 == 1 ? 1e-9 : 1e-6;
      const double scale = r * (1.0 + (i % 2 == 0 ? rel : -rel));
      const Eigen::Vector3d origin =
          i % 5 == 0 ? Eigen::Vector3d(base + Eigen::Vector3d(rng.uniform(0, 0.2), 0.1, 0.1))
                     : Eigen::Vector3d(c + scale * u);
      relations.push_back(relation_at(origin, 0.05));
    }
    relations[7].T_world_relation.translation().x() = std::numeric_limits<double>::quiet_NaN();
    relations[11].T_world_relation.translation().y() = std::numeric_limits<double>::infinity();
    candidates.push_back(action_at({1e31, 0, 0}, 0, 0.0));
    afford::VotingParams vp;
    vp.locality_radius = r;
    vp.particles_per_candidate = 400;  // the whole local list, in draw order
    vp.object_id = 3;
    std::size_t local = 0;
    for (std::uint32_t l = 0; l < candidates.size(); ++l) {
      const auto ps =
          afford::voting_particles<afford::U2, afford::PoseAction>(relations, candidates[l], l, vp);
      const auto ref = reference_draw(relations, candidates[l], l, vp);
      REQUIRE(ps.size() == ref.size());
      for (std::size_t i = 0; i < ps.size(); ++i) CHECK(ps[i].relation_index == ref[i]);
      local += ref.size();
    }
    CHECK(local > 300);  // about half the near-sphere origins are inside
  }
}

TEST_CASE("voting by the database index equals brute force off the fast paths",
          "[prediction][database]") {
  // The query index's float pre-test of the parameters is given up for a
  // database holding a parameter of magnitude >= 1e30 (the exact test for
  // every point); a candidate of a kind no database point has; one
  // candidate alone (groups of one query).
  using R = afford::U2Boundary;
  std::size_t voted = 0;
  for (const bool huge : {false, true}) {
    RandomCase<R> c = random_case<R>(29, 1.0);
    if (huge) c.brute.particles[5].parameters[4] = 1e31;
    c.candidates[3].template_id = 7;
    const auto ev =
        afford::analyse_brute_force<R, afford::PoseAction>(c.brute.particles, c.brute.t);
    const afford::ActionPerceptionDB<R, afford::PoseAction> db(c.brute.particles, ev, c.brute.t);
    afford::VotingParams vp;
    vp.locality_radius = 0.125;
    vp.particles_per_candidate = 12;
    vp.object_id = 29;
    for (const std::size_t first : {std::size_t{0}, std::size_t{3}}) {
      const std::size_t count = first == 0 ? c.candidates.size() : 1;
      const std::span<const afford::PoseAction> cands(c.candidates.data() + first, count);
      const auto want = afford::vote<R, afford::PoseAction>(c.brute, c.relations, cands, vp);
      const auto got = afford::vote<R, afford::PoseAction>(db, c.relations, cands, vp);
      REQUIRE(got.size() == want.size());
      for (std::size_t l = 0; l < want.size(); ++l) {
        INFO("huge " << huge << " first " << first << " candidate " << l);
        CHECK(got[l].probability == want[l].probability);
        CHECK(got[l].votes == want[l].votes);
        CHECK(got[l].mean_support == want[l].mean_support);
        voted += want[l].votes > 0 ? 1U : 0U;
      }
      if (first == 3) CHECK(got[0].votes == 0);  // kind 7: no neighbours
    }
  }
  CHECK(voted > 40);
}

TEST_CASE("voting equals brute force with the AVX2 loops off and on", "[prediction][database]") {
  // The draw's locality pre-test and the query index's float leaf pre-test
  // have AVX2 versions chosen at run time (simd::wide(): on where the CPU
  // runs AVX2). Each comparison runs with them off and, where the CPU has
  // AVX2, on: the draws equal the reference draw, the votes brute force, and
  // the two paths each other.
  namespace simd = afford::detail::simd;
  CHECK(simd::wide() == simd::cpu_has_avx2());  // the default
  struct Restore {
    bool on;
    ~Restore() { simd::use_wide(on); }
  } restore{simd::wide()};
  using R = afford::U2Boundary;
  std::vector<std::vector<std::optional<double>>> by_path;
  std::size_t voted = 0;
  std::size_t drawn = 0;
  for (const bool wide : {false, true}) {
    simd::use_wide(wide);
    CHECK(simd::wide() == (wide && simd::cpu_has_avx2()));
    std::vector<std::optional<double>> all;
    for (const std::uint64_t seed : {5ULL, 23ULL}) {
      for (const double scale : {0.5, 2.0}) {
        const RandomCase<R> c = random_case<R>(seed, scale);
        const auto ev =
            afford::analyse_brute_force<R, afford::PoseAction>(c.brute.particles, c.brute.t);
        // Leaves of 4 points (many nodes pruned or wholly in) and the default.
        afford::IndexOptions io;
        io.query_leaf_size = seed == 5 ? 4 : io.query_leaf_size;
        const afford::ActionPerceptionDB<R, afford::PoseAction> db(c.brute.particles, ev, c.brute.t,
                                                                   io);
        for (const double radius : {1.0 / 32.0, 0.125}) {
          afford::VotingParams vp;
          vp.locality_radius = radius;
          vp.particles_per_candidate = 12;
          vp.object_id = seed;
          const std::vector<std::size_t> counts{1, 5, 12};
          const auto want = afford::vote_counts<R, afford::PoseAction>(
              c.brute, c.relations, c.candidates, vp, std::span<const std::size_t>(counts));
          const auto got = afford::vote_counts<R, afford::PoseAction>(
              db, c.relations, c.candidates, vp, std::span<const std::size_t>(counts));
          for (std::size_t i = 0; i < counts.size(); ++i) {
            for (std::size_t l = 0; l < c.candidates.size(); ++l) {
              INFO("wide " << wide << " seed " << seed << " scale " << scale << " radius " << radius
                           << " count " << counts[i] << " candidate " << l);
              CHECK(got[i][l].probability == want[i][l].probability);
              CHECK(got[i][l].votes == want[i][l].votes);
              CHECK(got[i][l].particles == want[i][l].particles);
              CHECK(got[i][l].mean_support == want[i][l].mean_support);
              voted += want[i][l].votes > 0 ? 1U : 0U;
              all.push_back(got[i][l].probability);
            }
          }
        }
      }
    }
    // The draw alone: origins within a relative 1e-12 .. 1e-6 of r around
    // each candidate (both sides), 10 m from the origin, 203 relations (not
    // a multiple of 8: the padding is read).
    afford::RandomStream rng(77);
    const double r = 0.12;
    std::vector<afford::PoseAction> candidates;
    for (int l = 0; l < 9; ++l) {
      candidates.push_back(action_at(
          Eigen::Vector3d(10.0 + rng.uniform(0, 0.2), rng.uniform(0, 0.2), rng.uniform(0, 0.2)), 0,
          0.0));
    }
    std::vector<afford::U2> relations;
    for (int i = 0; i < 203; ++i) {
      const Eigen::Vector3d centre =
          candidates[static_cast<std::size_t>(i) % candidates.size()].T_world_action.translation();
      Eigen::Vector3d u(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
      u.normalize();
      const double rel = i % 3 == 0 ? 1e-12 : i % 3 == 1 ? 1e-9 : 1e-6;
      relations.push_back(relation_at(centre + r * (1.0 + (i % 2 == 0 ? rel : -rel)) * u, 0.05));
    }
    afford::VotingParams vp;
    vp.locality_radius = r;
    vp.particles_per_candidate = 400;  // the whole local list, in draw order
    vp.object_id = 4;
    for (std::uint32_t l = 0; l < candidates.size(); ++l) {
      const auto ps =
          afford::voting_particles<afford::U2, afford::PoseAction>(relations, candidates[l], l, vp);
      const auto ref = reference_draw(relations, candidates[l], l, vp);
      REQUIRE(ps.size() == ref.size());
      for (std::size_t i = 0; i < ps.size(); ++i) CHECK(ps[i].relation_index == ref[i]);
      drawn += ref.size();
    }
    by_path.push_back(std::move(all));
  }
  CHECK(by_path[0] == by_path[1]);
  CHECK(voted > by_path[0].size() / 4);  // not vacuous
  CHECK(drawn > 100);
}
