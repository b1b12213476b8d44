// SPDX-License-Identifier: MIT
// The two-stage analysis split into stage_one() per object and stage_two()
// over the pooled survivors: their composition (two_stage_analysis()) gives
// the results of the single-call implementation it replaced, bit for bit,
// for both threshold scopes, and the parts alone (as the CLI's MPI ranks
// run them) give the same again.
#include <catch2/catch.hpp>
#include <cstdint>
#include <cstring>
#include <span>
#include <vector>

#include "afford/core/parallel.hpp"
#include "afford/learning/detail/synthetic.hpp"
#include "afford/learning/thresholds.hpp"
#include "afford/learning/two_stage.hpp"
#include "afford/perception/relations.hpp"

namespace {

using afford::Particle;
using afford::PoseAction;

// two_stage_analysis() as it was before the split (main at 7ccfc0c), kept
// verbatim as the reference of the composition.
namespace before {
using namespace afford;
template <FeatureRelation R, Action A, class Policy>
  requires ThresholdPolicy<Policy, R, A> TwoStageResult<R, A> reference_two_stage(
      std::span<const std::vector<Particle<R, A>>> objects, const Policy& policy,
      const TwoStageOptions& options = {}) {
    const std::size_t m = objects.size();
    TwoStageResult<R, A> res;
    res.stage_one_thresholds.resize(m);
    res.stage_one.resize(m);
    res.minimum_support.assign(m, 0.0);
    res.survivors.assign(m, 0);
    threshold_vector<R> global_t;
    if (options.scope == ThresholdScope::global) {
      std::vector<Particle<R, A>> all;
      for (const auto& o : objects) all.insert(all.end(), o.begin(), o.end());
      global_t = policy.template thresholds<R, A>(std::span<const Particle<R, A>>(all));
    }
    // Stage 1 (in parallel over objects, each analysis on one thread): every
    // object writes only its own slots, so the result is thread-independent.
    std::vector<std::vector<unsigned char>> keep(m);
    AnalysisOptions inner;
    inner.threads = 1;  // parallel over objects instead
    inner.index = options.index;
    afford::parallel_for(
        m,
        [&](std::size_t o) {
          const std::span<const Particle<R, A>> ps(objects[o]);
          if (ps.empty()) return;
          const threshold_vector<R> t = options.scope == ThresholdScope::global
                                            ? global_t
                                            : policy.template thresholds<R, A>(ps);
          res.stage_one_thresholds[o] = t;
          res.stage_one[o] = analyse<R, A>(ps, t, inner);
          res.minimum_support[o] = options.filter.minimum(res.stage_one[o]);
          keep[o] = options.filter.keep(res.stage_one[o]);
          res.survivors[o] =
              static_cast<std::size_t>(std::count(keep[o].begin(), keep[o].end(), 1));
        },
        options.threads, 1);
    // Stage 2: the pooled survivors, object by object, in particle order.
    std::vector<Particle<R, A>> pooled;
    for (std::size_t o = 0; o < m; ++o) {
      for (std::size_t i = 0; i < objects[o].size(); ++i) {
        if (keep[o][i] != 0) pooled.push_back(objects[o][i]);
      }
    }
    if (pooled.empty()) {
      res.stage_two_thresholds =
          options.scope == ThresholdScope::global ? global_t : threshold_vector<R>::Ones();
      return res;
    }
    const std::span<const Particle<R, A>> pool(pooled);
    res.stage_two_thresholds =
        options.scope == ThresholdScope::global ? global_t : policy.template thresholds<R, A>(pool);
    AnalysisOptions outer;
    outer.threads = options.threads;
    outer.index = options.index;
    std::vector<Neighbourhood> ev = analyse<R, A>(pool, res.stage_two_thresholds, outer);
    res.database = ActionPerceptionDB<R, A>(std::move(pooled), std::move(ev),
                                            res.stage_two_thresholds, options.index);
    return res;
  }
}  // namespace before

template <class T>
bool same_bits(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

template <class R>
bool same_vector(const afford::threshold_vector<R>& a, const afford::threshold_vector<R>& b) {
  for (Eigen::Index d = 0; d < a.size(); ++d) {
    if (!same_bits(a[d], b[d])) return false;
  }
  return true;
}

template <class R>
void require_same_particle(const Particle<R, PoseAction>& a, const Particle<R, PoseAction>& b) {
  for (Eigen::Index d = 0; d < a.parameters.size(); ++d)
    REQUIRE(same_bits(a.parameters[d], b.parameters[d]));
  for (int d = 0; d < 3; ++d) REQUIRE(same_bits(a.position[d], b.position[d]));
  REQUIRE(same_bits(a.rotation.coeffs(), b.rotation.coeffs()));
  REQUIRE(a.kind == b.kind);
  REQUIRE(same_bits(a.evaluation, b.evaluation));
  REQUIRE(a.relation_index == b.relation_index);
  REQUIRE(a.action_index == b.action_index);
  REQUIRE(a.object == b.object);
}

// Everything but the thresholds of objects without particles (the old code
// left them unset) is the same bits.
template <class R>
void require_same_result(const afford::TwoStageResult<R, PoseAction>& a,
                         const afford::TwoStageResult<R, PoseAction>& b,
                         const std::vector<std::vector<Particle<R, PoseAction>>>& objects) {
  REQUIRE(a.database.size() == b.database.size());
  for (std::size_t i = 0; i < a.database.size(); ++i) {
    require_same_particle<R>(a.database.particles()[i], b.database.particles()[i]);
    REQUIRE(a.database.neighbourhoods()[i].support == b.database.neighbourhoods()[i].support);
    REQUIRE(same_bits(a.database.neighbourhoods()[i].probability,
                      b.database.neighbourhoods()[i].probability));
  }
  REQUIRE(same_vector<R>(a.stage_two_thresholds, b.stage_two_thresholds));
  if (a.database.size() > 0)
    REQUIRE(same_vector<R>(a.database.thresholds(), b.database.thresholds()));
  REQUIRE(a.stage_one.size() == objects.size());
  REQUIRE(b.stage_one.size() == objects.size());
  for (std::size_t o = 0; o < objects.size(); ++o) {
    REQUIRE(a.survivors[o] == b.survivors[o]);
    REQUIRE(same_bits(a.minimum_support[o], b.minimum_support[o]));
    REQUIRE(a.stage_one[o].size() == b.stage_one[o].size());
    for (std::size_t i = 0; i < a.stage_one[o].size(); ++i) {
      REQUIRE(a.stage_one[o][i].support == b.stage_one[o][i].support);
      REQUIRE(same_bits(a.stage_one[o][i].probability, b.stage_one[o][i].probability));
    }
    if (!objects[o].empty()) {
      REQUIRE(same_vector<R>(a.stage_one_thresholds[o], b.stage_one_thresholds[o]));
    }
  }
}

template <class R>
std::vector<std::vector<Particle<R, PoseAction>>> training_objects() {
  std::vector<std::vector<Particle<R, PoseAction>>> objects;
  for (std::uint64_t o = 0; o < 4; ++o) {
    objects.push_back(afford::detail::synthetic_particles<R, PoseAction>(300 + 70 * o, 31 + o));
  }
  objects.insert(objects.begin() + 2, std::vector<Particle<R, PoseAction>>{});  // no particles
  return objects;
}

}  // namespace

TEMPLATE_TEST_CASE("two-stage analysis: stage_one + stage_two equals the single call, bit for bit",
                   "[learning][two_stage]", afford::U2, afford::U1Boundary) {
  using R = TestType;
  const auto objects = training_objects<R>();
  const std::span<const std::vector<Particle<R, PoseAction>>> span(objects);
  const std::vector<afford::SupportFilter> filters{{},
                                                   afford::SupportFilter::decile(3),
                                                   afford::SupportFilter::decile(10),
                                                   {afford::SupportFilterKind::median, 1.0},
                                                   {afford::SupportFilterKind::quantile, 0.5}};
  for (const auto scope : {afford::ThresholdScope::per_stage, afford::ThresholdScope::global}) {
    for (const auto& filter : filters) {
      for (const unsigned threads : {1U, 3U}) {
        afford::TwoStageOptions opt;
        opt.filter = filter;
        opt.scope = scope;
        opt.threads = threads;
        const afford::Scott scott{1.5};
        afford::Manual manual;
        manual.multiplier = 2.0;
        const auto old_s = before::reference_two_stage<R, PoseAction>(span, scott, opt);
        const auto new_s = afford::two_stage_analysis<R, PoseAction>(span, scott, opt);
        require_same_result<R>(old_s, new_s, objects);
        const auto old_m = before::reference_two_stage<R, PoseAction>(span, manual, opt);
        const auto new_m = afford::two_stage_analysis<R, PoseAction>(span, manual, opt);
        require_same_result<R>(old_m, new_m, objects);
        CHECK(new_s.database.size() > 0);
        if (scope == afford::ThresholdScope::global) {
          // One threshold vector for both stages: the policy on every particle.
          const auto g = afford::global_thresholds<R, PoseAction>(span, scott);
          CHECK(same_vector<R>(new_s.stage_two_thresholds, g));
          for (std::size_t o = 0; o < objects.size(); ++o) {
            if (!objects[o].empty()) CHECK(same_vector<R>(new_s.stage_one_thresholds[o], g));
          }
        }
      }
    }
  }
}

TEST_CASE("two-stage analysis: stage_one() per object, apart, then stage_two()",
          "[learning][two_stage]") {
  using R = afford::U2;
  const auto objects = training_objects<R>();
  const std::span<const std::vector<Particle<R, PoseAction>>> span(objects);
  const afford::Scott policy{1.5};
  for (const auto scope : {afford::ThresholdScope::per_stage, afford::ThresholdScope::global}) {
    afford::TwoStageOptions opt;
    opt.filter = afford::SupportFilter::decile(4);
    opt.scope = scope;
    opt.threads = 2;
    const auto whole = afford::two_stage_analysis<R, PoseAction>(span, policy, opt);
    // As the MPI ranks do: each object's stage 1 on its own (in reverse
    // order, several threads each), then stage 2 where all particles are.
    const bool global = scope == afford::ThresholdScope::global;
    const auto g = afford::global_thresholds<R, PoseAction>(span, policy);
    std::vector<afford::StageOneResult<R>> first(objects.size());
    for (std::size_t o = objects.size(); o-- > 0;) {
      first[o] = afford::stage_one<R, PoseAction>(
          std::span<const Particle<R, PoseAction>>(objects[o]), policy, opt, global ? &g : nullptr);
      CHECK(first[o].keep.size() == objects[o].size());
      CHECK(first[o].survivors == opt.filter.rank_kept(objects[o].size()));
    }
    CHECK(first[2].neighbourhoods.empty());
    CHECK(first[2].survivors == 0);
    const auto parts =
        afford::stage_two<R, PoseAction>(span, first, policy, opt, global ? &g : nullptr);
    require_same_result<R>(whole, parts, objects);
  }
  // Global scope without its thresholds, and stage-1 results that do not
  // belong to the objects, are refused.
  afford::TwoStageOptions g;
  g.scope = afford::ThresholdScope::global;
  const std::span<const Particle<R, PoseAction>> first_object(objects[0]);
  CHECK_THROWS_AS((afford::stage_one<R, PoseAction>(first_object, policy, g)),
                  afford::invalid_argument);
  std::vector<afford::StageOneResult<R>> first(objects.size());
  for (std::size_t o = 0; o < objects.size(); ++o) {
    first[o] = afford::stage_one<R, PoseAction>(
        std::span<const Particle<R, PoseAction>>(objects[o]), policy, afford::TwoStageOptions{});
  }
  CHECK_THROWS_AS((afford::stage_two<R, PoseAction>(span, first, policy, g)),
                  afford::invalid_argument);
  auto short_mask = first;
  short_mask[1].keep.pop_back();
  CHECK_THROWS_AS(
      (afford::stage_two<R, PoseAction>(span, short_mask, policy, afford::TwoStageOptions{})),
      afford::invalid_argument);
  auto fewer = first;
  fewer.pop_back();
  CHECK_THROWS_AS(
      (afford::stage_two<R, PoseAction>(span, fewer, policy, afford::TwoStageOptions{})),
      afford::invalid_argument);
}
