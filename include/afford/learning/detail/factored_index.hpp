// SPDX-License-Identifier: MIT
/// @file
/// Internal: the query index behind database queries (Alg. 3 lines 5–7) for
/// relations with parameters. Eq. 7 is a conjunction, so it is decided in
/// two factors: the perception part first, by a KD-tree over the K relation
/// parameters alone (few dimensions, so it prunes well), which yields the DB
/// points whose ρP matches; then the action part (x, y, z, rotation, kind) of
/// every query against those few points, scanned in SoA. Voting particles of
/// one relation share their ρP (Alg. 3 combines each relation with several
/// candidates), so a batch groups queries by bitwise-equal parameters and
/// does the perception search once per group. Hits are summed in original
/// index order, so an answer equals brute force in input order bit for bit.
/// No stability promise.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <utility>
#include <vector>

#include "afford/core/angles.hpp"
#include "afford/core/concepts.hpp"
#include "afford/learning/detail/aggregate_tree.hpp"

namespace afford::detail {

/// Perception-first index over points of relation R (K ≥ 1 parameters) with
/// V summed values per point.
template <FeatureRelation R, std::size_t V>
class FactoredIndex {
 public:
  static constexpr std::size_t K = relation_traits<R>::parameter_count;
  static constexpr std::size_t L = 3 + K;  ///< linear dims: x, y, z, parameters
  static_assert(K >= 1, "the factored index needs relation parameters");

  static constexpr bool wrapped_parameter(std::size_t j) {
    return relation_traits<R>::parameter_kinds[j] == ParameterKind::azimuth;
  }

  /// One query: linear coordinates (x, y, z, parameters), raw quaternion, kind.
  struct Query {
    std::array<double, L> lin{};
    std::array<double, 4> quat{};
    int kind = 0;
  };

  /// A query's answer: the count and the sums of the values of its hits.
  struct Answer {
    std::uint32_t count = 0;
    std::array<double, V> sum{};
  };

  /// Per-thread scratch: the perception matches of a group and the hits.
  struct Scratch {
    std::vector<std::uint32_t> match;         ///< tree positions of the perception matches
    std::vector<std::uint32_t> bucket;        ///< bucket of each match
    std::array<std::vector<double>, 7> pose;  ///< x y z qw qx qy qz, by bucket
    std::vector<std::uint32_t> position;      ///< tree position, by bucket
    std::vector<std::uint32_t> start;         ///< first entry of each bucket (+ end)
    std::array<std::size_t, 2> buckets{};     ///< x and y buckets per kind
    std::array<double, 2> lo{};               ///< lowest x and y of the matches
    std::vector<std::uint32_t> hits;          ///< tree positions of one query's hits
    std::vector<std::uint32_t> stack;         ///< tree walk
  };

  /// Builds the index. @p get(i, lin_out, quat_out, values_out, kind_out)
  /// fills point i; @p t the thresholds; @p leaf_size most points per leaf.
  template <class Get>
  void build(std::size_t n, Get&& get, const SearchThresholds<L>& t, std::size_t leaf_size) {
    t_ = t;
    for (std::size_t d = 0; d < 2; ++d) {
      inv_w_[d] = t.linear[d] > 0.0 && std::isfinite(t.linear[d])
                      ? 1.0 / (width_factor * t.linear[d])
                      : 0.0;
    }
    leaf_ = std::max<std::size_t>(leaf_size, 1);
    for (auto& v : par_) v.assign(n, 0.0);
    pose_.assign(n, PoseRecord{});
    {
      std::array<double, L> l{};
      std::array<double, 4> q{};
      std::array<double, V> val{};
      for (std::size_t i = 0; i < n; ++i) {
        get(i, l, q, val, pose_[i].kind);
        for (std::size_t j = 0; j < K; ++j) par_[j][i] = l[3 + j];
        for (std::size_t d = 0; d < 3; ++d) pose_[i].c[d] = l[d];
        for (std::size_t c = 0; c < 4; ++c) pose_[i].c[3 + c] = q[c];
        pose_[i].value = val;
        pose_[i].order = static_cast<std::uint32_t>(i);
      }
    }
    // The tree: the counting tree's splits (gap-seeking, see
    // AggregateTree::choose_split) over the parameters alone.
    AggregateTree<R, 1> shape;
    std::array<double, L> scale{};
    for (std::size_t j = 0; j < K; ++j) scale[3 + j] = t.linear[3 + j];
    shape.build(
        n,
        [&](std::size_t i, auto& l, auto& q, auto& val, int& kind) {
          for (std::size_t j = 0; j < K; ++j) l[3 + j] = par_[j][i];
          q = {1.0, 0.0, 0.0, 0.0};
          val[0] = 0.0;
          kind = 0;
        },
        scale, std::numeric_limits<double>::infinity(), leaf_);
    nodes_.resize(shape.nodes.size());
    for (std::size_t k = 0; k < shape.nodes.size(); ++k) {
      const auto& sn = shape.nodes[k];
      Node& nd = nodes_[k];
      for (std::size_t j = 0; j < K; ++j) {
        nd.lo[j] = sn.lo[3 + j];
        nd.hi[j] = sn.hi[3 + j];
      }
      nd.begin = sn.begin;
      nd.end = sn.end;
      nd.left = sn.left;
      nd.right = sn.right;
    }
    apply(shape.order);
    kinds_.clear();
    for (const PoseRecord& r : pose_) kinds_.push_back(r.kind);
    std::sort(kinds_.begin(), kinds_.end());
    kinds_.erase(std::unique(kinds_.begin(), kinds_.end()), kinds_.end());
    for (PoseRecord& r : pose_) {
      r.slot = static_cast<std::uint32_t>(std::lower_bound(kinds_.begin(), kinds_.end(), r.kind) -
                                          kinds_.begin());
    }
  }

  [[nodiscard]] std::size_t size() const { return pose_.size(); }

  /// The leaf a parameter vector descends to (the child nearer in
  /// thresholds at each step): groups answered in this order read
  /// overlapping leaves one after another (cache reuse).
  [[nodiscard]] std::uint32_t locality_key(const std::array<double, L>& lin) const {
    std::uint32_t ni = 0;
    if (nodes_.empty()) return 0;
    while (nodes_[ni].left != 0) {
      const Node& nd = nodes_[ni];
      ni = gap_sum(lin, nodes_[nd.left]) <= gap_sum(lin, nodes_[nd.right]) ? nd.left : nd.right;
    }
    return ni;
  }

  /// Answers queries @p group (all with the same parameters) into @p out
  /// (same order): the DB points within thresholds of each, exactly as
  /// ParticleMetric::neighbours decides, values summed in original order.
  void answer_group(std::span<const Query* const> group, std::span<Answer> out, Scratch& s) const {
    for (Answer& a : out) a = Answer{};
    if (group.empty() || nodes_.empty()) return;
    perception_matches(group.front()->lin, s);
    gather(s);
    for (std::size_t g = 0; g < group.size(); ++g) answer_one(*group[g], s, out[g]);
  }

 private:
  struct Node {
    std::array<double, K> lo{};
    std::array<double, K> hi{};
    std::uint32_t begin = 0;
    std::uint32_t end = 0;
    std::uint32_t left = 0;  ///< 0: leaf (node 0 is the root, never a child)
    std::uint32_t right = 0;
  };

  SearchThresholds<L> t_{};
  /// 1 / (1.01·t) for x and y; 0 when t is not finite and positive.
  std::array<double, 2> inv_w_{};
  std::size_t leaf_ = 32;
  std::array<std::vector<double>, K> par_;
  /// The action part of a point in its first cache line (x y z qw qx qy qz,
  /// kind, original index), its values in the next: the gather reads one
  /// line per match, a hit one more.
  struct alignas(64) PoseRecord {
    std::array<double, 7> c{};
    int kind = 0;
    std::uint32_t order = 0;
    std::array<double, V> value{};
    std::uint32_t slot = 0;  ///< index of kind in kinds_
  };
  std::vector<int> kinds_;  ///< the distinct kinds, sorted
  std::vector<PoseRecord> pose_;
  std::vector<Node> nodes_;  ///< node 0 is the root

  /// Σ_j gap_j / t_j between @p lin's parameters and node @p nd's box.
  [[nodiscard]] double gap_sum(const std::array<double, L>& lin, const Node& nd) const {
    double g = 0.0;
    for_each_parameter([&](auto jc) {
      constexpr std::size_t j = decltype(jc)::value;
      g += gap_lower<j>(lin[3 + j], nd.lo[j], nd.hi[j]) / t_.linear[3 + j];
    });
    return g;
  }

  /// Reorders the point arrays so that position i holds original point perm[i].
  void apply(const std::vector<std::uint32_t>& perm) {
    const std::size_t n = perm.size();
    std::vector<double> tmp(n);
    auto move = [&](std::vector<double>& v) {
      for (std::size_t i = 0; i < n; ++i) tmp[i] = v[perm[i]];
      v.swap(tmp);
    };
    for (auto& v : par_) move(v);
    std::vector<PoseRecord> p(n);
    for (std::size_t i = 0; i < n; ++i) p[i] = pose_[perm[i]];
    pose_.swap(p);
  }

  /// Lower bound of the computed component distance between @p p and any
  /// coordinate in [lo, hi] (rounding is monotone, so the bound is attained
  /// at an end or is 0; an azimuth's wrapped distance is least at an end).
  template <std::size_t J>
  [[nodiscard]] double gap_lower(double p, double lo, double hi) const {
    const double dmin = std::max(0.0, std::max(lo - p, p - hi));
    if constexpr (wrapped_parameter(J)) {
      const double dmax = std::max(hi - p, p - lo);
      return std::min(std::fmin(dmin, two_pi - dmin), std::fmin(dmax, two_pi - dmax));
    } else {
      return dmin;
    }
  }

  /// Upper bound of the computed component distance between @p p and any
  /// coordinate in [lo, hi] (the caller adds a margin for the rounding of
  /// 2π − d near π).
  template <std::size_t J>
  [[nodiscard]] double gap_upper(double p, double lo, double hi) const {
    const double dmax = std::max(hi - p, p - lo);
    if constexpr (wrapped_parameter(J)) {
      const double dmin = std::max(0.0, std::max(lo - p, p - hi));
      return dmax <= pi ? dmax : (dmin >= pi ? two_pi - dmin : pi);
    } else {
      return dmax;
    }
  }

  /// The component test of parameter J as the reference evaluates it.
  template <std::size_t J>
  [[nodiscard]] bool parameter_within(double a, double p) const {
    const double dd = std::fabs(a - p);
    if constexpr (wrapped_parameter(J)) {
      return static_cast<bool>(static_cast<unsigned>(dd < t_.linear[3 + J]) |
                               static_cast<unsigned>(two_pi - dd < t_.linear[3 + J]));
    } else {
      return dd < t_.linear[3 + J];
    }
  }

  /// Tree positions whose parameters are within thresholds of @p lin's, in
  /// tree order, into s.match.
  void perception_matches(const std::array<double, L>& lin, Scratch& s) const {
    std::array<double, K> p{};
    for (std::size_t j = 0; j < K; ++j) p[j] = lin[3 + j];
    s.match.clear();
    s.stack.clear();
    s.stack.push_back(0);
    while (!s.stack.empty()) {
      const Node& nd = nodes_[s.stack.back()];
      s.stack.pop_back();
      bool out = false;
      bool all_in = true;
      for_each_parameter([&](auto jc) {
        constexpr std::size_t j = decltype(jc)::value;
        out = out || !(gap_lower<j>(p[j], nd.lo[j], nd.hi[j]) < t_.linear[3 + j]);
        all_in = all_in && gap_upper<j>(p[j], nd.lo[j], nd.hi[j]) + 1e-9 < t_.linear[3 + j];
      });
      if (out) continue;
      if (all_in) {
        for (std::uint32_t i = nd.begin; i < nd.end; ++i) s.match.push_back(i);
        continue;
      }
      if (nd.left != 0) {
        s.stack.push_back(nd.right);
        s.stack.push_back(nd.left);
        continue;
      }
      // Branch-free: about a third of the tested points match.
      std::size_t m = s.match.size();
      s.match.resize(m + (nd.end - nd.begin));
      for (std::uint32_t i = nd.begin; i < nd.end; ++i) {
        unsigned ok = 1U;
        for_each_parameter([&](auto jc) {
          constexpr std::size_t j = decltype(jc)::value;
          ok &= static_cast<unsigned>(parameter_within<j>(par_[j][i], p[j]));
        });
        s.match[m] = i;
        m += ok;
      }
      s.match.resize(m);
    }
  }

  /// Slack of the buckets, in buckets: a neighbour's bucket coordinate
  /// differs from the query's by < 1/1.01 plus rounding (< 1e-12 buckets:
  /// at most 64 buckets), so by < reach.
  static constexpr double width_factor = 1.01;
  static constexpr double reach = 0.995;

  /// Buckets along x (d = 0) or y (d = 1) for coordinates in [lo, hi].
  [[nodiscard]] std::size_t bucket_count(std::size_t d, double lo, double hi) const {
    const double span = (hi - lo) * inv_w_[d];
    return span >= 1.0 && span < 64.0 ? static_cast<std::size_t>(span) + 1 : 1;
  }

  /// Bucket of coordinate @p x along d (clamped).
  [[nodiscard]] std::size_t bucket_of(const Scratch& s, std::size_t d, double x) const {
    if (s.buckets[d] == 1) return 0;
    return std::min(s.buckets[d] - 1,
                    static_cast<std::size_t>(std::max(0.0, (x - s.lo[d]) * inv_w_[d])));
  }

  /// Buckets [b0, b1] along d that can hold a neighbour of @p x; false if none.
  [[nodiscard]] bool bucket_range(const Scratch& s, std::size_t d, double x, std::size_t& b0,
                                  std::size_t& b1) const {
    b0 = 0;
    b1 = 0;
    if (s.buckets[d] == 1) return true;
    const double c = (x - s.lo[d]) * inv_w_[d];
    const auto top = static_cast<double>(s.buckets[d]);
    if (!(c > -reach) || !(c < top + reach)) return false;
    b0 = static_cast<std::size_t>(std::max(0.0, c - reach));
    b1 = static_cast<std::size_t>(std::min(top - 1.0, c + reach));
    return true;
  }

  /// Copies the action part of the matches into s (SoA), bucketed by kind,
  /// then by y, then by x, in buckets 1.01·t wide, so a query reads ≤ 3
  /// contiguous runs (≤ 3 x buckets each) of its kind that can hold a neighbour.
  void gather(Scratch& s) const {
    const std::size_t m = s.match.size();
    std::array<double, 2> lo{std::numeric_limits<double>::infinity(),
                             std::numeric_limits<double>::infinity()};
    std::array<double, 2> hi{-lo[0], -lo[1]};
    for (const std::uint32_t i : s.match) {
      for (std::size_t d = 0; d < 2; ++d) {
        lo[d] = std::min(lo[d], pose_[i].c[d]);
        hi[d] = std::max(hi[d], pose_[i].c[d]);
      }
    }
    for (std::size_t d = 0; d < 2; ++d) {
      s.buckets[d] = bucket_count(d, lo[d], hi[d]);
      s.lo[d] = lo[d];
    }
    const std::size_t per_kind = s.buckets[0] * s.buckets[1];
    s.start.assign(kinds_.size() * per_kind + 1, 0);
    s.bucket.resize(m);
    for (std::size_t k = 0; k < m; ++k) {
      const PoseRecord& r = pose_[s.match[k]];
      const std::size_t b =
          r.slot * per_kind + bucket_of(s, 1, r.c[1]) * s.buckets[0] + bucket_of(s, 0, r.c[0]);
      s.bucket[k] = static_cast<std::uint32_t>(b);
      ++s.start[b + 1];
    }
    for (std::size_t c = 0; c + 1 < s.start.size(); ++c) s.start[c + 1] += s.start[c];
    for (auto& v : s.pose) v.resize(m);
    s.position.resize(m);
    s.hits.assign(s.start.begin(), s.start.end() - 1);  // next free slot per bucket
    for (std::size_t k = 0; k < m; ++k) {
      const std::uint32_t i = s.match[k];
      const std::uint32_t at = s.hits[s.bucket[k]]++;
      for (std::size_t c = 0; c < 7; ++c) s.pose[c][at] = pose_[i].c[c];
      s.position[at] = i;
    }
  }

  /// The action part of eq. 7 for one query against the gathered matches.
  void answer_one(const Query& q, Scratch& s, Answer& a) const {
    const auto kit = std::lower_bound(kinds_.begin(), kinds_.end(), q.kind);
    if (kit == kinds_.end() || *kit != q.kind) return;
    const auto ks = static_cast<std::size_t>(kit - kinds_.begin());
    std::array<std::size_t, 2> b0{};
    std::array<std::size_t, 2> b1{};
    for (std::size_t d = 0; d < 2; ++d) {
      if (!bucket_range(s, d, q.lin[d], b0[d], b1[d])) return;
    }
    s.hits.clear();
    const std::size_t per_kind = s.buckets[0] * s.buckets[1];
    for (std::size_t yb = b0[1]; yb <= b1[1]; ++yb) {
      const std::size_t row = ks * per_kind + yb * s.buckets[0];
      test_run(q, s, s.start[row + b0[0]], s.start[row + b1[0] + 1]);
    }
    a.count = static_cast<std::uint32_t>(s.hits.size());
    if (s.hits.size() > 1) {
      std::sort(s.hits.begin(), s.hits.end(),
                [&](std::uint32_t x, std::uint32_t y) { return pose_[x].order < pose_[y].order; });
    }
    for (const std::uint32_t h : s.hits) {
      for (std::size_t v = 0; v < V; ++v) a.sum[v] += pose_[h].value[v];
    }
  }

  /// The exact action part of eq. 7 for gathered matches [first, last).
  void test_run(const Query& q, Scratch& s, std::uint32_t first, std::uint32_t last) const {
    const double* px = s.pose[0].data();
    const double* py = s.pose[1].data();
    const double* pz = s.pose[2].data();
    const double tx = t_.linear[0];
    const double ty = t_.linear[1];
    const double tz = t_.linear[2];
    for (std::uint32_t k = first; k < last; ++k) {
      const unsigned ok = static_cast<unsigned>(std::fabs(px[k] - q.lin[0]) < tx) &
                          static_cast<unsigned>(std::fabs(py[k] - q.lin[1]) < ty) &
                          static_cast<unsigned>(std::fabs(pz[k] - q.lin[2]) < tz);
      if (ok == 0U) continue;
      if (t_.rotation <= pi) {
        const double dot = s.pose[3][k] * q.quat[0] + s.pose[4][k] * q.quat[1] +
                           s.pose[5][k] * q.quat[2] + s.pose[6][k] * q.quat[3];
        const double ad = std::fabs(dot);
        if (!(ad > t_.cos_in) && (ad < t_.cos_out || !rotation_within(dot, t_.rotation))) continue;
      }
      s.hits.push_back(s.position[k]);
    }
  }

  template <class F, std::size_t... J>
  static void for_each_parameter_impl(F&& f, std::index_sequence<J...> /*unused*/) {
    (f(std::integral_constant<std::size_t, J>{}), ...);
  }
  template <class F>
  static void for_each_parameter(F&& f) {
    for_each_parameter_impl(f, std::make_index_sequence<K>{});
  }
};

/// Orders queries so that those with bitwise-equal parameters are adjacent:
/// by a 64-bit hash of the parameters' bits, ties by index (one sort of
/// integer pairs). A collision can interleave two parameter vectors and so
/// split a group; that costs a repeated perception search, never an answer
/// (each answer depends on its query alone).
template <std::size_t L, class Query>
std::vector<std::uint32_t> group_by_parameters(std::span<const Query> queries) {
  std::vector<std::pair<std::uint64_t, std::uint32_t>> key(queries.size());
  for (std::size_t i = 0; i < queries.size(); ++i) {
    std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a offset, mixed per word
    for (std::size_t d = 3; d < L; ++d) {
      h ^= std::bit_cast<std::uint64_t>(queries[i].lin[d]);
      h *= 0x100000001b3ULL;
      h ^= h >> 29U;
    }
    key[i] = {h, static_cast<std::uint32_t>(i)};
  }
  std::sort(key.begin(), key.end());
  std::vector<std::uint32_t> idx(queries.size());
  for (std::size_t i = 0; i < key.size(); ++i) idx[i] = key[i].second;
  return idx;
}

}  // namespace afford::detail
