// SPDX-License-Identifier: MIT
/// @file
/// Internal: the queries of a group listed by the cells of a fixed x–y–z
/// lattice (Lattice, shared by the index and every group), so a database
/// point, whose cell key the index computes once when it is built, is
/// tested only against the queries of its kind whose threshold box can hold
/// it. Conservative by construction: a point within t of a query (as
/// |Δ| < t decides on doubles) always has the key of a cell that lists the
/// query; the caller's exact test decides. A group lists its queries in a
/// small hash table over the keys of the cells they cover (no clearing per
/// group: entries carry the group's stamp), so a lookup is one multiply and
/// usually one probe. Keys are 32-bit mixes of (kind slot, cell x, y, z):
/// two cells sharing a key share their queries, which can only add
/// candidates, never lose one. A table entry holds copies of its queries'
/// x, y, z four by four (Quad), padded to a multiple of four (the padding
/// is NaN, never within t), so the caller tests four at a time and a cell's
/// loop mostly runs once (a predictable branch). No stability promise.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

namespace afford::detail {

/// The fixed x–y–z lattice of cell width w = 2.1·t per axis (one cell on an
/// axis whose t is not finite and positive): cell(v) = ⌊fl(v / w)⌋ clamped
/// to ±2³⁰ (monotone in v, so a query's cover is a range of cells), and the
/// 32-bit key of a cell with a kind slot.
class Lattice {
 public:
  Lattice() = default;
  explicit Lattice(const std::array<double, 3>& t) {
    for (std::size_t d = 0; d < 3; ++d) {
      inv_w_[d] = (t[d] > 0.0 && std::isfinite(t[d])) ? 1.0 / (width * t[d]) : 0.0;
      t_[d] = t[d];
    }
  }

  /// The cell of coordinate @p v along @p d; NaN: −2³¹ (outside every cover).
  [[nodiscard]] std::int32_t cell(std::size_t d, double v) const {
    double c = v * inv_w_[d];
    if (inv_w_[d] == 0.0) c = 0.0 * v;  // one cell (NaN stays NaN)
    if (c != c) return std::numeric_limits<std::int32_t>::min();
    c = std::clamp(c, -bound, bound);
    return static_cast<std::int32_t>(std::floor(c));
  }

  /// The key of cell (@p cx, @p cy, @p cz) of kind slot @p slot.
  [[nodiscard]] static std::uint32_t key(std::uint32_t slot, std::int32_t cx, std::int32_t cy,
                                         std::int32_t cz) {
    std::uint32_t h = static_cast<std::uint32_t>(cx) * 0x85ebca6bU;
    h ^= std::rotl(static_cast<std::uint32_t>(cy) * 0xc2b2ae35U, 13);
    h ^= std::rotl(static_cast<std::uint32_t>(cz) * 0x165667b1U, 23);
    h ^= slot * 0x27d4eb2fU;
    h ^= h >> 16U;
    h *= 0x7feb352dU;
    h ^= h >> 15U;
    return h;
  }

  /// The key of a point at (@p x, @p y, @p z) of kind slot @p slot.
  [[nodiscard]] std::uint32_t point_key(double x, double y, double z, std::uint32_t slot) const {
    return key(slot, cell(0, x), cell(1, y), cell(2, z));
  }

  /// The cells [lo, hi] along @p d that a query at @p v must be listed in:
  /// those of v ± (t by 2 % plus the rounding of coordinates of magnitude
  /// |v|), so fl(|p − v|) < t implies cell(p) inside. False when v is not
  /// finite (no point is within a finite t of it).
  [[nodiscard]] bool cover(std::size_t d, double v, std::int32_t& lo, std::int32_t& hi) const {
    if (!std::isfinite(v)) return false;
    if (inv_w_[d] == 0.0) {
      lo = hi = 0;
      return true;
    }
    const double reach = 1.02 * t_[d] + 1e-15 * std::fabs(v);
    lo = cell(d, v - reach);
    hi = cell(d, v + reach);
    return true;
  }

 private:
  static constexpr double bound = 0x1p30;
  /// Cell width in thresholds: a query's cover (2.04·t wide) spans two
  /// cells per axis (measured best of 1.02, 2.1 and 3.1 on BM_Vote, x–y).
  static constexpr double width = 2.1;
  std::array<double, 3> inv_w_{};
  std::array<double, 3> t_{};
};

/// The queries of a group by the lattice cells they cover: entries
/// start, …, end − 1 of a table slot are the queries query[k] at
/// (x[k], y[k], z[k]) listed under that slot's key.
class QueryGrid {
 public:
  /// Four entries: queries query[k] at (x[k], y[k], z[k]), k < 4 (a
  /// padding entry: NaN coordinates, query 0).
  struct alignas(32) Quad {
    std::array<double, 4> x;
    std::array<double, 4> y;
    std::array<double, 4> z;
    std::array<std::uint32_t, 4> query;
  };

  /// The entries of one cell key: quads [quad, quad + quads) (quad is
  /// never null: with quads = 0 it points to NaN entries).
  struct Entries {
    const Quad* quad;
    std::size_t quads;
  };

  /// Lists queries with coordinates @p x, @p y, @p z and kind slot @p slot
  /// (one each per query; a slot >= @p slots: listed nowhere) in the cells
  /// of @p lattice they cover.
  void build(std::span<const double> x, std::span<const double> y, std::span<const double> z,
             std::span<const std::uint32_t> slot, std::size_t slots, const Lattice& lattice) {
    const std::size_t n = x.size();
    // The covers, and the table sized for them (load factor <= 1/8: few probes past a taken slot).
    cover_.clear();
    std::size_t cells = 0;
    for (std::size_t g = 0; g < n; ++g) {
      Cover c{};
      c.query = static_cast<std::uint32_t>(g);
      c.slot = slot[g];
      if (slot[g] >= slots || !lattice.cover(0, x[g], c.lo[0], c.hi[0]) ||
          !lattice.cover(1, y[g], c.lo[1], c.hi[1]) || !lattice.cover(2, z[g], c.lo[2], c.hi[2])) {
        continue;
      }
      cells += static_cast<std::size_t>(c.hi[0] - c.lo[0] + 1) *
               static_cast<std::size_t>(c.hi[1] - c.lo[1] + 1) *
               static_cast<std::size_t>(c.hi[2] - c.lo[2] + 1);
      cover_.push_back(c);
    }
    total_ = 0;
    if (cover_.empty()) return;
    const std::size_t size = std::bit_ceil(std::max<std::size_t>(16, 8 * cells));
    if (table_.size() < size) table_.resize(size);
    shift_ = 32U - static_cast<unsigned>(std::countr_zero(size));
    if (++stamp_ == 0) {  // wrapped: every entry is stale
      std::fill(table_.begin(), table_.end(), Slot{});
      stamp_ = 1;
    }
    // List each query under its cells' keys (counting per key, remembering
    // the slot), then lay the entries out, padded to a multiple of 4, and
    // write them in listing order.
    live_.clear();
    listed_.clear();
    for_covers([&](Slot& sl, std::uint32_t h, std::uint32_t query) {
      ++sl.end;
      listed_.push_back({h, query});
    });
    std::uint32_t next = 4;  // quad 0: the NaN quad of near()'s free slots
    for (const std::uint32_t h : live_) {
      Slot& sl = table_[h];
      const std::uint32_t count = sl.end;
      sl.begin = sl.fill = next;
      next += (count + 3U) & ~3U;
      sl.end = next;
    }
    total_ = next;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const std::array<double, 4> nans{nan, nan, nan, nan};
    quad_.assign(total_ / 4, Quad{nans, nans, nans, {0, 0, 0, 0}});
    for (const auto& [h, g] : listed_) {
      const std::uint32_t k = table_[h].fill++;
      Quad& e = quad_[k / 4];
      e.x[k % 4] = x[g];
      e.y[k % 4] = y[g];
      e.z[k % 4] = z[g];
      e.query[k % 4] = g;
    }
  }

  /// The queries that may hold a point whose Lattice::point_key is @p key;
  /// none when no query is listed under it (quads = 0, and quad then points
  /// to a quad of NaN entries, so a caller may test one quad without
  /// asking). The usual cases (the key's home slot holds it, or is free)
  /// without a branch; a probe past a slot taken by another key loops.
  [[nodiscard]] Entries near(std::uint32_t key) const {
    std::size_t h = slot_of(key);
    const std::size_t mask = (std::size_t{1} << (32U - shift_)) - 1;
    // One test (not two short-circuit branches): live with another key.
    while ((static_cast<unsigned>(table_[h].stamp == stamp_) &
            static_cast<unsigned>(table_[h].key != key)) != 0U) {
      h = (h + 1) & mask;
    }
    const Slot& s = table_[h];
    // Live (so with this key): its entries; free: none (masked to 0).
    const std::uint32_t live = 0U - static_cast<std::uint32_t>(s.stamp == stamp_);
    return {quad_.data() + (s.begin & live) / 4, ((s.end - s.begin) & live) / 4};
  }

  /// True when no query is listed anywhere.
  [[nodiscard]] bool empty() const { return total_ == 0; }

 private:
  struct Cover {
    std::array<std::int32_t, 3> lo{};
    std::array<std::int32_t, 3> hi{};  ///< inclusive
    std::uint32_t query = 0;
    std::uint32_t slot = 0;
  };
  /// One key of the group: its entries [begin, end) (fill: the next free one
  /// while they are written; last: 1 + the query listed last, so a query
  /// whose cells share a key is listed once); live iff stamp is the group's.
  struct Slot {
    std::uint32_t key = 0;
    std::uint32_t stamp = 0;
    std::uint32_t begin = 0;
    std::uint32_t end = 0;
    std::uint32_t fill = 0;
    std::uint32_t last = 0;
  };

  std::vector<Cover> cover_;
  std::vector<Slot> table_;
  std::vector<std::uint32_t> live_;  ///< the group's slots, in order of first use
  std::uint32_t stamp_ = 0;
  unsigned shift_ = 28;
  std::uint32_t total_ = 0;
  std::vector<Quad> quad_;                            ///< the entries, four by four
  std::vector<std::array<std::uint32_t, 2>> listed_;  ///< (slot, query) per listing

  [[nodiscard]] std::size_t slot_of(std::uint32_t key) const {
    return static_cast<std::size_t>((key * 0x9e3779b1U) >> shift_);
  }

  /// fn(slot, slot index, query) once per key of the cells of each cover,
  /// the key's slot found (or claimed, count 0, into live_) in the table.
  /// A cover of at most 2 × 2 cells and one z cell (the usual one) is listed
  /// as its four corners (a repeated corner is the same key, listed once),
  /// with no loop whose length depends on the query.
  template <class Fn>
  void for_covers(Fn&& fn) {
    const std::size_t mask = (std::size_t{1} << (32U - shift_)) - 1;
    auto list = [&](const Cover& c, std::uint32_t key) {
      std::size_t h = slot_of(key);
      while (table_[h].stamp == stamp_ && table_[h].key != key) h = (h + 1) & mask;
      Slot& sl = table_[h];
      if (sl.stamp != stamp_) {
        sl = Slot{key, stamp_, 0, 0, 0, 0};
        live_.push_back(static_cast<std::uint32_t>(h));
      }
      if (sl.last == c.query + 1) return;
      sl.last = c.query + 1;
      fn(sl, static_cast<std::uint32_t>(h), c.query);
    };
    for (const Cover& c : cover_) {
      if (c.hi[0] - c.lo[0] <= 1 && c.hi[1] - c.lo[1] <= 1 && c.hi[2] == c.lo[2]) {
        list(c, Lattice::key(c.slot, c.lo[0], c.lo[1], c.lo[2]));
        list(c, Lattice::key(c.slot, c.hi[0], c.lo[1], c.lo[2]));
        list(c, Lattice::key(c.slot, c.lo[0], c.hi[1], c.lo[2]));
        list(c, Lattice::key(c.slot, c.hi[0], c.hi[1], c.lo[2]));
        continue;
      }
      for (std::int32_t cz = c.lo[2]; cz <= c.hi[2]; ++cz) {
        for (std::int32_t cy = c.lo[1]; cy <= c.hi[1]; ++cy) {
          for (std::int32_t cx = c.lo[0]; cx <= c.hi[0]; ++cx) {
            list(c, Lattice::key(c.slot, cx, cy, cz));
          }
        }
      }
    }
  }
};

}  // namespace afford::detail
