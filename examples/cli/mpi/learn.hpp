// SPDX-License-Identifier: MIT
/// @file
/// `afford learn` over MPI ranks: each rank senses its objects and makes
/// their candidates, the simulation is spread over all ranks in chunks
/// (mpi/simulation.hpp, through the shared cache), and each rank makes its
/// objects' particles (Alg. 1); rank 0 gathers the particles, bit for bit,
/// and alone runs the pooled two-stage analysis and writes the DB.
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "afford/action/grasp.hpp"
#include "afford/core/error.hpp"
#include "afford/learning/particle.hpp"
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
/// particles are returned in object order; elsewhere the result is empty.
/// Their point clouds, sub-features and surflings stay on the rank that
/// made them (learn needs only grasps and particles afterwards).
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
        return config.candidates(o);
      },
      done, threads, 2 * config.options.candidates.rotations, true);
  // As Pipeline::prepare(): the grasps with a verdict usable for training.
  for (std::size_t i = 0; i < objects.size(); ++i) {
    objects[i].keep_simulated(sim.grasps[i], sim.from_cache[i]);
  }
  const std::vector<std::string> blobs = spread(
      ranks, objects.size(), [&](std::size_t i) { return "object '" + objects[i].name + "'"; },
      [&](std::size_t i) {
        const auto particles = config.template particles<R>(objects[i], sigma, learn);
        ByteWriter w;
        w.u64(particles.size());
        for (const auto& p : particles) write_particle<R>(w, p);
        return w.take();
      },
      [](std::size_t, std::size_t, std::size_t) {}, threads);
  std::vector<std::vector<Particle<R, Grasp>>> out;
  if (!ranks.root()) return out;
  out.resize(objects.size());
  for (std::size_t i = 0; i < objects.size(); ++i) {
    ByteReader r(blobs[i]);
    out[i].resize(static_cast<std::size_t>(r.u64()));
    for (auto& p : out[i]) p = read_particle<R>(r);
    if (!r.done()) throw io_error("MPI result blob: trailing bytes");
  }
  return out;
}

}  // namespace afford::cli::mpi
