// SPDX-License-Identifier: MIT
/// @file
/// Internal: the counting index behind the neighbourhood analysis. A KD-tree
/// over the linear dimensions (x, y, z and the relation parameters, azimuths
/// raw in (−π, π]) whose nodes also carry a rotation ball (a mean unit
/// quaternion and an angular radius) and per-node sums of the aggregated
/// values (E, and P for databases). Queries travel in blocks (one leaf of
/// queries at a time, or a single query); a reference node is pruned when
/// the block's and node's bounds prove no pair can be neighbours, accepted
/// whole when they prove every pair is, and only otherwise opened; in leaves
/// the exact predicate is evaluated on the raw doubles. No stability promise.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numeric>
#include <type_traits>
#include <utility>
#include <vector>

#include "afford/core/angles.hpp"
#include "afford/core/concepts.hpp"
#include "afford/core/parallel.hpp"
#include "afford/core/rotation.hpp"

namespace afford::detail {

/// Thresholds prepared for one search: linear components, the rotation
/// threshold and the cosines that decide most rotation tests without acos.
template <std::size_t L>
struct SearchThresholds {
  std::array<double, L> linear{};
  double rotation = 0.0;
  /// |dot| > cos_in  ⇒ θ < t for sure; |dot| < cos_out ⇒ θ ≥ t for sure.
  double cos_in = -1.0;
  double cos_out = -2.0;
  bool match_kind = true;

  void set_rotation(double t) {
    rotation = t;
    if (t > pi) {  // θ ≤ π < t: every pair passes
      cos_in = -1.0;
      cos_out = -2.0;
    } else {
      const double c = std::cos(0.5 * t);
      cos_in = c + 1e-9;
      cos_out = c - 1e-9;
    }
  }
};

/// The exact rotation predicate of eq. 12 on raw quaternion components,
/// the reference expression and evaluation order.
inline bool rotation_within(double dot, double t) { return rotation_distance_from_dot(dot) < t; }

/// Angle bound between two unit quaternions from |⟨a, b⟩| (accurate to ~1e-7
/// near 0, which the callers' margins absorb).
inline double ball_angle(double abs_dot) { return 2.0 * std::acos(std::fmin(1.0, abs_dot)); }

/// A block of queries: points in SoA (borrowed, not owned) plus their
/// bounds. @tparam L linear dimensions.
template <std::size_t L>
struct QueryBlock {
  std::size_t count = 0;
  std::array<const double*, L> lin{};
  std::array<const double*, 4> quat{};
  std::array<double, L> lo{};
  std::array<double, L> hi{};
  std::array<double, 4> qmean{1.0, 0.0, 0.0, 0.0};
  double qradius = 0.0;
  int kind = 0;
};

/// Counting KD-tree. @tparam R relation type (gives the parameter kinds),
/// @tparam V number of aggregated values per point (1: E; 2: E and P).
template <FeatureRelation R, std::size_t V>
class AggregateTree {
 public:
  static constexpr std::size_t K = relation_traits<R>::parameter_count;
  static constexpr std::size_t L = 3 + K;  ///< linear dims: x, y, z, parameters

  static constexpr bool wrapped(std::size_t d) {
    return d >= 3 && relation_traits<R>::parameter_kinds[d - 3] == ParameterKind::azimuth;
  }

  struct Node {
    std::array<double, L> lo{};
    std::array<double, L> hi{};
    std::array<double, 4> qmean{1.0, 0.0, 0.0, 0.0};  ///< unit, w x y z
    double qradius = 0.0;                             ///< max angle point→qmean (bound)
    double half_cos = 1.0;                            ///< cos(qradius / 2)
    double half_sin = 0.0;                            ///< sin(qradius / 2)
    std::array<double, V> sum{};
    std::uint32_t begin = 0;
    std::uint32_t end = 0;
    std::uint32_t left = 0;  ///< 0: leaf (node 0 is a root, never a child)
    std::uint32_t right = 0;
    int kind = 0;
  };

  /// Points in tree order (structure of arrays).
  std::array<std::vector<double>, L> lin;
  std::array<std::vector<double>, 4> quat;  ///< raw w, x, y, z
  std::array<std::vector<double>, V> value;
  std::vector<int> kinds;
  std::vector<std::uint32_t> order;  ///< tree position → original index
  std::vector<Node> nodes;
  std::vector<std::pair<int, std::uint32_t>> roots;  ///< (kind, root node), sorted by kind
  /// Largest | |q| − 1 | over the points: widens the rotation bounds.
  double quat_norm_error = 0.0;

  /// Builds the tree. @p get(i, lin_out, quat_out, values_out, kind_out) fills
  /// point i. @p scale: per linear dim a threshold used to normalise spreads
  /// when choosing split dims (and the rotation threshold).
  template <class Get>
  void build(std::size_t n, Get&& get, const std::array<double, L>& scale, double rotation_scale,
             std::size_t leaf_size) {
    leaf_ = std::max<std::size_t>(leaf_size, 1);
    for (auto& v : lin) v.resize(n);
    for (auto& v : quat) v.resize(n);
    for (auto& v : value) v.resize(n);
    kinds.resize(n);
    order.resize(n);
    {
      std::array<double, L> l{};
      std::array<double, 4> q{};
      std::array<double, V> val{};
      int kd = 0;
      for (std::size_t i = 0; i < n; ++i) {
        get(i, l, q, val, kd);
        for (std::size_t d = 0; d < L; ++d) lin[d][i] = l[d];
        for (std::size_t c = 0; c < 4; ++c) quat[c][i] = q[c];
        for (std::size_t c = 0; c < V; ++c) value[c][i] = val[c];
        kinds[i] = kd;
        const double nrm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        quat_norm_error = std::max(quat_norm_error, std::fabs(nrm - 1.0));
      }
    }
    for (std::size_t d = 0; d < L; ++d) inv_scale_[d] = spread_weight(scale[d]);
    inv_rot_scale_ = rotation_scale > pi ? 0.0 : spread_weight(rotation_scale);
    // Sort by kind (stable), then one subtree per kind.
    std::iota(order.begin(), order.end(), 0U);
    std::vector<std::uint32_t> perm(n);
    std::iota(perm.begin(), perm.end(), 0U);
    std::stable_sort(perm.begin(), perm.end(),
                     [&](std::uint32_t a, std::uint32_t b) { return kinds[a] < kinds[b]; });
    permute(perm);
    nodes.clear();
    roots.clear();
    if (n == 0) return;
    nodes.reserve(4 * (n / leaf_ + 1) + 4 * 8);
    std::size_t b = 0;
    while (b < n) {
      std::size_t e = b;
      while (e < n && kinds[e] == kinds[b]) ++e;
      roots.emplace_back(kinds[b], static_cast<std::uint32_t>(nodes.size()));
      nodes.emplace_back();
      build_node(static_cast<std::uint32_t>(nodes.size() - 1), b, e, unit_quat(b));
      b = e;
    }
    // Node bounds were computed on the permuted arrays; `order` maps back.
  }

  [[nodiscard]] std::size_t size() const { return order.size(); }

  /// The root of kind @p k, or UINT32_MAX.
  [[nodiscard]] std::uint32_t root_of(int k) const {
    const auto it = std::lower_bound(roots.begin(), roots.end(), k,
                                     [](const auto& r, int kk) { return r.first < kk; });
    if (it == roots.end() || it->first != k) return std::numeric_limits<std::uint32_t>::max();
    return it->second;
  }

  /// Error margin of rotation bounds for queries whose quaternion norms are
  /// off by at most @p query_norm_error.
  [[nodiscard]] double rotation_margin(double query_norm_error) const {
    const double e = std::max(quat_norm_error, query_norm_error);
    return pi * std::sqrt(2.1 * e + 1e-14) + 1e-6;
  }

  /// Per-block rotation bounds: half-angles α = (t + r_B + margin)/2 (prune)
  /// and γ = (t − r_B − margin)/2 (accept) with their cosines and sines.
  struct RotationBounds {
    bool active = false;
    double alpha = 0.0, alpha_cos = 1.0, alpha_sin = 0.0;
    double gamma = 0.0, gamma_cos = 1.0, gamma_sin = 0.0;
  };

  /// A block of queries (QueryBlock): the same type for every V, so a
  /// block of one tree can query another.
  using Block = QueryBlock<L>;

  /// Per-query accumulators of a block.
  struct Accumulator {
    std::vector<std::uint32_t> count;
    std::vector<std::array<double, V>> sum;
    void reset(std::size_t m) {
      count.assign(m, 0);
      sum.assign(m, std::array<double, V>{});
    }
  };

  /// Counts, for every query of @p blk, the points within thresholds and
  /// sums their values, visiting nodes in a fixed order (deterministic sums).
  void count_block(const Block& blk, const SearchThresholds<L>& t, double margin, Accumulator& acc,
                   std::vector<std::uint32_t>& stack) const {
    acc.reset(blk.count);
    if (blk.count == 0) return;
    walk(
        blk, t, margin, stack,
        [&](const Node& nd) {
          const auto c = nd.end - nd.begin;
          for (std::size_t q = 0; q < blk.count; ++q) {
            acc.count[q] += c;
            for (std::size_t v = 0; v < V; ++v) acc.sum[q][v] += nd.sum[v];
          }
        },
        [&](const Node& nd) { leaf_pairs(blk, nd, t, acc); });
  }

  /// Calls fn(tree_position) for every point within thresholds of query
  /// block @p blk (count 1), in tree order per node visit.
  template <class Fn>
  void for_each_within(const Block& blk, const SearchThresholds<L>& t, double margin,
                       Fn&& fn) const {
    std::vector<std::uint32_t> stack;
    walk(
        blk, t, margin, stack,
        [&](const Node& nd) {
          for (std::uint32_t i = nd.begin; i < nd.end; ++i) fn(i);
        },
        [&](const Node& nd) {
          for (std::uint32_t i = nd.begin; i < nd.end; ++i) {
            if (point_within(blk, 0, i, t)) fn(i);
          }
        });
  }

  /// The walk both queries share: depth first, left before right, from the
  /// roots of the block's kind; a node wholly within thresholds of every
  /// query of @p blk goes to inside(node), a leaf that is neither wholly in
  /// nor wholly out goes to leaf(node), a node wholly out is skipped.
  template <class Inside, class Leaf>
  void walk(const Block& blk, const SearchThresholds<L>& t, double margin,
            std::vector<std::uint32_t>& stack, Inside&& inside, Leaf&& leaf) const {
    const RotationBounds rb = rotation_bounds(blk, t, margin);
    stack.clear();
    push_roots(blk.kind, t.match_kind, stack);
    while (!stack.empty()) {
      const std::uint32_t ni = stack.back();
      stack.pop_back();
      const Node& nd = nodes[ni];
      const int cls = classify(blk, nd, t, rb);
      if (cls < 0) continue;
      if (cls > 0) {
        inside(nd);
      } else if (nd.left == 0) {
        leaf(nd);
      } else {
        stack.push_back(nd.right);  // left is popped first
        stack.push_back(nd.left);
      }
    }
  }

  [[nodiscard]] static RotationBounds rotation_bounds(const Block& blk,
                                                      const SearchThresholds<L>& t, double margin) {
    RotationBounds rb;
    rb.active = t.rotation <= pi;
    if (!rb.active) return rb;
    rb.alpha = 0.5 * (t.rotation + blk.qradius + margin);
    rb.alpha_cos = std::cos(rb.alpha);
    rb.alpha_sin = std::sin(rb.alpha);
    rb.gamma = 0.5 * (t.rotation - blk.qradius - margin);
    rb.gamma_cos = std::cos(rb.gamma);
    rb.gamma_sin = std::sin(rb.gamma);
    return rb;
  }

  /// Block made of tree positions [begin, end) with the bounds of node @p nd
  /// (a leaf or a small subtree of this tree).
  [[nodiscard]] Block block_of(const Node& nd) const {
    Block b;
    b.count = nd.end - nd.begin;
    for (std::size_t d = 0; d < L; ++d) b.lin[d] = lin[d].data() + nd.begin;
    for (std::size_t c = 0; c < 4; ++c) b.quat[c] = quat[c].data() + nd.begin;
    b.lo = nd.lo;
    b.hi = nd.hi;
    b.qmean = nd.qmean;
    b.qradius = nd.qradius;
    b.kind = nd.kind;
    return b;
  }

  /// True when channel 0 holds integers of magnitude < 2^31 (E ∈ {0, 1} for
  /// grasps): their sums are exact in int64 whatever the order, which lets
  /// self_counts_symmetric() add pairs in any order and stay deterministic.
  [[nodiscard]] bool integral_values() const {
    for (const double v : value[0]) {
      if (!(std::fabs(v) < 2147483648.0) || v != std::floor(v)) return false;
    }
    return true;
  }

  /// The self-analysis by a symmetric dual-tree walk: every unordered pair of
  /// nodes is classified once and every undecided pair of points tested once,
  /// the result added to both sides. Requires integral_values(). Parallel over
  /// node-pair tasks; counts and int64 sums are order-independent, so the
  /// result does not depend on the thread count.
  /// @param count_out, sum_out per tree position (resized here)
  void self_counts_symmetric(const SearchThresholds<L>& t, unsigned threads,
                             std::vector<std::uint32_t>& count_out,
                             std::vector<std::int64_t>& sum_out) const {
    const std::size_t n = size();
    const std::size_t nn = nodes.size();
    count_out.assign(n, 0);
    sum_out.assign(n, 0);
    std::vector<std::uint64_t> node_count(nn, 0);
    std::vector<std::int64_t> node_sum(nn, 0);
    std::vector<std::int64_t> ivalue(n);
    for (std::size_t i = 0; i < n; ++i) ivalue[i] = static_cast<std::int64_t>(value[0][i]);
    std::vector<std::int64_t> node_isum(nn);
    for (std::size_t k = 0; k < nn; ++k) node_isum[k] = static_cast<std::int64_t>(nodes[k].sum[0]);
    // Per-node rotation bounds (the node as a block).
    const double margin = rotation_margin(0.0);
    std::vector<RotationBounds> rbs(nn);
    for (std::size_t k = 0; k < nn; ++k) rbs[k] = rotation_bounds(block_of(nodes[k]), t, margin);
    const bool atomic = resolve_threads(threads) > 1;
    SymmetricWalk w{*this,     t,       rbs,        ivalue,   node_isum,
                    count_out, sum_out, node_count, node_sum, atomic};
    // Tasks: expand the walk breadth-first until there are enough of them.
    std::vector<std::pair<std::uint32_t, std::uint32_t>> tasks;
    for (const auto& r : roots) tasks.emplace_back(r.second, r.second);
    const std::size_t want = 64 * static_cast<std::size_t>(resolve_threads(threads));
    for (int round = 0; round < 24 && tasks.size() < want; ++round) {
      std::vector<std::pair<std::uint32_t, std::uint32_t>> next;
      bool grew = false;
      for (const auto& [a, b] : tasks) {
        if (!w.expand(a, b, next))
          next.emplace_back(a, b);
        else
          grew = true;
      }
      tasks.swap(next);
      if (!grew) break;
    }
    parallel_for(
        tasks.size(), [&](std::size_t k) { w.walk(tasks[k].first, tasks[k].second); }, threads, 1);
    // Push node-level acceptances down to the points.
    for (std::size_t k = 0; k < nn; ++k) {
      if (node_count[k] == 0 && node_sum[k] == 0) continue;
      for (std::uint32_t i = nodes[k].begin; i < nodes[k].end; ++i) {
        count_out[i] += static_cast<std::uint32_t>(node_count[k]);
        sum_out[i] += node_sum[k];
      }
    }
  }

  /// Indices of the nodes that form the query blocks: the highest nodes with
  /// at most @p block_size points (leaves at the latest), in tree order.
  [[nodiscard]] std::vector<std::uint32_t> blocks(std::size_t block_size) const {
    std::vector<std::uint32_t> out;
    std::vector<std::uint32_t> stack;
    for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.push_back(it->second);
    while (!stack.empty()) {
      const std::uint32_t ni = stack.back();
      stack.pop_back();
      const Node& nd = nodes[ni];
      if (nd.left == 0 || nd.end - nd.begin <= block_size) {
        out.push_back(ni);
      } else {
        stack.push_back(nd.right);
        stack.push_back(nd.left);
      }
    }
    return out;
  }

 private:
  /// State of self_counts_symmetric()'s walk.
  struct SymmetricWalk {
    const AggregateTree& tree;
    const SearchThresholds<L>& t;
    const std::vector<RotationBounds>& rbs;
    const std::vector<std::int64_t>& ivalue;
    const std::vector<std::int64_t>& node_isum;
    std::vector<std::uint32_t>& count;
    std::vector<std::int64_t>& sum;
    std::vector<std::uint64_t>& node_count;
    std::vector<std::int64_t>& node_sum;
    bool atomic;

    template <class T, class U>
    void add(T& slot, U v) const {
      if (v == 0) return;
      if (atomic) {
        std::atomic_ref<T>(slot).fetch_add(static_cast<T>(v), std::memory_order_relaxed);
      } else {
        slot += static_cast<T>(v);
      }
    }

    /// One step of the walk from (a, b) into @p out; false when (a, b) is a
    /// leaf case (or decided) and must be walked as is.
    bool expand(std::uint32_t a, std::uint32_t b,
                std::vector<std::pair<std::uint32_t, std::uint32_t>>& out) const {
      const Node& na = tree.nodes[a];
      const Node& nb = tree.nodes[b];
      if (a == b) {
        if (na.left == 0) return false;
        out.emplace_back(na.left, na.left);
        out.emplace_back(na.left, na.right);
        out.emplace_back(na.right, na.right);
        return true;
      }
      if (tree.classify(na, nb, t, rbs[a]) != 0) return false;
      if (na.left == 0 && nb.left == 0) return false;
      if (na.left != 0 && (nb.left == 0 || na.end - na.begin >= nb.end - nb.begin)) {
        out.emplace_back(na.left, b);
        out.emplace_back(na.right, b);
      } else {
        out.emplace_back(a, nb.left);
        out.emplace_back(a, nb.right);
      }
      return true;
    }

    void walk(std::uint32_t a, std::uint32_t b) const {
      const Node& na = tree.nodes[a];
      const Node& nb = tree.nodes[b];
      if (a == b) {
        if (na.left == 0) {
          self_leaf(na);
          return;
        }
        walk(na.left, na.left);
        walk(na.left, na.right);
        walk(na.right, na.right);
        return;
      }
      const int cls = tree.classify(na, nb, t, rbs[a]);
      if (cls < 0) return;
      if (cls > 0) {
        add(node_count[a], static_cast<std::uint64_t>(nb.end - nb.begin));
        add(node_sum[a], node_isum[b]);
        add(node_count[b], static_cast<std::uint64_t>(na.end - na.begin));
        add(node_sum[b], node_isum[a]);
        return;
      }
      if (na.left == 0 && nb.left == 0) {
        cross_leaf(na, nb);
        return;
      }
      if (na.left != 0 && (nb.left == 0 || na.end - na.begin >= nb.end - nb.begin)) {
        walk(na.left, b);
        walk(na.right, b);
      } else {
        walk(a, nb.left);
        walk(a, nb.right);
      }
    }

    /// The exact predicate between tree positions j and i (symmetric), with
    /// i's values hoisted into @p ql and @p qq.
    [[nodiscard]] inline bool pair(const std::array<double, L>& ql, const std::array<double, 4>& qq,
                                   std::size_t j) const {
      // All linear components without short-circuit (each passes ~40 % of
      // the time, so per-component branches would mispredict; the conjunction
      // rarely holds, so its one branch predicts well; measured faster than
      // testing a first group of components apart).
      unsigned ok = 1U;
      auto test = [&](auto dc) {
        constexpr std::size_t d = decltype(dc)::value;
        ok &= component_within<wrapped(d)>(std::fabs(tree.lin[d][j] - ql[d]), t.linear[d]);
      };
      for_each_dim(test);
      if (ok == 0U) return false;
      return rotation_ok(qq, j);
    }
    void load(std::size_t i, std::array<double, L>& ql, std::array<double, 4>& qq) const {
      for (std::size_t d = 0; d < L; ++d) ql[d] = tree.lin[d][i];
      for (std::size_t c = 0; c < 4; ++c) qq[c] = tree.quat[c][i];
    }

    void self_leaf(const Node& nd) const {
      const std::size_t b = nd.begin;
      const std::size_t e = nd.end;
      std::array<std::uint32_t, 64> lc{};
      std::array<std::int64_t, 64> ls{};
      std::vector<std::uint32_t> vc;
      std::vector<std::int64_t> vs;
      std::uint32_t* c = lc.data();
      std::int64_t* s = ls.data();
      if (e - b > lc.size()) {
        vc.assign(e - b, 0);
        vs.assign(e - b, 0);
        c = vc.data();
        s = vs.data();
      }
      std::array<double, L> ql{};
      std::array<double, 4> qq{};
      for (std::size_t i = b; i < e; ++i) {
        load(i, ql, qq);
        if (pair(ql, qq, i)) {
          ++c[i - b];
          s[i - b] += ivalue[i];
        }
        for (std::size_t j = i + 1; j < e; ++j) {
          if (!pair(ql, qq, j)) continue;
          ++c[i - b];
          s[i - b] += ivalue[j];
          ++c[j - b];
          s[j - b] += ivalue[i];
        }
      }
      for (std::size_t i = b; i < e; ++i) {
        add(count[i], c[i - b]);
        add(sum[i], s[i - b]);
      }
    }

    /// Rotation part of the predicate between tree position j and @p qq.
    [[nodiscard]] inline bool rotation_ok(const std::array<double, 4>& qq, std::size_t j) const {
      const double dot = tree.quat[0][j] * qq[0] + tree.quat[1][j] * qq[1] +
                         tree.quat[2][j] * qq[2] + tree.quat[3][j] * qq[3];
      const double a = std::fabs(dot);
      if (a > t.cos_in) return true;
      if (a < t.cos_out) return false;
      return rotation_within(dot, t.rotation);
    }

    void cross_leaf(const Node& na, const Node& nb) const {
      const std::size_t eb = nb.end;
      const std::size_t bb = nb.begin;
      std::array<std::uint32_t, 64> lc{};
      std::array<std::int64_t, 64> ls{};
      std::vector<std::uint32_t> vc;
      std::vector<std::int64_t> vs;
      std::uint32_t* c = lc.data();
      std::int64_t* s = ls.data();
      if (eb - bb > lc.size()) {
        vc.assign(eb - bb, 0);
        vs.assign(eb - bb, 0);
        c = vc.data();
        s = vs.data();
      }
      std::array<double, L> ql{};
      std::array<double, 4> qq{};
      for (std::size_t i = na.begin; i < na.end; ++i) {
        load(i, ql, qq);
        std::uint32_t ci = 0;
        std::int64_t si = 0;
        auto hit = [&](std::size_t j) {
          ++ci;
          si += ivalue[j];
          ++c[j - bb];
          s[j - bb] += ivalue[i];
        };
        for (std::size_t j = bb; j < eb; ++j) {
          if (pair(ql, qq, j)) hit(j);
        }
        add(count[i], ci);
        add(sum[i], si);
      }
      for (std::size_t j = bb; j < eb; ++j) {
        add(count[j], c[j - bb]);
        add(sum[j], s[j - bb]);
      }
    }
  };

  std::size_t leaf_ = 16;
  std::array<double, L> inv_scale_{};
  double inv_rot_scale_ = 0.0;

  static double spread_weight(double s) {
    if (!(s > 0.0) || std::isinf(s)) return 0.0;
    return 1.0 / s;
  }

  void push_roots(int kind, bool match_kind, std::vector<std::uint32_t>& stack) const {
    if (match_kind) {
      const std::uint32_t r = root_of(kind);
      if (r != std::numeric_limits<std::uint32_t>::max()) stack.push_back(r);
    } else {
      for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.push_back(it->second);
    }
  }

  void permute(const std::vector<std::uint32_t>& perm) {
    const std::size_t n = perm.size();
    std::vector<double> tmp(n);
    auto apply = [&](std::vector<double>& v) {
      for (std::size_t i = 0; i < n; ++i) tmp[i] = v[perm[i]];
      v.swap(tmp);
    };
    for (auto& v : lin) apply(v);
    for (auto& v : quat) apply(v);
    for (auto& v : value) apply(v);
    std::vector<int> k2(n);
    std::vector<std::uint32_t> o2(n);
    for (std::size_t i = 0; i < n; ++i) {
      k2[i] = kinds[perm[i]];
      o2[i] = order[perm[i]];
    }
    kinds.swap(k2);
    order.swap(o2);
  }

  /// Normalised quaternion of point i (w, x, y, z).
  [[nodiscard]] std::array<double, 4> unit_quat(std::size_t i) const {
    std::array<double, 4> q{quat[0][i], quat[1][i], quat[2][i], quat[3][i]};
    const double nrm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (nrm > 0.0) {
      for (double& c : q) c /= nrm;
    }
    return q;
  }

  /// Bounds (box, ball, sums) of points [b, e) into node @p nd.
  void compute_bounds(Node& nd, std::size_t b, std::size_t e,
                      const std::array<double, 4>& ref) const {
    for (std::size_t d = 0; d < L; ++d) {
      const auto first = lin[d].begin() + static_cast<std::ptrdiff_t>(b);
      const auto last = lin[d].begin() + static_cast<std::ptrdiff_t>(e);
      const auto mm = std::minmax_element(first, last);
      nd.lo[d] = *mm.first;
      nd.hi[d] = *mm.second;
    }
    nd.sum = {};
    for (std::size_t v = 0; v < V; ++v) {
      double s = 0.0;
      for (std::size_t i = b; i < e; ++i) s += value[v][i];
      nd.sum[v] = s;
    }
    // Mean of the sign-aligned unit quaternions (aligned to ref), then radius.
    std::array<double, 4> m{0.0, 0.0, 0.0, 0.0};
    for (std::size_t i = b; i < e; ++i) {
      const auto q = unit_quat(i);
      const double dot = q[0] * ref[0] + q[1] * ref[1] + q[2] * ref[2] + q[3] * ref[3];
      const double s = dot < 0.0 ? -1.0 : 1.0;
      for (std::size_t c = 0; c < 4; ++c) m[c] += s * q[c];
    }
    double mn = std::sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2] + m[3] * m[3]);
    if (!(mn > 1e-12)) {
      m = ref;
      mn = 1.0;
    }
    for (double& c : m) c /= mn;
    double min_dot = 1.0;
    for (std::size_t i = b; i < e; ++i) {
      const auto q = unit_quat(i);
      min_dot = std::min(min_dot, std::fabs(q[0] * m[0] + q[1] * m[1] + q[2] * m[2] + q[3] * m[3]));
    }
    nd.qmean = m;
    nd.qradius = ball_angle(min_dot) + 1e-7;
    nd.half_cos = std::cos(0.5 * nd.qradius);
    nd.half_sin = std::sin(0.5 * nd.qradius);
  }

  void build_node(std::uint32_t ni, std::size_t b, std::size_t e,
                  const std::array<double, 4>& ref) {
    {
      Node& nd = nodes[ni];
      nd.begin = static_cast<std::uint32_t>(b);
      nd.end = static_cast<std::uint32_t>(e);
      nd.kind = kinds[b];
    }
    compute_bounds(nodes[ni], b, e, ref);
    if (e - b <= leaf_) return;
    // Split: the (dimension, cut) that separates the most pairs by at least
    // the threshold (see choose_split); the rotation is bounded, not split.
    const Node nd = nodes[ni];  // a copy: nodes grows below
    std::size_t dim = L;
    double cut = 0.0;
    choose_split(nd, b, e, dim, cut);
    if (dim == L) return;  // nothing separable: keep a leaf
    std::vector<std::uint32_t> perm(e - b);
    std::iota(perm.begin(), perm.end(), static_cast<std::uint32_t>(b));
    const std::vector<double>& key = lin[dim];
    const auto split_at = std::stable_partition(perm.begin(), perm.end(),
                                                [&](std::uint32_t x) { return key[x] < cut; });
    std::size_t mid = b + static_cast<std::size_t>(split_at - perm.begin());
    if (mid == b || mid == e) {  // degenerate cut: fall back to the median
      mid = b + (e - b) / 2;
      std::iota(perm.begin(), perm.end(), static_cast<std::uint32_t>(b));
      std::nth_element(perm.begin(), perm.begin() + static_cast<std::ptrdiff_t>(mid - b),
                       perm.end(), [&](std::uint32_t x, std::uint32_t y) {
                         return key[x] < key[y] || (key[x] == key[y] && x < y);
                       });
    }
    permute_range(perm, b);
    const auto left = static_cast<std::uint32_t>(nodes.size());
    nodes.emplace_back();
    const auto right = static_cast<std::uint32_t>(nodes.size());
    nodes.emplace_back();
    nodes[ni].left = left;
    nodes[ni].right = right;
    build_node(left, b, mid, nd.qmean);
    build_node(right, mid, e, nd.qmean);
  }

  /// Picks the split of points [b, e): over every linear dimension and the
  /// edges of a 64-bin histogram, maximise the pairs it separates by at least
  /// the threshold, n_left·n_right − c_left·c_right, where c are the points
  /// within one threshold of the cut on either side (those pairs the cut
  /// cannot prune). Gaps between modes are found this way, where a median
  /// split would cut through a mode. Each side keeps at least 1/8 of the points.
  void choose_split(const Node& nd, std::size_t b, std::size_t e, std::size_t& dim,
                    double& cut) const {
    constexpr std::size_t bins = 64;
    const std::size_t n = e - b;
    const std::size_t min_side = std::max<std::size_t>(1, n / 8);
    double best = -1.0;
    std::array<std::size_t, bins + 1> prefix{};
    for (std::size_t d = 0; d < L; ++d) {
      if (inv_scale_[d] == 0.0) continue;
      const double lo = nd.lo[d];
      const double hi = nd.hi[d];
      if (!(hi > lo)) continue;
      const double w = (hi - lo) / static_cast<double>(bins);
      std::array<std::size_t, bins> hist{};
      const double* x = lin[d].data();
      for (std::size_t i = b; i < e; ++i) {
        auto k = static_cast<std::size_t>((x[i] - lo) / w);
        hist[std::min(k, bins - 1)] += 1;
      }
      prefix[0] = 0;
      for (std::size_t k = 0; k < bins; ++k) prefix[k + 1] = prefix[k] + hist[k];
      const double tb_real = 1.0 / (inv_scale_[d] * w);  // threshold in bins
      const std::size_t tb =
          tb_real >= static_cast<double>(bins)
              ? bins
              : std::max<std::size_t>(1, static_cast<std::size_t>(tb_real + 0.5));
      for (std::size_t k = 1; k < bins; ++k) {
        const std::size_t nl = prefix[k];
        const std::size_t nr = n - nl;
        if (nl < min_side || nr < min_side) continue;
        const std::size_t cl = nl - prefix[k > tb ? k - tb : 0];
        const std::size_t cr = prefix[std::min(bins, k + tb)] - nl;
        const double score = static_cast<double>(nl) * static_cast<double>(nr) -
                             static_cast<double>(cl) * static_cast<double>(cr);
        if (score > best) {
          best = score;
          dim = d;
          cut = lo + static_cast<double>(k) * w;
        }
      }
    }
  }

  /// Reorders positions [b, b + perm.size()) so that new position b + j holds old perm[j].
  void permute_range(const std::vector<std::uint32_t>& perm, std::size_t b) {
    const std::size_t m = perm.size();
    std::vector<double> tmp(m);
    auto apply = [&](std::vector<double>& v) {
      for (std::size_t j = 0; j < m; ++j) tmp[j] = v[perm[j]];
      std::copy(tmp.begin(), tmp.end(), v.begin() + static_cast<std::ptrdiff_t>(b));
    };
    for (auto& v : lin) apply(v);
    for (auto& v : quat) apply(v);
    for (auto& v : value) apply(v);
    std::vector<std::uint32_t> o(m);
    std::vector<int> k(m);
    for (std::size_t j = 0; j < m; ++j) {
      o[j] = order[perm[j]];
      k[j] = kinds[perm[j]];
    }
    std::copy(o.begin(), o.end(), order.begin() + static_cast<std::ptrdiff_t>(b));
    std::copy(k.begin(), k.end(), kinds.begin() + static_cast<std::ptrdiff_t>(b));
  }

  /// −1: no pair of (block, node) can be neighbours; +1: every pair is;
  /// 0: undecided. Bounds are conservative in floating point: rounding of
  /// x − y is monotone, so box bounds use the exact reference operations.
  template <class B>
  [[nodiscard]] static int classify(const B& blk, const Node& nd, const SearchThresholds<L>& t,
                                    const RotationBounds& rb) {
    bool all_in = true;
    for (std::size_t d = 0; d < L; ++d) {
      const double td = t.linear[d];
      const double g1 = nd.lo[d] - blk.hi[d];
      const double g2 = blk.lo[d] - nd.hi[d];
      const double dmin = std::max(0.0, std::max(g1, g2));
      const double dmax = std::max(blk.hi[d] - nd.lo[d], nd.hi[d] - blk.lo[d]);
      double lower = dmin;
      double upper = dmax;
      if (wrapped(d)) {
        lower = std::min(std::fmin(dmin, two_pi - dmin), std::fmin(dmax, two_pi - dmax));
        upper = dmax <= pi ? dmax : (dmin >= pi ? two_pi - dmin : pi);
      }
      if (!(lower < td)) return -1;
      if (!(upper < td)) all_in = false;
    }
    if (rb.active) {
      // θc = 2·acos|⟨m_B, m_N⟩|. Prune iff θc/2 ≥ α + r_N/2, all-in iff
      // θc/2 < γ − r_N/2 (α, γ: see RotationBounds); compared as cosines by
      // the angle-sum formula, so no acos per node pair.
      const double dot = std::fabs(blk.qmean[0] * nd.qmean[0] + blk.qmean[1] * nd.qmean[1] +
                                   blk.qmean[2] * nd.qmean[2] + blk.qmean[3] * nd.qmean[3]);
      const double beta = 0.5 * nd.qradius;
      if (rb.alpha + beta < 0.5 * pi) {
        const double c = rb.alpha_cos * nd.half_cos - rb.alpha_sin * nd.half_sin;
        if (dot < c - 1e-12) return -1;
      }
      if (!(rb.gamma > beta) ||
          !(dot > rb.gamma_cos * nd.half_cos + rb.gamma_sin * nd.half_sin + 1e-12)) {
        all_in = false;
      }
    }
    return all_in ? 1 : 0;
  }

  /// The exact predicate between query q of @p blk and tree position i.
  [[nodiscard]] bool point_within(const Block& blk, std::size_t q, std::size_t i,
                                  const SearchThresholds<L>& t) const {
    for (std::size_t d = 0; d < L; ++d) {
      const double dd = std::fabs(lin[d][i] - blk.lin[d][q]);
      const unsigned in = wrapped(d) ? component_within<true>(dd, t.linear[d])
                                     : component_within<false>(dd, t.linear[d]);
      if (in == 0U) return false;
    }
    if (t.rotation > pi) return true;
    const double dot = quat[0][i] * blk.quat[0][q] + quat[1][i] * blk.quat[1][q] +
                       quat[2][i] * blk.quat[2][q] + quat[3][i] * blk.quat[3][q];
    return rotation_within(dot, t.rotation);
  }

  /// All (query, point) pairs of a block and a leaf: linear components
  /// exactly as the reference (fmin(d, 2π − d) < t ⇔ d < t or 2π − d < t),
  /// the rotation by the cosine bounds; pairs within 1e-9 of the rotation
  /// threshold are decided afterwards by the exact expression.
  void leaf_pairs(const Block& blk, const Node& nd, const SearchThresholds<L>& t,
                  Accumulator& acc) const {
    const std::size_t b = nd.begin;
    const std::size_t n = nd.end - nd.begin;
    std::array<const double*, L> pl{};
    for (std::size_t d = 0; d < L; ++d) pl[d] = lin[d].data() + b;
    const double* pw = quat[0].data() + b;
    const double* px = quat[1].data() + b;
    const double* py = quat[2].data() + b;
    const double* pz = quat[3].data() + b;
    std::array<const double*, V> pv{};
    for (std::size_t v = 0; v < V; ++v) pv[v] = value[v].data() + b;
    const double cos_in = t.cos_in;
    const double cos_out = t.cos_out;
    for (std::size_t q = 0; q < blk.count; ++q) {
      std::array<double, L> ql{};
      for (std::size_t d = 0; d < L; ++d) ql[d] = blk.lin[d][q];
      const double qw = blk.quat[0][q];
      const double qx = blk.quat[1][q];
      const double qy = blk.quat[2][q];
      const double qz = blk.quat[3][q];
      std::uint32_t cnt = 0;
      bool amb = false;
      std::array<double, V> s{};
      for (std::size_t i = 0; i < n; ++i) {
        // All linear components without short-circuit: they pass ~40 % each,
        // so per-component branches would mispredict; their conjunction
        // rarely holds, so the one branch below predicts well.
        unsigned ok = 1U;
        for_each_dim([&](auto dc) {
          constexpr std::size_t d = decltype(dc)::value;
          ok &= component_within<wrapped(d)>(std::fabs(pl[d][i] - ql[d]), t.linear[d]);
        });
        if (ok == 0U) continue;
        const double dot = pw[i] * qw + px[i] * qx + py[i] * qy + pz[i] * qz;
        const double a = std::fabs(dot);
        if (a > cos_in) {
          ++cnt;
          for (std::size_t v = 0; v < V; ++v) s[v] += pv[v][i];
        } else if (a >= cos_out) {
          amb = true;
        }
      }
      if (amb) {  // the rare pairs at the rotation threshold: decide exactly
        for (std::size_t i = 0; i < n; ++i) {
          const double dot = pw[i] * qw + px[i] * qx + py[i] * qy + pz[i] * qz;
          const double a = std::fabs(dot);
          if (a > cos_in || a < cos_out) continue;
          if (!point_within(blk, q, b + i, t)) continue;
          ++cnt;
          for (std::size_t v = 0; v < V; ++v) s[v] += pv[v][i];
        }
      }
      acc.count[q] += cnt;
      for (std::size_t v = 0; v < V; ++v) acc.sum[q][v] += s[v];
    }
  }

  template <class F, std::size_t... D>
  static void for_each_dim_impl(F&& f, std::index_sequence<D...> /*unused*/) {
    (f(std::integral_constant<std::size_t, D>{}), ...);
  }
  template <class F>
  static void for_each_dim(F&& f) {
    for_each_dim_impl(f, std::make_index_sequence<L>{});
  }
};

}  // namespace afford::detail
