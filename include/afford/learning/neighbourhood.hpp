// SPDX-License-Identifier: MIT
/// @file
/// Neighbourhood analysis (Alg. 2, eq. 7–9): for every particle ρ_k its
/// support s_k = |A_k| (itself included) and probability P_k = mean E over
/// A_k, where A_k = {ρ_i : same kind, Dist(ρ_i, ρ_k) < t element-wise}.
///
/// Exact: the supports equal brute force to the particle (the predicate is
/// the one of metric.hpp, evaluated on the raw doubles). Fast: only counts and
/// sums are needed, so the index (NeighbourhoodIndex) aggregates them per
/// node: a KD-tree over x, y, z and the relation parameters whose nodes also
/// bound their rotations by a ball (mean quaternion + angular radius); whole
/// nodes are accepted or rejected against a block of queries, and only the
/// undecided leaves are tested pair by pair. Parallel over query blocks,
/// memory O(n), and the result is identical for any thread count (each
/// query's sums are taken in a fixed node order).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <type_traits>
#include <utility>
#include <vector>

#include "afford/core/concepts.hpp"
#include "afford/core/error.hpp"
#include "afford/core/parallel.hpp"
#include "afford/learning/detail/aggregate_tree.hpp"
#include "afford/learning/detail/factored_index.hpp"
#include "afford/learning/metric.hpp"
#include "afford/learning/particle.hpp"
#include "afford/learning/thresholds.hpp"

namespace afford {

/// Tuning of the counting index. The defaults were measured best on the
/// U2β benchmarks (docs/learning.md, docs/benchmarks.md); supports and
/// integral sums never depend on them (see query_index for the rest).
struct IndexOptions {
  /// Most points in a tree leaf.
  std::size_t leaf_size = 16;
  /// Most queries travelling together through the tree.
  std::size_t block_size = 8;
  /// Self-analysis by the symmetric dual-tree walk (each pair tested once)
  /// when every E is an integer (exact int64 sums, so any order gives the same
  /// result); otherwise, or when false, each query block walks the tree.
  bool symmetric = true;
  /// For relations with parameters, answer count() and count_batch()
  /// (database queries, Alg. 3 lines 5–7) by the perception-first index
  /// (detail/factored_index.hpp) instead of the counting tree: faster when
  /// queries have few neighbours, as voting particles do (about 12x the
  /// original counting-tree code on the voting benchmark, docs/benchmarks.md). Its sums follow input order, so an
  /// answer equals brute force over the particles in input order bit for
  /// bit; the tree adds whole-node sums, so a non-integral channel's mean can
  /// differ from it in the last bits (supports and integral E never do).
  /// Costs a second copy of the points; analyse() turns it off (self_counts()
  /// never uses it). Order-1 relations always use the tree.
  bool query_index = true;
  /// Most points in a leaf of the query index's parameter tree (BM_Vote/0,
  /// callgrind: 64, 128, 256 gave 260.8 M, 247.9 M, 242.5 M instructions
  /// and 0.86 M, 0.85 M, 0.82 M mispredicts in its branch model; answers
  /// never depend on it).
  std::size_t query_leaf_size = 256;
};

/// Options of analyse().
struct AnalysisOptions {
  /// Worker threads (0 = all cores). The result does not depend on it.
  unsigned threads = 0;
  IndexOptions index{};
};

/// Counting index over a particle set for fixed thresholds t: answers
/// "how many particles lie within t of this one, and what is the sum of their
/// values" without listing them, for the set itself (Alg. 2), for other
/// particles (the voting scheme, Alg. 3) and, listing them, for the
/// perception part only (direct action proposition).
///
/// Thread-safety: const member functions may be called concurrently.
/// @tparam R relation type, @tparam A action type
/// @tparam V aggregated values per particle: channel 0 is E; V = 2 adds a
///         caller-given channel 1 (the database's P)
template <FeatureRelation R, Action A, std::size_t V = 1>
class NeighbourhoodIndex {
  static_assert(V >= 1, "channel 0 is always E");

 public:
  using particle_type = Particle<R, A>;
  using tree_type = detail::AggregateTree<R, V>;
  static constexpr std::size_t L = tree_type::L;

  NeighbourhoodIndex() = default;

  /// Builds the index. @param particles the reference set (copied into the
  /// index in tree order), @param t thresholds in distance order (validated),
  /// @param extra channel 1 per particle when V == 2 (size must match).
  /// @throws afford::invalid_argument on bad thresholds, a size mismatch or
  /// more than 2^32 − 1 particles.
  NeighbourhoodIndex(std::span<const particle_type> particles, const threshold_vector<R>& t,
                     const IndexOptions& options = {}, std::span<const double> extra = {})
      : thresholds_(t), options_(options) {
    validate_thresholds<R>(t);
    if (particles.size() >= std::numeric_limits<std::uint32_t>::max()) {
      throw invalid_argument("NeighbourhoodIndex: too many particles (limit 2^32 - 1)");
    }
    if constexpr (V >= 2) {
      if (extra.size() != particles.size()) {
        throw invalid_argument("NeighbourhoodIndex: extra channel has " +
                               std::to_string(extra.size()) + " values for " +
                               std::to_string(particles.size()) + " particles");
      }
    }
    search_ = make_search(t, true);
    tree_.build(
        particles.size(),
        [&](std::size_t i, auto& l, auto& q, auto& val, int& kind) {
          fill(particles[i], l, q, kind);
          val[0] = particles[i].evaluation;
          if constexpr (V >= 2) val[1] = extra[i];
        },
        search_.linear, t[3], options_.leaf_size);
    if (options_.query_index) {
      auto get = [&](std::size_t i, auto& l, auto& q, auto& val, int& kind) {
        fill(particles[i], l, q, kind);
        val[0] = particles[i].evaluation;
        if constexpr (V >= 2) val[1] = extra[i];
      };
      if constexpr (R_count > 0) {
        grid_.build(particles.size(), get, search_, options_.query_leaf_size);
      }
    }
  }

  [[nodiscard]] std::size_t size() const { return tree_.size(); }
  [[nodiscard]] const threshold_vector<R>& thresholds() const { return thresholds_; }

  /// Support and probability of every indexed particle within the indexed set
  /// (Alg. 2), in input order. @param channel 0: mean E; 1: mean of channel 1.
  [[nodiscard]] std::vector<Neighbourhood> self_counts(unsigned threads = 0,
                                                       std::size_t channel = 0) const {
    std::vector<Neighbourhood> out(tree_.size());
    if (V == 1 && channel == 0 && options_.symmetric && tree_.integral_values()) {
      std::vector<std::uint32_t> count;
      std::vector<std::int64_t> sum;
      tree_.self_counts_symmetric(search_, threads, count, sum);
      for (std::size_t j = 0; j < count.size(); ++j) {
        out[tree_.order[j]] = make_result(count[j], static_cast<double>(sum[j]));
      }
      return out;
    }
    const std::vector<std::uint32_t> blocks = tree_.blocks(options_.block_size);
    const double margin = tree_.rotation_margin(0.0);
    run_blocks(blocks.size(), threads, [&](std::size_t bi, auto& acc, auto& stack) {
      const auto& nd = tree_.nodes[blocks[bi]];
      tree_.count_block(tree_.block_of(nd), search_, margin, acc, stack);
      for (std::uint32_t j = nd.begin; j < nd.end; ++j) {
        out[tree_.order[j]] = make_result(acc.count[j - nd.begin], acc.sum[j - nd.begin][channel]);
      }
    });
    return out;
  }

  /// Support and probability of one query particle against the indexed set
  /// (Alg. 3 lines 5–7): the indexed particles within t of @p q and of its kind.
  [[nodiscard]] Neighbourhood count(const particle_type& q, std::size_t channel = 0) const {
    std::array<double, L> l{};
    std::array<double, 4> qq{};
    int kind = 0;
    fill(q, l, qq, kind);
    if (uses_query_index()) {
      const particle_type* one = &q;
      return grid_batch(std::span<const particle_type>(one, 1), 1, channel).front();
    }
    typename tree_type::Block blk = single_block(l, qq, kind);
    typename tree_type::Accumulator acc;
    std::vector<std::uint32_t> stack;
    tree_.count_block(blk, search_, tree_.rotation_margin(norm_error(qq)), acc, stack);
    return make_result(acc.count[0], acc.sum[0][channel]);
  }

  /// count() for many queries at once, in input order, parallel and
  /// deterministic (each answer depends on its query alone). With the query
  /// grid, queries are answered in an order that keeps consecutive ones in
  /// nearby cells; otherwise they get their own tree so that nearby queries
  /// travel together through the counting tree.
  [[nodiscard]] std::vector<Neighbourhood> count_batch(std::span<const particle_type> queries,
                                                       unsigned threads = 0,
                                                       std::size_t channel = 0) const {
    if (uses_query_index()) return grid_batch(queries, threads, channel);
    detail::AggregateTree<R, 1> qt;
    qt.build(
        queries.size(),
        [&](std::size_t i, auto& l, auto& q, auto& val, int& kind) {
          fill(queries[i], l, q, kind);
          val[0] = 0.0;
        },
        search_.linear, thresholds_[3], options_.leaf_size);
    std::vector<Neighbourhood> out(queries.size());
    const std::vector<std::uint32_t> blocks = qt.blocks(options_.block_size);
    const double margin = tree_.rotation_margin(qt.quat_norm_error);
    run_blocks(blocks.size(), threads, [&](std::size_t bi, auto& acc, auto& stack) {
      const auto& nd = qt.nodes[blocks[bi]];
      tree_.count_block(qt.block_of(nd), search_, margin, acc, stack);
      for (std::uint32_t j = nd.begin; j < nd.end; ++j) {
        out[qt.order[j]] = make_result(acc.count[j - nd.begin], acc.sum[j - nd.begin][channel]);
      }
    });
    return out;
  }

  /// Calls fn(index) for every indexed particle (index in input order) whose
  /// perception parameters are within @p t of @p parameters (the parameter
  /// components of t only; position, rotation and kind are ignored). Visits
  /// in tree order (deterministic).
  template <class Fn>
  void for_each_perception_match(const typename particle_type::parameter_vector& parameters,
                                 const threshold_vector<R>& t, Fn&& fn) const {
    validate_thresholds<R>(t);
    detail::SearchThresholds<L> s = make_search(t, false);
    const double inf = std::numeric_limits<double>::infinity();
    s.linear[0] = s.linear[1] = s.linear[2] = inf;
    s.set_rotation(inf);
    std::array<double, L> l{};
    for (std::size_t j = 0; j < R_count; ++j) l[3 + j] = parameters[static_cast<Eigen::Index>(j)];
    const std::array<double, 4> q{1.0, 0.0, 0.0, 0.0};
    const typename tree_type::Block blk = single_block(l, q, 0);
    tree_.for_each_within(blk, s, tree_.rotation_margin(0.0),
                          [&](std::uint32_t pos) { fn(tree_.order[pos]); });
  }

 private:
  static constexpr std::size_t R_count = relation_traits<R>::parameter_count;

  threshold_vector<R> thresholds_ = threshold_vector<R>::Ones();  ///< t, distance order
  IndexOptions options_{};
  detail::SearchThresholds<L> search_{};  ///< t in the tree's order (x, y, z, params | rot)
  tree_type tree_{};                      ///< the particles in tree order
  /// The query index (relations with parameters only; an order-1 relation's
  /// queries have many neighbours, where the tree's whole-node acceptance pays).
  struct NoQueryIndex {};
  using grid_type = std::conditional_t<(R_count > 0), detail::FactoredIndex<R, V>, NoQueryIndex>;
  grid_type grid_{};  ///< the particles again, for queries (when uses_query_index())

  [[nodiscard]] bool uses_query_index() const { return R_count > 0 && options_.query_index; }

  /// count_batch() by the query index.
  std::vector<Neighbourhood> grid_batch(std::span<const particle_type> queries, unsigned threads,
                                        std::size_t channel) const {
    if constexpr (R_count > 0) {
      return factored_batch(queries, threads, channel);
    } else {
      return {};
    }
  }

  /// Groups of bitwise-equal parameters, each group's perception search
  /// done once; groups answered in parallel chunks (each answer depends on
  /// its query alone).
  std::vector<Neighbourhood> factored_batch(std::span<const particle_type> queries,
                                            unsigned threads, std::size_t channel) const {
    using Query = typename grid_type::Query;
    const std::size_t n = queries.size();
    std::vector<Query> qs;  // filled one by one (no zeroing of n queries first)
    qs.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      Query q;
      fill(queries[i], q.lin, q.quat, q.kind);
      qs.push_back(q);
    }
    const detail::ParameterGroups groups =
        detail::group_by_parameters<L, Query>(std::span<const Query>(qs));
    std::vector<Neighbourhood> out(n);
    // Groups in the order of the leaves they descend to (ties by group).
    std::vector<std::pair<std::uint32_t, std::uint32_t>> by_leaf(groups.size());
    for (std::size_t g = 0; g < groups.size(); ++g) {
      by_leaf[g] = {grid_.locality_key(qs[groups.members[groups.first[g]]].lin),
                    static_cast<std::uint32_t>(g)};
    }
    std::sort(by_leaf.begin(), by_leaf.end());
    const std::size_t chunk = 64;
    parallel_for(
        (groups.size() + chunk - 1) / chunk,
        [&](std::size_t ci) {
          typename grid_type::Scratch scratch;
          std::vector<const Query*> group;
          std::vector<typename grid_type::Answer> answers;
          for (std::size_t gk = ci * chunk; gk < std::min(groups.size(), (ci + 1) * chunk); ++gk) {
            const std::size_t g = by_leaf[gk].second;
            const std::span<const std::uint32_t> members(groups.members.data() + groups.first[g],
                                                         groups.first[g + 1] - groups.first[g]);
            group.clear();
            for (const std::uint32_t k : members) group.push_back(&qs[k]);
            answers.resize(group.size());
            grid_.answer_group(group, answers, scratch);
            for (std::size_t k = 0; k < group.size(); ++k) {
              out[members[k]] = make_result(answers[k].count, answers[k].sum[channel]);
            }
          }
        },
        resolve_threads(threads), 1);
    return out;
  }

  /// Rearranges t (distance order) into the tree's linear order plus rotation.
  static detail::SearchThresholds<L> make_search(const threshold_vector<R>& t, bool match_kind) {
    detail::SearchThresholds<L> s;
    for (std::size_t d = 0; d < 3; ++d) s.linear[d] = t[static_cast<Eigen::Index>(d)];
    for (std::size_t j = 0; j < R_count; ++j) {
      s.linear[3 + j] = t[static_cast<Eigen::Index>(4 + j)];
    }
    s.set_rotation(t[3]);
    s.match_kind = match_kind;
    return s;
  }

  /// A particle's tree coordinates: x, y, z, parameters; raw quaternion; kind.
  static void fill(const particle_type& p, std::array<double, L>& l, std::array<double, 4>& q,
                   int& kind) {
    l[0] = p.position.x();
    l[1] = p.position.y();
    l[2] = p.position.z();
    for (std::size_t j = 0; j < R_count; ++j) l[3 + j] = p.parameters[static_cast<Eigen::Index>(j)];
    q = {p.rotation.w(), p.rotation.x(), p.rotation.y(), p.rotation.z()};
    kind = p.kind;
  }

  /// | |q| − 1 |, which widens the rotation bounds (see rotation_margin()).
  static double norm_error(const std::array<double, 4>& q) {
    return std::fabs(std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]) - 1.0);
  }

  /// A block of one query; @p l and @p q must outlive it.
  static typename tree_type::Block single_block(const std::array<double, L>& l,
                                                const std::array<double, 4>& q, int kind) {
    typename tree_type::Block blk;
    blk.count = 1;
    for (std::size_t d = 0; d < L; ++d) blk.lin[d] = &l[d];
    for (std::size_t c = 0; c < 4; ++c) blk.quat[c] = &q[c];
    blk.lo = l;
    blk.hi = l;
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (std::size_t c = 0; c < 4; ++c) blk.qmean[c] = n > 0.0 ? q[c] / n : (c == 0 ? 1.0 : 0.0);
    blk.qradius = n > 0.0 ? 1e-7 : pi;
    blk.kind = kind;
    return blk;
  }

  /// (s, P) from a count and a sum; P is NaN for s = 0.
  static Neighbourhood make_result(std::uint32_t count, double sum) {
    Neighbourhood r;
    r.support = count;
    r.probability =
        count > 0 ? sum / static_cast<double>(count) : std::numeric_limits<double>::quiet_NaN();
    return r;
  }

  /// Runs fn(block, accumulator, stack) over all blocks, in parallel chunks;
  /// a block's result depends on the block alone (deterministic).
  template <class Fn>
  void run_blocks(std::size_t nblocks, unsigned threads, Fn&& fn) const {
    const unsigned t = resolve_threads(threads);
    // One accumulator and stack per worker slot; blocks are handed out in
    // chunks, each block's result depends on the block alone.
    const std::size_t chunk = 64;
    const std::size_t nchunks = (nblocks + chunk - 1) / chunk;
    parallel_for(
        nchunks,
        [&](std::size_t ci) {
          typename tree_type::Accumulator acc;
          std::vector<std::uint32_t> stack;
          stack.reserve(256);
          const std::size_t b0 = ci * chunk;
          const std::size_t b1 = std::min(nblocks, b0 + chunk);
          for (std::size_t bi = b0; bi < b1; ++bi) fn(bi, acc, stack);
        },
        t, 1);
  }
};

/// Alg. 2 with given thresholds: support and probability of every particle
/// within @p particles, in input order.
/// @throws afford::invalid_argument on bad thresholds.
template <FeatureRelation R, Action A>
std::vector<Neighbourhood> analyse(std::span<const Particle<R, A>> particles,
                                   const threshold_vector<R>& t,
                                   const AnalysisOptions& options = {}) {
  IndexOptions io = options.index;
  io.query_index = false;  // self_counts() walks the tree
  const NeighbourhoodIndex<R, A> index(particles, t, io);
  return index.self_counts(options.threads);
}

/// Result of analyse() with a threshold policy.
template <FeatureRelation R>
struct AnalysisResult {
  threshold_vector<R> thresholds;             ///< t used (the policy's answer)
  std::vector<Neighbourhood> neighbourhoods;  ///< per particle, input order
};

/// Alg. 2 with thresholds from a policy (line 1: t = Compute threshold).
template <FeatureRelation R, Action A, class Policy>
  requires ThresholdPolicy<Policy, R, A> AnalysisResult<R> analyse(
      std::span<const Particle<R, A>> particles, const Policy& policy,
      const AnalysisOptions& options = {}) {
    AnalysisResult<R> r;
    r.thresholds = policy.template thresholds<R, A>(particles);
    r.neighbourhoods = analyse<R, A>(particles, r.thresholds, options);
    return r;
  }

/// The O(n²) oracle: the same predicate, pair by pair (parallel over queries).
/// For tests and small sets.
template <FeatureRelation R, Action A>
std::vector<Neighbourhood> analyse_brute_force(std::span<const Particle<R, A>> particles,
                                               const threshold_vector<R>& t, unsigned threads = 0) {
  validate_thresholds<R>(t);
  std::vector<Neighbourhood> out(particles.size());
  parallel_for(
      particles.size(),
      [&](std::size_t k) {
        std::uint32_t s = 0;
        double e = 0.0;
        for (const auto& p : particles) {
          if (ParticleMetric<R>::neighbours(p, particles[k], t)) {
            ++s;
            e += p.evaluation;
          }
        }
        out[k].support = s;
        out[k].probability =
            s > 0 ? e / static_cast<double>(s) : std::numeric_limits<double>::quiet_NaN();
      },
      threads, 64);
  return out;
}

}  // namespace afford
