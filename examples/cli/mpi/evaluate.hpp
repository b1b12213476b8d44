// SPDX-License-Identifier: MIT
/// @file
/// `afford evaluate` over MPI ranks: object i is prepared (sensing,
/// features, candidates, simulation through the shared cache) and voted on
/// (Alg. 3) by rank i mod N; rank 0 gathers the predictions, bit for bit,
/// and alone computes the curve and writes the files.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "afford/core/error.hpp"
#include "afford/evaluation/curves.hpp"
#include "afford/pipeline/object.hpp"
#include "bytes.hpp"
#include "ranks.hpp"
#include "spread.hpp"

namespace afford::cli::mpi {

/// Appends @p p (name, each prediction or none, each E) to @p w.
inline void write_predictions(ByteWriter& w, const ObjectPredictions& p) {
  w.str(p.name).u64(p.predicted.size());
  for (const auto& q : p.predicted) w.u64(q ? 1U : 0U).f64(q ? *q : 0.0);
  w.u64(p.evaluated.size());
  for (const double e : p.evaluated) w.f64(e);
}

/// Reads what write_predictions() wrote.
inline ObjectPredictions read_predictions(ByteReader& r) {
  ObjectPredictions p;
  p.name = r.str();
  p.predicted.resize(static_cast<std::size_t>(r.u64()));
  for (auto& q : p.predicted) {
    const bool has = r.u64() != 0;
    const double v = r.f64();
    if (has) q = v;
  }
  p.evaluated.resize(static_cast<std::size_t>(r.u64()));
  for (auto& e : p.evaluated) e = r.f64();
  return p;
}

/// predict(i) (prepare and vote on object i, returning its predictions)
/// for every object, object i on rank i mod N, one object at a time per
/// rank: the predictions in object order on rank 0 (empty elsewhere).
/// @param done progress after each object of this rank (see spread())
/// @throws rank_failure (on every rank) naming the rank and the object
template <class Predict, class Done>
std::vector<ObjectPredictions> spread_predictions(const Ranks& ranks,
                                                  const std::vector<PipelineObject>& objects,
                                                  Predict&& predict, Done&& done) {
  const std::vector<std::string> blobs = spread(
      ranks, objects.size(), [&](std::size_t i) { return "object '" + objects[i].name + "'"; },
      [&](std::size_t i) {
        ByteWriter w;
        write_predictions(w, predict(i));
        return w.take();
      },
      done);
  std::vector<ObjectPredictions> out;
  if (!ranks.root()) return out;
  for (const auto& b : blobs) {
    ByteReader r(b);
    out.push_back(read_predictions(r));
    if (!r.done()) throw io_error("MPI result blob: trailing bytes");
  }
  return out;
}

}  // namespace afford::cli::mpi
