// SPDX-License-Identifier: MIT
/// @file
/// reproduce's cells (experiment.hpp's CellResult) as MPI byte blobs, every
/// field bit for bit, so a cell computed on another rank is the cell rank 0
/// would have computed (docs/distributed.md, "reproduce").
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "../experiment.hpp"
#include "afford/core/error.hpp"
#include "bytes.hpp"
#include "evaluate.hpp"

namespace afford::cli::mpi {

/// Appends every field of @p c to @p w.
inline void write_cell(ByteWriter& w, const CellResult& c) {
  w.str(c.set).str(c.relation).u64(c.sigma);
  w.u64(c.curve.points.size());
  for (const auto& p : c.curve.points) {
    w.f64(p.tau).f64(p.avg1).f64(p.avg2).f64(p.coverage).u64(p.objects_selected);
    w.u64(p.candidates_selected);
  }
  w.f64(c.curve.random).u64(c.curve.objects).u64(c.curve.candidates);
  w.u64(c.predictions.size());
  for (const auto& p : c.predictions) write_predictions(w, p);
  w.f64(c.direct_avg1).f64(c.direct_avg2).f64(c.direct_coverage).u64(c.direct_proposals);
  w.f64(c.direct_tau).f64(c.direct_pooled).u64(c.db_particles[0]).u64(c.db_particles[1]);
  w.str(c.thresholds).u64(c.selected.size());
  for (const auto& s : c.selected) {
    w.i64(s.test_fold).f64(s.multiplier).u64(s.voting_particles).f64(s.inner_avg1);
    w.f64(s.inner_tau).f64(s.inner_rank_level).f64(s.inner_pooled_level);
    w.f64(s.inner_gated_tau).f64(s.inner_gated_rank_level);
    w.f64(s.inner_fused_tau).f64(s.inner_fused_rank_level);
    w.str(s.scores).u64(s.from_cache ? 1U : 0U);
  }
  w.f64(c.seconds).u64(c.supports.size());
  for (const double v : c.supports) w.f64(v);
  w.u64(c.probabilities.size());
  for (const double v : c.probabilities) w.f64(v);
  w.u64(c.relative_actions.size());
  for (const auto& a : c.relative_actions) {
    const Eigen::Matrix4d& m = a.T_relation_action.matrix();
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 4; ++k) w.f64(m(r, k));
    }
    w.i64(a.kind).f64(a.probability).f64(a.support);
  }
}

/// Reads what write_cell() wrote.
/// @throws afford::io_error when the blob is damaged.
inline CellResult read_cell(ByteReader& r) {
  CellResult c;
  c.set = r.str();
  c.relation = r.str();
  c.sigma = static_cast<std::size_t>(r.u64());
  c.curve.points.resize(static_cast<std::size_t>(r.u64()));
  for (auto& p : c.curve.points) {
    p.tau = r.f64();
    p.avg1 = r.f64();
    p.avg2 = r.f64();
    p.coverage = r.f64();
    p.objects_selected = static_cast<std::size_t>(r.u64());
    p.candidates_selected = static_cast<std::size_t>(r.u64());
  }
  c.curve.random = r.f64();
  c.curve.objects = static_cast<std::size_t>(r.u64());
  c.curve.candidates = static_cast<std::size_t>(r.u64());
  c.predictions.resize(static_cast<std::size_t>(r.u64()));
  for (auto& p : c.predictions) p = read_predictions(r);
  c.direct_avg1 = r.f64();
  c.direct_avg2 = r.f64();
  c.direct_coverage = r.f64();
  c.direct_proposals = static_cast<std::size_t>(r.u64());
  c.direct_tau = r.f64();
  c.direct_pooled = r.f64();
  c.db_particles[0] = static_cast<std::size_t>(r.u64());
  c.db_particles[1] = static_cast<std::size_t>(r.u64());
  c.thresholds = r.str();
  c.selected.resize(static_cast<std::size_t>(r.u64()));
  for (auto& s : c.selected) {
    s.test_fold = static_cast<int>(r.i64());
    s.multiplier = r.f64();
    s.voting_particles = static_cast<std::size_t>(r.u64());
    s.inner_avg1 = r.f64();
    s.inner_tau = r.f64();
    s.inner_rank_level = r.f64();
    s.inner_pooled_level = r.f64();
    s.inner_gated_tau = r.f64();
    s.inner_gated_rank_level = r.f64();
    s.inner_fused_tau = r.f64();
    s.inner_fused_rank_level = r.f64();
    s.scores = r.str();
    s.from_cache = r.u64() != 0;
  }
  c.seconds = r.f64();
  c.supports.resize(static_cast<std::size_t>(r.u64()));
  for (auto& v : c.supports) v = r.f64();
  c.probabilities.resize(static_cast<std::size_t>(r.u64()));
  for (auto& v : c.probabilities) v = r.f64();
  c.relative_actions.resize(static_cast<std::size_t>(r.u64()));
  for (auto& a : c.relative_actions) {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    for (int i = 0; i < 3; ++i) {
      for (int k = 0; k < 4; ++k) m(i, k) = r.f64();
    }
    a.T_relation_action.matrix() = m;
    a.kind = static_cast<int>(r.i64());
    a.probability = r.f64();
    a.support = r.f64();
  }
  return c;
}

/// @p c as one blob.
[[nodiscard]] inline std::string cell_bytes(const CellResult& c) {
  ByteWriter w;
  write_cell(w, c);
  return w.take();
}

/// The cell of cell_bytes().
/// @throws afford::io_error when the blob is damaged.
[[nodiscard]] inline CellResult cell_from_bytes(std::string_view bytes) {
  ByteReader r(bytes);
  CellResult c = read_cell(r);
  if (!r.done()) throw io_error("MPI result blob: trailing bytes after a cell");
  return c;
}

}  // namespace afford::cli::mpi
