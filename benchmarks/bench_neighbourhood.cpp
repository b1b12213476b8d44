// SPDX-License-Identifier: MIT
// Neighbourhood analysis (Alg. 2): the counting index at 100k, 400k and 2M
// U2β particles with Scott thresholds sized for a median support of 5–50,
// the library's brute force at small n, database batch queries, and voting
// (Alg. 3) with each VoteAggregation, by the query index and by the counting
// tree, at 100k and at paper scale (300k, 48 voting particles).
// Synthetic data come from afford::detail::synthetic_particles (no Python).
//   bench_neighbourhood --benchmark_filter=Analyse
// Figures with the machine: docs/learning.md.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <map>
#include <utility>
#include <vector>

#include "afford/core/random.hpp"
#include "afford/learning/database.hpp"
#include "afford/learning/detail/synthetic.hpp"
#include "afford/learning/neighbourhood.hpp"
#include "afford/learning/thresholds.hpp"
#include "afford/perception/relations.hpp"
#include "afford/prediction/voting.hpp"

namespace {

using afford::PoseAction;

template <class R>
const std::vector<afford::Particle<R, PoseAction>>& data(std::size_t n) {
  static std::map<std::size_t, std::vector<afford::Particle<R, PoseAction>>> cache;
  auto it = cache.find(n);
  if (it == cache.end()) {
    it = cache.emplace(n, afford::detail::synthetic_particles<R, PoseAction>(n, 7)).first;
  }
  return it->second;
}

double median_support(const std::vector<afford::Neighbourhood>& r) {
  std::vector<std::uint32_t> s(r.size());
  for (std::size_t i = 0; i < r.size(); ++i) s[i] = r[i].support;
  std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(s.size() / 2), s.end());
  return s.empty() ? 0.0 : static_cast<double>(s[s.size() / 2]);
}

// Args: n, M_s × 100, threads.
template <class R>
void BM_Analyse(benchmark::State& state) {
  const auto& ps = data<R>(static_cast<std::size_t>(state.range(0)));
  const auto t =
      afford::Scott{static_cast<double>(state.range(1)) / 100.0}.thresholds<R, PoseAction>(ps);
  afford::AnalysisOptions opt;
  opt.threads = static_cast<unsigned>(state.range(2));
  std::vector<afford::Neighbourhood> r;
  for (auto _ : state) {
    r = afford::analyse<R, PoseAction>(ps, t, opt);
    benchmark::DoNotOptimize(r.data());
  }
  state.counters["median_support"] = median_support(r);
  state.counters["particles_per_s"] = benchmark::Counter(
      static_cast<double>(ps.size()), benchmark::Counter::kIsIterationInvariantRate);
}

template <class R>
void BM_BruteForce(benchmark::State& state) {
  const auto& ps = data<R>(static_cast<std::size_t>(state.range(0)));
  const auto t = afford::Scott{1.8}.thresholds<R, PoseAction>(ps);
  std::vector<afford::Neighbourhood> r;
  for (auto _ : state) {
    r = afford::analyse_brute_force<R, PoseAction>(ps, t, 1);
    benchmark::DoNotOptimize(r.data());
  }
  state.counters["median_support"] = median_support(r);
}

template <class R>
void BM_AnalyseSmall(benchmark::State& state) {
  const auto& ps = data<R>(static_cast<std::size_t>(state.range(0)));
  const auto t = afford::Scott{1.8}.thresholds<R, PoseAction>(ps);
  afford::AnalysisOptions opt;
  opt.threads = 1;
  for (auto _ : state) {
    auto r = afford::analyse<R, PoseAction>(ps, t, opt);
    benchmark::DoNotOptimize(r.data());
  }
}

// Database batch queries: 100k queries against a 100k database.
void BM_DatabaseQueryBatch(benchmark::State& state) {
  using R = afford::U2Boundary;
  const auto& ps = data<R>(200000);
  const std::vector<afford::Particle<R, PoseAction>> train(ps.begin(), ps.begin() + 100000);
  const std::vector<afford::Particle<R, PoseAction>> queries(ps.begin() + 100000, ps.end());
  const auto t = afford::Scott{1.6}.thresholds<R, PoseAction>(train);
  const auto ev = afford::analyse<R, PoseAction>(train, t);
  const afford::ActionPerceptionDB<R, PoseAction> db(train, ev, t);
  for (auto _ : state) {
    auto r = db.query_batch(queries, 1);
    benchmark::DoNotOptimize(r.data());
  }
}

// The voting workload: a database of the first @p db_size synthetic U2β
// particles (Scott M_s = 1.6) and a "novel object" of 2000 relations and
// candidates made from held-out particles, scattered in a 20 cm cube.
struct VoteWorkload {
  using R = afford::U2Boundary;
  afford::ActionPerceptionDB<R, PoseAction> db;
  std::vector<R> relations;
  std::vector<PoseAction> candidates;
};

const VoteWorkload& vote_workload(std::size_t db_size, bool query_index) {
  using R = VoteWorkload::R;
  static std::map<std::pair<std::size_t, bool>, VoteWorkload> cache;
  const auto key = std::make_pair(db_size, query_index);
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  const auto& ps = data<R>(db_size + 100000);
  const std::vector<afford::Particle<R, PoseAction>> train(
      ps.begin(), ps.begin() + static_cast<std::ptrdiff_t>(db_size));
  const auto t = afford::Scott{1.6}.thresholds<R, PoseAction>(train);
  const auto ev = afford::analyse<R, PoseAction>(train, t);
  afford::IndexOptions io;
  io.query_index = query_index;
  VoteWorkload w{afford::ActionPerceptionDB<R, PoseAction>(train, ev, t, io), {}, {}};
  afford::RandomStream rng(5);
  for (std::size_t i = 0; i < 2000; ++i) {
    const auto& p = ps[db_size + i];
    R r;
    r.T_world_relation.translation() =
        Eigen::Vector3d(rng.uniform(0, 0.2), rng.uniform(0, 0.2), rng.uniform(0, 0.2));
    r.parameters = p.parameters;
    PoseAction a;
    a.T_world_action = r.T_world_relation * p.relative_pose();
    a.template_id = static_cast<int>(p.kind);
    w.relations.push_back(r);
    w.candidates.push_back(a);
  }
  return cache.emplace(key, std::move(w)).first->second;
}

// Alg. 3 on one thread: 2000 candidates × @p particles voting particles.
void run_vote(benchmark::State& state, const VoteWorkload& w, std::size_t particles,
              afford::VoteAggregation aggregation) {
  using R = VoteWorkload::R;
  afford::VotingParams vp;
  vp.threads = 1;
  vp.particles_per_candidate = particles;
  vp.aggregation = aggregation;
  std::size_t voted = 0;
  for (auto _ : state) {
    const auto r = afford::vote<R, PoseAction>(w.db, w.relations, w.candidates, vp);
    voted = 0;
    for (const auto& c : r) voted += c.probability ? 1U : 0U;
    benchmark::DoNotOptimize(r.data());
  }
  state.counters["voted_fraction"] = static_cast<double>(voted) / 2000.0;
  state.counters["candidates_per_s"] =
      benchmark::Counter(2000.0, benchmark::Counter::kIsIterationInvariantRate);
}

// Voting (Alg. 3): 2000 candidates with 16 particles each against a 100k U2β
// database (the query index). Arg: VoteAggregation (0 mean, 1 pooled,
// 2 log_odds).
void BM_Vote(benchmark::State& state) {
  run_vote(state, vote_workload(100000, true), 16,
           static_cast<afford::VoteAggregation>(state.range(0)));
}

// BM_Vote/0 with the database answering from the counting tree (the path
// before the query index; IndexOptions::query_index = false).
void BM_VoteTree(benchmark::State& state) {
  run_vote(state, vote_workload(100000, false), 16, afford::VoteAggregation::mean);
}

// The paper-scale case: 2000 candidates × 48 voting particles against a 300k
// database. Arg: 1 the query index, 0 the counting tree.
void BM_VotePaperScale(benchmark::State& state) {
  run_vote(state, vote_workload(300000, state.range(0) != 0), 48, afford::VoteAggregation::mean);
}

}  // namespace

BENCHMARK(BM_Vote)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_VoteTree)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_VotePaperScale)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_BruteForce, afford::U2Boundary)
    ->Arg(2000)
    ->Arg(5000)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_AnalyseSmall, afford::U2Boundary)
    ->Arg(2000)
    ->Arg(5000)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_AnalyseSmall, afford::U1)->Arg(5000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_Analyse, afford::U2Boundary)
    ->Args({100000, 160, 1})
    ->Args({100000, 160, 2})
    ->Args({400000, 145, 1})
    ->Args({400000, 145, 2})
    ->Args({2000000, 130, 2})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);
BENCHMARK(BM_DatabaseQueryBatch)->Iterations(1)->Unit(benchmark::kSecond);

BENCHMARK_MAIN();
