// SPDX-License-Identifier: MIT
/// @file
/// Internal: the query index behind database queries (Alg. 3 lines 5–7) for
/// relations with parameters. Eq. 7 is a conjunction, so it is decided in
/// two factors: the perception part by a KD-tree over the K relation
/// parameters alone (few dimensions, so it prunes well), then the action
/// part (x, y, z, rotation, kind) of the few points whose ρP matches.
/// Voting particles of one relation share their ρP (Alg. 3 combines each
/// relation with several candidates), so queries come in groups of
/// bitwise-equal parameters: one tree walk per group, and each perception
/// match is tested only against the group's queries whose threshold box can
/// hold it (the queries listed by the cells of a fixed x–y lattice whose key
/// every point carries: QueryGrid). The points are stored in tree order, the
/// parameters as structure of arrays (a walk reads leaves contiguously) and
/// the action part of each point in one cache line; a leaf's parameter tests
/// run four points at a time in float (eight where simd::wide(): AVX2
/// chosen at run time), the exact double test deciding only the distances
/// within a margin of a threshold. The per-match work avoids data-dependent
/// branches where it can (they, not instructions, bound this code): node
/// bounds by MAXSD/MINSD, a cell's queries four at a time with one quad
/// always tested, the queries within t in x, y, z appended without a branch.
/// Hits are summed in original index order, so an answer equals brute force
/// in input order bit for bit. No stability promise.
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
#include "afford/learning/detail/query_grid.hpp"
#include "afford/learning/detail/simd.hpp"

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

  /// Per-thread scratch, reused from group to group (no allocation once warm).
  struct Scratch {
    std::vector<std::uint32_t> stack;  ///< tree walk
    std::vector<double> qx, qy;        ///< the group's x and y
    std::vector<std::uint32_t> qslot;  ///< the group's kind slots
    QueryGrid grid;                    ///< the group's queries by x, y
    std::vector<double> qz;            ///< the group's z
    /// Every hit as (query in group) << 32 | (original index): one integer
    /// sort puts them in the order the sums are taken in.
    std::vector<std::uint64_t> hits;
    /// (query in group, tree position) of a leaf chunk's matches within t
    /// of a query in x, y, z (kind and rotation still to test).
    std::vector<std::array<std::uint32_t, 2>> near;
  };

  /// Builds the index. @p get(i, lin_out, quat_out, values_out, kind_out)
  /// fills point i; @p t the thresholds; @p leaf_size most points per leaf.
  template <class Get>
  void build(std::size_t n, Get&& get, const SearchThresholds<L>& t, std::size_t leaf_size) {
    t_ = t;
    leaf_ = std::max<std::size_t>(leaf_size, 1);
    for (auto& v : par_) v.assign(n, 0.0);
    act_.assign(n, ActionPoint{});
    order_.resize(n);
    value_.assign(n, {});
    {
      std::array<double, L> l{};
      std::array<double, 4> q{};
      for (std::size_t i = 0; i < n; ++i) {
        ActionPoint& a = act_[i];
        get(i, l, q, value_[i], a.kind);
        for (std::size_t j = 0; j < K; ++j) par_[j][i] = l[3 + j];
        a.pos = {l[0], l[1], l[2]};
        a.quat = q;
        order_[i] = static_cast<std::uint32_t>(i);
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
    for (std::size_t j = 0; j < K; ++j) {
      parf_[j].assign(n + 7, std::numeric_limits<float>::quiet_NaN());
      max_abs_[j] = 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        parf_[j][i] = static_cast<float>(par_[j][i]);
        if (!std::isnan(par_[j][i])) max_abs_[j] = std::max(max_abs_[j], std::fabs(par_[j][i]));
      }
    }
    kinds_.resize(n);
    for (std::size_t i = 0; i < n; ++i) kinds_[i] = act_[i].kind;
    std::sort(kinds_.begin(), kinds_.end());
    kinds_.erase(std::unique(kinds_.begin(), kinds_.end()), kinds_.end());
    lattice_ = Lattice({t.linear[0], t.linear[1], std::numeric_limits<double>::infinity()});
    for (ActionPoint& a : act_) {
      a.key = lattice_.point_key(a.pos[0], a.pos[1], a.pos[2], slot_of(a.kind));
    }
  }

  [[nodiscard]] std::size_t size() const { return order_.size(); }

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
    s.qx.resize(group.size());
    s.qy.resize(group.size());
    s.qz.resize(group.size());
    s.qslot.resize(group.size());
    for (std::size_t g = 0; g < group.size(); ++g) {
      s.qx[g] = group[g]->lin[0];
      s.qy[g] = group[g]->lin[1];
      s.qz[g] = group[g]->lin[2];
      s.qslot[g] = slot_of(group[g]->kind);
    }
    s.grid.build(s.qx, s.qy, s.qz, s.qslot, slots(), lattice_);
    if (s.grid.empty()) return;
    s.hits.clear();
    walk(group, s);
    sum_hits(s, out);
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
  std::size_t leaf_ = 32;
  /// The points in tree order (structure of arrays).
  std::array<std::vector<double>, K> par_;  ///< relation parameters
  /// float(par_), padded with 7 NaN (the float pre-test reads 4 or 8 at a time).
  std::array<std::vector<float>, K> parf_;
  /// max |parameter| over the points' non-NaN values (the pre-test's margin).
  std::array<double, K> max_abs_{};
  /// What the action part of eq. 7 reads of a perception match, in one
  /// cache line (a match costs one line, not one per coordinate).
  struct alignas(64) ActionPoint {
    std::array<double, 3> pos{};   ///< x, y, z
    std::array<double, 4> quat{};  ///< raw w, x, y, z
    int kind = 0;
    std::uint32_t key = 0;  ///< Lattice::point_key of x, y, z and the kind slot
  };
  Lattice lattice_;  ///< the x–y–z cells of every group's QueryGrid
  std::vector<ActionPoint> act_;
  std::vector<std::uint32_t> order_;          ///< tree position → original index
  std::vector<std::array<double, V>> value_;  ///< by original index (not reordered)
  std::vector<int> kinds_;                    ///< the distinct kinds, sorted

  /// Most kinds with their own cells in the query grid; with more, all
  /// share slot 0 (visit() tests kinds anyway).
  static constexpr std::size_t max_kind_slots = 8;

  [[nodiscard]] std::size_t slots() const {
    return kinds_.size() > max_kind_slots ? 1 : kinds_.size();
  }

  /// The grid slot of @p kind: its rank among the points' kinds; slots()
  /// (listed nowhere) for a kind no point has.
  [[nodiscard]] std::uint32_t slot_of(int kind) const {
    const auto it = std::lower_bound(kinds_.begin(), kinds_.end(), kind);
    if (it == kinds_.end() || *it != kind) return static_cast<std::uint32_t>(slots());
    if (kinds_.size() > max_kind_slots) return 0;
    return static_cast<std::uint32_t>(it - kinds_.begin());
  }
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
    auto move = [&](auto& v) {
      std::remove_reference_t<decltype(v)> tmp(n);
      for (std::size_t i = 0; i < n; ++i) tmp[i] = v[perm[i]];
      v.swap(tmp);
    };
    for (auto& v : par_) move(v);
    move(act_);
    move(order_);  // value_ stays in original order (sum_hits())
  }

  /// std::fmin without the library call (same result, NaN operands included).
  static double fmin_inline(double a, double b) { return simd::fmin_of(a, b); }

  /// Lower bound of the computed component distance between @p p and any
  /// coordinate in [lo, hi] (rounding is monotone, so the bound is attained
  /// at an end or is 0; an azimuth's wrapped distance is least at an end).
  /// simd::max_of / min_of are std::max / min without a branch.
  template <std::size_t J>
  [[nodiscard]] static double gap_lower(double p, double lo, double hi) {
    const double dmin = simd::max_of(0.0, simd::max_of(lo - p, p - hi));
    if constexpr (wrapped_parameter(J)) {
      const double dmax = simd::max_of(hi - p, p - lo);
      return simd::min_of(fmin_inline(dmin, two_pi - dmin), fmin_inline(dmax, two_pi - dmax));
    } else {
      return dmin;
    }
  }

  /// Upper bound of the computed component distance between @p p and any
  /// coordinate in [lo, hi] (the caller adds a margin for the rounding of
  /// 2π − d near π).
  template <std::size_t J>
  [[nodiscard]] static double gap_upper(double p, double lo, double hi) {
    const double dmax = simd::max_of(hi - p, p - lo);
    if constexpr (wrapped_parameter(J)) {
      const double dmin = simd::max_of(0.0, simd::max_of(lo - p, p - hi));
      return simd::pick(dmax <= pi, dmax, simd::pick(dmin >= pi, two_pi - dmin, pi));
    } else {
      return dmax;
    }
  }

  /// One walk of the parameter tree for the group's parameters: every
  /// perception match goes to visit().
  void walk(std::span<const Query* const> group, Scratch& s) const {
    std::array<double, K> p{};
    for (std::size_t j = 0; j < K; ++j) p[j] = group.front()->lin[3 + j];
    const FloatTest ft = float_test(p);
    const bool wide = simd::wide();
    const std::array<simd::D2, 3> tv{simd::splat(t_.linear[0]), simd::splat(t_.linear[1]),
                                     simd::splat(t_.linear[2])};
    s.stack.clear();
    s.stack.push_back(0);
    while (!s.stack.empty()) {
      const Node& nd = nodes_[s.stack.back()];
      s.stack.pop_back();
      bool out = false;
      for_each_parameter([&](auto jc) {
        constexpr std::size_t j = decltype(jc)::value;
        out |= !(gap_lower<j>(p[j], nd.lo[j], nd.hi[j]) < t_.linear[3 + j]);  // no branch per j
      });
      if (out) continue;
      bool all_in = true;
      for_each_parameter([&](auto jc) {
        constexpr std::size_t j = decltype(jc)::value;
        all_in &= gap_upper<j>(p[j], nd.lo[j], nd.hi[j]) + 1e-9 < t_.linear[3 + j];
      });
      if (!all_in && nd.left != 0) {
        s.stack.push_back(nd.right);
        s.stack.push_back(nd.left);
        continue;
      }
      // A leaf, or a node whose points all match: 64 points at a time.
      for (std::uint32_t c = nd.begin; c < nd.end; c += 64) {
        const std::uint32_t e = std::min<std::uint32_t>(nd.end, c + 64);
        std::uint64_t w = all_in      ? (~std::uint64_t{0} >> (64 - (e - c)))
                          : ft.usable ? leaf_matches_float(p, ft, c, e, wide)
                                      : leaf_matches(p, c, e);
        std::size_t found = 0;
        for (; w != 0; w &= w - 1) found = gather(c + simd::lowest_bit(w), tv, s, found);
        for (std::size_t k = 0; k < found; ++k) {
          const auto [g, i] = s.near[k];
          if (action_rest_within(*group[g], act_[i])) {
            s.hits.push_back(std::uint64_t{g} << 32 | order_[i]);
          }
        }
      }
    }
  }

  /// Bit i set iff point @p begin + i (of at most 64 in [@p begin, @p end))
  /// has its parameters within thresholds of @p p: the reference component
  /// tests, two points at a time.
  [[nodiscard]] std::uint64_t leaf_matches(const std::array<double, K>& p, std::uint32_t begin,
                                           std::uint32_t end) const {
    const std::uint32_t n = end - begin;
    std::array<simd::D2, K> pv{};
    std::array<simd::D2, K> tv{};
    for (std::size_t j = 0; j < K; ++j) {
      pv[j] = simd::splat(p[j]);
      tv[j] = simd::splat(t_.linear[3 + j]);
    }
    const simd::D2 two_pi_v = simd::splat(two_pi);
    std::uint64_t w = 0;
    std::uint32_t i = 0;
    for (; i + 2 <= n; i += 2) {
      simd::M2 m = simd::all_true();
      for_each_parameter([&](auto jc) {
        constexpr std::size_t j = decltype(jc)::value;
        const simd::D2 dd = simd::abs(simd::load(par_[j].data() + begin + i) - pv[j]);
        simd::M2 in = dd < tv[j];
        if constexpr (wrapped_parameter(j)) in = in | (two_pi_v - dd < tv[j]);
        m = m & in;
      });
      w |= static_cast<std::uint64_t>(simd::bits(m)) << i;
    }
    if (i < n) {
      bool ok = true;
      for_each_parameter([&](auto jc) {
        constexpr std::size_t j = decltype(jc)::value;
        ok = ok && component_within<wrapped_parameter(j)>(std::fabs(par_[j][begin + i] - p[j]),
                                                          t_.linear[3 + j]) != 0U;
      });
      w |= static_cast<std::uint64_t>(ok ? 1U : 0U) << i;
    }
    return w;
  }

  /// The float pre-test of a group's parameters p: a point whose float
  /// distance d_f (or, for an azimuth, 2π − d_f) is below in[j] on every
  /// parameter surely matches, one at or above out[j] on some parameter
  /// surely does not; in = t − M, out = t + M (rounded outwards), with
  /// M = 16·2⁻²⁴·(max|a_j| + |p_j| + t_j + 2π), several times what rounding
  /// the parameters to float and the float arithmetic can change a distance
  /// by. Not usable (the exact test for every point) unless every |p_j| and
  /// max|a_j| is below 1e30.
  struct FloatTest {
    std::array<float, K> p{};
    std::array<float, K> in{};
    std::array<float, K> out{};
    bool usable = false;
  };

  [[nodiscard]] FloatTest float_test(const std::array<double, K>& p) const {
    FloatTest f;
    f.usable = true;
    for (std::size_t j = 0; j < K; ++j) {
      const double t = t_.linear[3 + j];
      if (!(std::fabs(p[j]) < 1e30 && max_abs_[j] < 1e30 && t < 1e30)) f.usable = false;
      const double m = 16.0 * 0x1p-24 * (max_abs_[j] + std::fabs(p[j]) + t + two_pi);
      f.p[j] = static_cast<float>(p[j]);
      f.in[j] = std::nextafter(static_cast<float>(t - m), -std::numeric_limits<float>::infinity());
      f.out[j] = std::nextafter(static_cast<float>(t + m), std::numeric_limits<float>::infinity());
    }
    return f;
  }

  /// leaf_matches() by the float pre-test, four points at a time (eight
  /// where @p wide); the exact component tests decide the points it leaves
  /// open (distances within M of a threshold).
  [[nodiscard]] std::uint64_t leaf_matches_float(const std::array<double, K>& p, const FloatTest& f,
                                                 std::uint32_t begin, std::uint32_t end,
                                                 bool wide) const {
    const std::uint32_t n = end - begin;
    std::uint64_t sure = 0;
    std::uint64_t maybe = 0;
#if AFFORD_SIMD_HAS_AVX2
    if (wide) {
      float_masks_avx2(f, begin, n, sure, maybe);
    } else {
      float_masks(f, begin, n, sure, maybe);
    }
#else
    (void)wide;
    float_masks(f, begin, n, sure, maybe);
#endif
    const std::uint64_t valid = ~std::uint64_t{0} >> (64 - n);
    sure &= valid;
    for (std::uint64_t u = maybe & valid & ~sure; u != 0; u &= u - 1) {
      const unsigned b = simd::lowest_bit(u);
      bool ok = true;
      for_each_parameter([&](auto jc) {
        constexpr std::size_t j = decltype(jc)::value;
        ok = ok && component_within<wrapped_parameter(j)>(std::fabs(par_[j][begin + b] - p[j]),
                                                          t_.linear[3 + j]) != 0U;
      });
      if (ok) sure |= std::uint64_t{1} << b;
    }
    return sure;
  }

  /// The float pre-test's words for points [@p begin, @p begin + @p n),
  /// n <= 64 (bits past n are the NaN padding's or the next points': the
  /// caller masks them): bit i of @p sure iff every parameter's float
  /// distance is below in[j], of @p maybe iff every one is below out[j].
  void float_masks(const FloatTest& f, std::uint32_t begin, std::uint32_t n, std::uint64_t& sure,
                   std::uint64_t& maybe) const {
    std::array<simd::F4, K> pv{};
    std::array<simd::F4, K> in{};
    std::array<simd::F4, K> out{};
    for (std::size_t j = 0; j < K; ++j) {
      pv[j] = simd::splat(f.p[j]);
      in[j] = simd::splat(f.in[j]);
      out[j] = simd::splat(f.out[j]);
    }
    const simd::F4 two_pi_v = simd::splat(static_cast<float>(two_pi));
    for (std::uint32_t i = 0; i < n; i += 4) {
      simd::M4 s = simd::all_true4();
      simd::M4 m = simd::all_true4();
      for_each_parameter([&](auto jc) {
        constexpr std::size_t j = decltype(jc)::value;
        const simd::F4 dd = simd::abs(simd::load(parf_[j].data() + begin + i) - pv[j]);
        simd::M4 sj = dd < in[j];
        simd::M4 mj = dd < out[j];
        if constexpr (wrapped_parameter(j)) {
          const simd::F4 w = two_pi_v - dd;
          sj = sj | (w < in[j]);
          mj = mj | (w < out[j]);
        }
        s = s & sj;
        m = m & mj;
      });
      sure |= static_cast<std::uint64_t>(simd::bits(s)) << i;
      maybe |= static_cast<std::uint64_t>(simd::bits(m)) << i;
    }
  }

#if AFFORD_SIMD_HAS_AVX2
  /// float_masks() eight points at a time (AVX2; per lane the same float
  /// operations, so the same words where both read a point).
  AFFORD_SIMD_AVX2 void float_masks_avx2(const FloatTest& f, std::uint32_t begin, std::uint32_t n,
                                         std::uint64_t& sure, std::uint64_t& maybe) const {
    __m256 pv[K];   // NOLINT(*-avoid-c-arrays): std::array drops __m256's alignment attribute
    __m256 in[K];   // NOLINT(*-avoid-c-arrays)
    __m256 out[K];  // NOLINT(*-avoid-c-arrays)
    for (std::size_t j = 0; j < K; ++j) {
      pv[j] = _mm256_set1_ps(f.p[j]);
      in[j] = _mm256_set1_ps(f.in[j]);
      out[j] = _mm256_set1_ps(f.out[j]);
    }
    const __m256 two_pi_v = _mm256_set1_ps(static_cast<float>(two_pi));
    const __m256 sign = _mm256_set1_ps(-0.0F);
    for (std::uint32_t i = 0; i < n; i += 8) {
      __m256 s = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
      __m256 m = s;
      for (std::size_t j = 0; j < K; ++j) {
        const __m256 dd = _mm256_andnot_ps(
            sign, _mm256_sub_ps(_mm256_loadu_ps(parf_[j].data() + begin + i), pv[j]));
        __m256 sj = _mm256_cmp_ps(dd, in[j], _CMP_LT_OQ);
        __m256 mj = _mm256_cmp_ps(dd, out[j], _CMP_LT_OQ);
        if (wrapped_parameter(j)) {
          const __m256 w = _mm256_sub_ps(two_pi_v, dd);
          sj = _mm256_or_ps(sj, _mm256_cmp_ps(w, in[j], _CMP_LT_OQ));
          mj = _mm256_or_ps(mj, _mm256_cmp_ps(w, out[j], _CMP_LT_OQ));
        }
        s = _mm256_and_ps(s, sj);
        m = _mm256_and_ps(m, mj);
      }
      sure |= static_cast<std::uint64_t>(static_cast<unsigned>(_mm256_movemask_ps(s))) << i;
      maybe |= static_cast<std::uint64_t>(static_cast<unsigned>(_mm256_movemask_ps(m))) << i;
    }
  }
#endif

  /// The x, y, z part of eq. 7 between perception match @p i and the
  /// group's queries near it, four at a time (@p tv: t of x, y, z): the
  /// queries within t on every axis are appended to s.near from entry
  /// @p found on (without a branch per query); returns the new count. The
  /// first quad is tested whether or not the cell lists a query (then its
  /// entries are NaN: none within t), so a cell of at most four queries
  /// costs no branch.
  std::size_t gather(std::uint32_t i, const std::array<simd::D2, 3>& tv, Scratch& s,
                     std::size_t found) const {
    const ActionPoint& a = act_[i];
    const QueryGrid::Entries near = s.grid.near(a.key);
    const std::size_t quads = near.quads + static_cast<std::size_t>(near.quads == 0);  // >= 1
    if (s.near.size() < found + 4 * quads) s.near.resize(2 * (found + 4 * quads));
    std::array<std::uint32_t, 2>* out = s.near.data();
    const simd::D2 px = simd::splat(a.pos[0]);
    const simd::D2 py = simd::splat(a.pos[1]);
    const simd::D2 pz = simd::splat(a.pos[2]);
    std::size_t k = 0;
    do {
      // The reference's |Δ| < t per axis (DB point minus query, as before).
      const QueryGrid::Quad& e = near.quad[k];
      const simd::M2 lo = (simd::abs(px - simd::load(e.x.data())) < tv[0]) &
                          (simd::abs(py - simd::load(e.y.data())) < tv[1]) &
                          (simd::abs(pz - simd::load(e.z.data())) < tv[2]);
      const simd::M2 hi = (simd::abs(px - simd::load(e.x.data() + 2)) < tv[0]) &
                          (simd::abs(py - simd::load(e.y.data() + 2)) < tv[1]) &
                          (simd::abs(pz - simd::load(e.z.data() + 2)) < tv[2]);
      const unsigned m = simd::bits(lo) | (simd::bits(hi) << 2U);
      for (unsigned b = 0; b < 4; ++b) {
        out[found] = {e.query[b], i};
        found += (m >> b) & 1U;
      }
    } while (++k < quads);
    return found;
  }

  /// The kind and rotation parts of eq. 7 between query @p q and point @p a.
  [[nodiscard]] bool action_rest_within(const Query& q, const ActionPoint& a) const {
    if (a.kind != q.kind) return false;
    if (t_.rotation > pi) return true;
    const double dot = a.quat[0] * q.quat[0] + a.quat[1] * q.quat[1] + a.quat[2] * q.quat[2] +
                       a.quat[3] * q.quat[3];
    const double ad = std::fabs(dot);
    return ad > t_.cos_in || (!(ad < t_.cos_out) && rotation_within(dot, t_.rotation));
  }

  /// Counts and sums the hits per query, each query's in original order.
  void sum_hits(Scratch& s, std::span<Answer> out) const {
    std::sort(s.hits.begin(), s.hits.end());  // by (query, original index)
    for (const std::uint64_t h : s.hits) {
      Answer& a = out[h >> 32];
      ++a.count;
      const auto& value = value_[h & 0xffffffffu];
      for (std::size_t v = 0; v < V; ++v) a.sum[v] += value[v];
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

/// Queries grouped by bitwise-equal parameters (lin[3], …, lin[L − 1]):
/// group k is members[first[k]], …, members[first[k + 1] − 1], in input
/// order; groups in order of first appearance. One pass with a hash table
/// (exact: a slot is shared only by equal parameter bits), then a counting
/// sort.
struct ParameterGroups {
  std::vector<std::uint32_t> members;
  std::vector<std::uint32_t> first;
  [[nodiscard]] std::size_t size() const { return first.empty() ? 0 : first.size() - 1; }
};

template <std::size_t L, class Query>
ParameterGroups group_by_parameters(std::span<const Query> queries) {
  const std::size_t n = queries.size();
  auto bits = [&](std::size_t i, std::size_t d) {
    return std::bit_cast<std::uint64_t>(queries[i].lin[d]);
  };
  auto same = [&](std::size_t a, std::size_t b) {
    for (std::size_t d = 3; d < L; ++d) {
      if (bits(a, d) != bits(b, d)) return false;
    }
    return true;
  };
  const std::size_t slots = std::bit_ceil(std::max<std::size_t>(2 * n, 16));
  std::vector<std::uint32_t> table(slots, 0);  // group + 1; 0 = empty
  std::vector<std::uint32_t> group_of(n);
  std::vector<std::uint32_t> representative;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a offset, mixed per word
    for (std::size_t d = 3; d < L; ++d) {
      h ^= bits(i, d);
      h *= 0x100000001b3ULL;
      h ^= h >> 29U;
    }
    std::size_t s = static_cast<std::size_t>(h) & (slots - 1);
    while (table[s] != 0 && !same(representative[table[s] - 1], i)) s = (s + 1) & (slots - 1);
    if (table[s] == 0) {
      representative.push_back(static_cast<std::uint32_t>(i));
      table[s] = static_cast<std::uint32_t>(representative.size());
    }
    group_of[i] = table[s] - 1;
  }
  ParameterGroups out;
  out.first.assign(representative.size() + 1, 0);
  for (const std::uint32_t g : group_of) ++out.first[g + 1];
  for (std::size_t g = 0; g < representative.size(); ++g) out.first[g + 1] += out.first[g];
  out.members.resize(n);
  std::vector<std::uint32_t> next(out.first.begin(), out.first.end() - 1);
  for (std::size_t i = 0; i < n; ++i)
    out.members[next[group_of[i]]++] = static_cast<std::uint32_t>(i);
  return out;
}

}  // namespace afford::detail
