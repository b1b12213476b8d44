// SPDX-License-Identifier: MIT
/// @file
/// `afford learn` over MPI ranks: each rank senses its objects and makes
/// their candidates, the simulation is spread over all ranks in chunks
/// (mpi/simulation.hpp, through the shared cache), and each rank makes its
/// objects' particles (Alg. 1); rank 0 gathers the particles, bit for bit,
/// and looks the database up in the cache; on a miss each rank runs stage
/// 1 of the two-stage analysis on its own objects (stage_one()), and rank 0
/// the pooled stage 2 over every object's stage-1 result, then writes the DB.
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "afford/action/grasp.hpp"
#include "afford/core/error.hpp"
#include "afford/core/parallel.hpp"
#include "afford/learning/particle.hpp"
#include "afford/learning/two_stage.hpp"
#include "afford/pipeline/object.hpp"
#include "afford/pipeline/pipeline.hpp"
#include "bytes.hpp"
#include "grasp_bytes.hpp"
#include "ranks.hpp"
#include "simulation.hpp"
#include "spread.hpp"

namespace afford::cli::mpi {

/// Appends @p p (every field) to @p w.
template <FeatureRelation R>
void write_particle(ByteWriter& w, const Particle<R, Grasp>& p) {
  for (Eigen::Index j = 0; j < p.parameters.size(); ++j) w.f64(p.parameters[j]);
  w.f64(p.position.x()).f64(p.position.y()).f64(p.position.z());
  w.f64(p.rotation.w()).f64(p.rotation.x()).f64(p.rotation.y()).f64(p.rotation.z());
  w.i64(p.kind).f64(p.evaluation).u64(p.relation_index).u64(p.action_index).i64(p.object);
}

/// Reads what write_particle() wrote.
template <FeatureRelation R>
Particle<R, Grasp> read_particle(ByteReader& r) {
  Particle<R, Grasp> p;
  for (Eigen::Index j = 0; j < p.parameters.size(); ++j) p.parameters[j] = r.f64();
  const double x = r.f64(), y = r.f64(), z = r.f64();
  p.position = Eigen::Vector3d(x, y, z);
  const double qw = r.f64(), qx = r.f64(), qy = r.f64(), qz = r.f64();
  p.rotation = Eigen::Quaterniond(qw, qx, qy, qz);
  p.kind = static_cast<int>(r.i64());
  p.evaluation = r.f64();
  p.relation_index = static_cast<std::uint32_t>(r.u64());
  p.action_index = static_cast<std::uint32_t>(r.u64());
  p.object = static_cast<std::int32_t>(r.i64());
  return p;
}

/// Pipeline::prepare() and Pipeline::particles<R>() of every object over
/// @p ranks (over config.options.threads threads on each): the candidates
/// of object i made on rank i mod N, their simulation spread in chunks of
/// one candidate frame over all ranks (spread_simulation(), for balance),
/// the particles of object i made again on rank i mod N, which holds its
/// perception. On rank 0, the objects' grasps, dropped_grasps and
/// grasps_from_cache are filled in as a local prepare() would and the
/// particles of every object are returned in object order; elsewhere those
/// of the rank's own objects (the others' stay empty), for stage 1.
/// Their point clouds, sub-features and surflings stay on the rank that
/// made them (learn needs only grasps and particles afterwards), unless
/// training frames are given: then every rank senses every object, to
/// split its candidates into test and training ones (Pipeline::keep_candidates()).
/// @param done progress after each simulated chunk of this rank (see spread())
/// @throws rank_failure (on every rank) when an object fails on any rank
template <FeatureRelation R, class P, class Done>
std::vector<std::vector<Particle<R, Grasp>>> spread_particles(const Ranks& ranks, const P& config,
                                                              std::vector<PipelineObject>& objects,
                                                              std::size_t sigma,
                                                              const LearnOptions& learn,
                                                              Done&& done) {
  const unsigned threads = config.options.threads;
  SimulatedCandidates sim = spread_simulation(
      ranks, config, objects,
      [&](PipelineObject& o) {
        config.sense_and_extract(o);
        return config.simulated_candidates(o);
      },
      done, threads, 2 * config.options.candidates.rotations, true);
  // Splitting the test and the training candidates needs the surflings of
  // the objects another rank sensed (only with training frames given).
  if (config.options.training_frames) {
    parallel_for(
        objects.size(),
        [&](std::size_t i) {
          if (objects[i].subfeatures.empty()) config.sense_and_extract(objects[i]);
        },
        threads, 1);
  }
  // As Pipeline::prepare(): the grasps with a verdict usable for training.
  for (std::size_t i = 0; i < objects.size(); ++i) {
    config.keep_candidates(objects[i], std::move(sim.grasps[i]), sim.from_cache[i]);
  }
  std::vector<std::vector<Particle<R, Grasp>>> out(objects.size());
  const std::vector<std::string> blobs = spread(
      ranks, objects.size(), [&](std::size_t i) { return "object '" + objects[i].name + "'"; },
      [&](std::size_t i) {
        out[i] = config.template particles<R>(objects[i], sigma, learn);
        ByteWriter w;
        w.u64(out[i].size());
        for (const auto& p : out[i]) write_particle<R>(w, p);
        return w.take();
      },
      [](std::size_t, std::size_t, std::size_t) {}, threads);
  if (!ranks.root()) return out;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    if (owner(i, ranks.size()) == ranks.rank()) continue;  // made here
    ByteReader r(blobs[i]);
    out[i].resize(static_cast<std::size_t>(r.u64()));
    for (auto& p : out[i]) p = read_particle<R>(r);
    if (!r.done()) throw io_error("MPI result blob: trailing bytes");
  }
  return out;
}

/// Appends @p s (every field) to @p w.
template <FeatureRelation R>
void write_stage_one(ByteWriter& w, const StageOneResult<R>& s) {
  for (Eigen::Index d = 0; d < s.thresholds.size(); ++d) w.f64(s.thresholds[d]);
  w.u64(s.neighbourhoods.size());
  for (const auto& n : s.neighbourhoods) w.u64(n.support).f64(n.probability);
  w.f64(s.minimum_support).u64(s.survivors);
  w.str(std::string_view(reinterpret_cast<const char*>(s.keep.data()), s.keep.size()));
}

/// Reads what write_stage_one() wrote.
/// @throws afford::io_error when the blob is damaged.
template <FeatureRelation R>
StageOneResult<R> read_stage_one(ByteReader& r) {
  StageOneResult<R> s;
  for (Eigen::Index d = 0; d < s.thresholds.size(); ++d) s.thresholds[d] = r.f64();
  s.neighbourhoods.resize(static_cast<std::size_t>(r.u64()));
  for (auto& n : s.neighbourhoods) {
    n.support = static_cast<std::uint32_t>(r.u64());
    n.probability = r.f64();
  }
  s.minimum_support = r.f64();
  s.survivors = static_cast<std::size_t>(r.u64());
  const std::string keep = r.str();
  s.keep.assign(keep.begin(), keep.end());
  if (s.keep.size() != s.neighbourhoods.size()) {
    throw io_error("MPI result blob: a stage-1 keep mask of the wrong length");
  }
  return s;
}

/// The two-stage analysis of learn over @p ranks: on rank 0 the model
/// Pipeline::learn_from_particles() makes (database, cache entry), elsewhere
/// nothing. Every rank calls it with spread_particles()'s result.
///  1. Rank 0 alone runs @p before() (--dump-particles, a note) and
///     Pipeline::learn_from_cache(); every rank learns the outcome
///     (on_root()). A cache hit, or a threshold scope whose stage 1 needs
///     every particle (global: rank 0 runs the whole analysis), ends the
///     ranks' part here, with no stage-1 work.
///  2. Otherwise object i's stage 1 (Pipeline::stage_one()) on rank i mod
///     N, which holds its particles, over config.options.threads threads;
///     the results travel to rank 0 bit for bit (write_stage_one()).
///  3. Rank 0: stage 2 over every object's stage-1 result
///     (Pipeline::learn_from_stage_one()), after the last collective.
/// @throws rank_failure (on every rank) when 1 fails on rank 0 or a stage 1
/// fails on any rank; 3's errors on rank 0 alone (no rank waits for it).
template <FeatureRelation R, class P, class Before>
std::optional<LearnedModel<R>> spread_learning(
    const Ranks& ranks, const P& config, const std::vector<PipelineObject>& objects,
    const std::vector<std::vector<Particle<R, Grasp>>>& particles, const LearnOptions& learn,
    Before&& before) {
  LearnedModel<R> model;
  const std::string decision = on_root(ranks, [&] {
    before();
    model = config.template learn_from_cache<R>(particles, learn);
    if (model.from_cache) return std::string("done");
    if (config.two_stage_options(learn).scope == ThresholdScope::global) {
      model = config.template learn_from_particles<R>(particles, learn);
      return std::string("done");
    }
    return std::string("stage one");
  });
  if (decision == "done") {
    if (!ranks.root()) return std::nullopt;
    return model;
  }
  const std::vector<std::string> blobs = spread(
      ranks, objects.size(), [&](std::size_t i) { return "object '" + objects[i].name + "'"; },
      [&](std::size_t i) {
        ByteWriter w;
        write_stage_one<R>(w, config.template stage_one<R>(
                                  std::span<const Particle<R, Grasp>>(particles[i]), learn));
        return w.take();
      },
      [](std::size_t, std::size_t, std::size_t) {}, config.options.threads);
  if (!ranks.root()) return std::nullopt;
  std::vector<StageOneResult<R>> first;
  for (const auto& b : blobs) {
    ByteReader r(b);
    first.push_back(read_stage_one<R>(r));
    if (!r.done()) throw io_error("MPI result blob: trailing bytes after a stage-1 result");
  }
  return config.template learn_from_stage_one<R>(std::move(model), particles, std::move(first),
                                                 learn);
}

}  // namespace afford::cli::mpi
