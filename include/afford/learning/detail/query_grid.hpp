// SPDX-License-Identifier: MIT
/// @file
/// Internal: a small 2-D grid over the x and y of a group of queries, one
/// per kind, so a database point is tested only against the queries of its
/// kind whose threshold box can hold it. Conservative by construction: a
/// point within t of a query (as |Δ| < t decides on doubles) always falls
/// in a cell that lists the query; the caller's exact test decides. A
/// lookup is branch-free: the grid has an empty border that takes every
/// point outside it (NaN and infinities included). A cell holds copies of
/// its queries' x, y, z in structure of arrays, padded to an even count
/// (the padding is NaN, never within t), so the caller tests two at a time.
/// No stability promise.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

namespace afford::detail {

/// Cells over the x and y of a query group, one block of cells per kind
/// slot: cell c holds entries start[c], …, start[c + 1] − 1, entry k being
/// query query[k] at (x[k], y[k], z[k]).
class QueryGrid {
 public:
  /// Most interior cells along one axis.
  static constexpr std::size_t max_cells = 32;

  /// Interior cells along one axis for @p n queries: about 2·√n (at least
  /// 2, at most max_cells), so a small group does not pay for clearing and
  /// summing a large grid (every cell is touched three times per build;
  /// a coarser grid only lists more candidates, never fewer).
  static constexpr std::size_t cells_for(std::size_t n) {
    std::size_t c = 2;
    while (c < max_cells && (c / 2) * (c / 2) < n) c += 2;
    return c;
  }

  /// The entries of one cell (an even count).
  struct Entries {
    const double* x;
    const double* y;
    const double* z;
    const std::uint32_t* query;
    std::size_t size;
  };

  /// Lays the grid over queries with coordinates @p x, @p y, @p z and kind
  /// slot @p slot (one each per query; a slot >= @p slots: listed nowhere)
  /// and thresholds @p t (x, y). A query with a non-finite coordinate on a
  /// gridded axis is listed nowhere (no point is within a finite t of it).
  /// A threshold that is not finite and positive leaves its axis one cell wide.
  void build(std::span<const double> x, std::span<const double> y, std::span<const double> z,
             std::span<const std::uint32_t> slot, std::size_t slots,
             const std::array<double, 2>& t) {
    const std::size_t n = x.size();
    for (std::size_t d = 0; d < 2; ++d) layout_axis(d, d == 0 ? x : y, t[d], cells_for(n));
    stride_ = cells_[0] + 2;
    const std::size_t per_block = stride_ * (cells_[1] + 2);
    // A block per slot that has a query, then one empty block for the rest.
    base_.assign(slots, 0);
    std::vector<std::uint32_t>& used = next_;
    used.assign(slots, 0);
    for (const std::uint32_t k : slot) {
      if (k < slots) used[k] = 1;
    }
    std::size_t blocks = 0;
    for (std::size_t k = 0; k < slots; ++k) {
      if (used[k] != 0) base_[k] = static_cast<std::uint32_t>(blocks++ * per_block);
    }
    for (std::size_t k = 0; k < slots; ++k) {
      if (used[k] == 0) base_[k] = static_cast<std::uint32_t>(blocks * per_block);
    }
    const std::size_t cells = (blocks + 1) * per_block;
    start_.assign(cells + 1, 0);
    range_.resize(n);
    for (std::size_t g = 0; g < n; ++g) {
      range_[g] = slot[g] < slots ? cover(x[g], y[g], t) : Range{};
      if (slot[g] < slots) range_[g].base = base_[slot[g]];
      for_cells(range_[g], [&](std::size_t c) { ++start_[c + 1]; });
    }
    for (std::size_t c = 0; c < cells; ++c) start_[c + 1] += start_[c] + (start_[c + 1] & 1U);
    const std::size_t total = start_[cells];
    for (auto* v : {&x_, &y_, &z_}) v->resize(total);
    query_.resize(total);
    next_.assign(start_.begin(), start_.end() - 1);
    for (std::size_t g = 0; g < n; ++g) {
      for_cells(range_[g], [&](std::size_t c) {
        const std::uint32_t k = next_[c]++;
        x_[k] = x[g];
        y_[k] = y[g];
        z_[k] = z[g];
        query_[k] = static_cast<std::uint32_t>(g);
      });
    }
    // The padding entry of an odd cell (the one left unfilled): NaN, never within t.
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (std::size_t c = 0; c < cells; ++c) {
      if (next_[c] < start_[c + 1]) {
        const std::uint32_t k = next_[c];
        x_[k] = y_[k] = z_[k] = nan;
        query_[k] = 0;
      }
    }
  }

  /// The queries that may hold a point of kind slot @p slot (< slots) at
  /// (@p px, @p py); none outside the grid.
  [[nodiscard]] Entries near(double px, double py, std::uint32_t slot) const {
    const std::size_t c = base_[slot] + padded(1, py) * stride_ + padded(0, px);
    const std::uint32_t b = start_[c];
    return {x_.data() + b, y_.data() + b, z_.data() + b, query_.data() + b, start_[c + 1] - b};
  }

  /// True when no query is listed anywhere.
  [[nodiscard]] bool empty() const { return query_.empty(); }

 private:
  struct Range {
    std::array<std::uint32_t, 2> lo{};
    std::array<std::uint32_t, 2> hi{};  ///< one past the last cell; lo == hi: none
    std::uint32_t base = 0;             ///< first cell of the query's kind block
  };

  std::array<double, 2> lo_{};
  std::array<double, 2> inv_w_{};  ///< 0 on a one-cell axis
  std::array<double, 2> top_{};    ///< interior cells, as a double
  std::array<std::size_t, 2> cells_{1, 1};
  std::size_t stride_ = 3;           ///< cells per padded row
  std::vector<std::uint32_t> base_;  ///< first cell of each slot's block
  std::vector<std::uint32_t> start_;
  std::vector<double> x_, y_, z_;     ///< entries' coordinates (NaN: padding)
  std::vector<std::uint32_t> query_;  ///< entries' queries
  std::vector<std::uint32_t> next_;
  std::vector<Range> range_;

  /// Half-width of a query's cover: beyond t by 2 % plus the rounding of
  /// coordinates of magnitude |v| (so fl(|p − v|) < t implies p inside).
  static double reach(double v, double t) { return 1.02 * t + 1e-15 * std::fabs(v); }

  /// Padded cell of coordinate @p v along @p d: 1 + the interior cell
  /// (as cell() computes it) inside, 0 or cells + 1 beyond (NaN: 0; just
  /// below the grid may give interior cell 0: one more candidate, never one
  /// fewer). Branch-free (min/max selects).
  [[nodiscard]] std::size_t padded(std::size_t d, double v) const {
    double c = (v - lo_[d]) * inv_w_[d];
    c = c >= -1.0 ? c : -1.0;  // NaN fails the comparison: -1
    c = c <= top_[d] ? c : top_[d];
    return static_cast<std::size_t>(static_cast<std::int64_t>(c) + 1);
  }

  template <class Fn>
  void for_cells(const Range& r, Fn&& fn) const {
    for (std::uint32_t cy = r.lo[1]; cy < r.hi[1]; ++cy) {
      for (std::uint32_t cx = r.lo[0]; cx < r.hi[0]; ++cx) {
        fn(r.base + (cy + 1) * stride_ + (cx + 1));
      }
    }
  }

  void layout_axis(std::size_t d, std::span<const double> v, double t, std::size_t most) {
    lo_[d] = 0.0;
    inv_w_[d] = 0.0;
    cells_[d] = 1;
    top_[d] = 1.0;
    if (!(t > 0.0) || !std::isfinite(t)) return;
    double lo = std::numeric_limits<double>::infinity();
    double hi = -lo;
    for (const double c : v) {
      if (!std::isfinite(c)) continue;
      lo = std::min(lo, c - reach(c, t));
      hi = std::max(hi, c + reach(c, t));
    }
    const double span = hi - lo;
    if (!(span > 0.0) || !std::isfinite(span)) return;  // no finite query, or overflow
    const double w = std::max(1.02 * t, span / static_cast<double>(most - 1));
    lo_[d] = lo;
    inv_w_[d] = 1.0 / w;
    const double top = std::floor(span * inv_w_[d]) + 1.0;
    cells_[d] = static_cast<std::size_t>(std::min(top, static_cast<double>(most)));
    top_[d] = static_cast<double>(cells_[d]);
  }

  /// Interior cell of coordinate @p v along @p d, clamped (the arithmetic of padded()).
  [[nodiscard]] std::uint32_t cell(std::size_t d, double v) const {
    const double c = (v - lo_[d]) * inv_w_[d];
    if (!(c > 0.0)) return 0;
    return static_cast<std::uint32_t>(std::min(c, top_[d] - 1.0));
  }

  /// The interior cells a query at (@p qx, @p qy) must be listed in.
  [[nodiscard]] Range cover(double qx, double qy, const std::array<double, 2>& t) const {
    Range r;
    const std::array<double, 2> q{qx, qy};
    for (std::size_t d = 0; d < 2; ++d) {
      if (cells_[d] == 1) {
        r.hi[d] = 1;
        continue;
      }
      if (!std::isfinite(q[d])) return Range{};
      r.lo[d] = cell(d, q[d] - reach(q[d], t[d]));
      r.hi[d] = cell(d, q[d] + reach(q[d], t[d])) + 1;
    }
    return r;
  }
};

}  // namespace afford::detail
