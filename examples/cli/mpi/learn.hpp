// SPDX-License-Identifier: MIT
/// @file
/// `afford learn` over MPI ranks: each rank prepares its objects (sense,
/// features, candidates, simulation through the shared cache) and makes
/// their particles (Alg. 1); rank 0 gathers the grasps and particles, bit
/// for bit, and alone runs the pooled two-stage analysis and writes the DB.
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
#include "ranks.hpp"
#include "spread.hpp"

namespace afford::cli::mpi {

/// Appends @p g (pose matrix, template, outcome, source) to @p w.
inline void write_grasp(ByteWriter& w, const Grasp& g) {
  const Eigen::Matrix4d& m = g.T_world_gripper.matrix();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) w.f64(m(r, c));
  }
  w.u64(static_cast<std::uint64_t>(g.gripper)).u64(static_cast<std::uint64_t>(g.outcome));
  w.u64(g.source);
}

/// Reads what write_grasp() wrote.
/// @throws afford::io_error for a template or outcome out of range.
inline Grasp read_grasp(ByteReader& r) {
  Grasp g;
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int c = 0; c < 4; ++c) m(i, c) = r.f64();
  }
  g.T_world_gripper.matrix() = m;
  const std::uint64_t t = r.u64(), o = r.u64();
  if (t > 1 || o > static_cast<std::uint64_t>(GraspOutcome::unevaluated)) {
    throw io_error("MPI result blob: bad grasp template or outcome");
  }
  g.gripper = static_cast<GripperTemplate>(t);
  g.outcome = static_cast<GraspOutcome>(o);
  g.source = static_cast<std::uint32_t>(r.u64());
  return g;
}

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

/// Pipeline::prepare() and Pipeline::particles<R>() of every object, the
/// objects spread over @p ranks (over config.options.threads threads on
/// each). On rank 0, the objects' grasps, dropped_grasps and
/// grasps_from_cache are filled in as a local prepare() would and the
/// particles are returned in object order; elsewhere the result is empty.
/// Their point clouds, sub-features and surflings stay on the rank that
/// made them (learn needs only grasps and particles afterwards).
/// @param done progress after each object of this rank (see spread())
/// @throws rank_failure (on every rank) when an object fails on any rank
template <FeatureRelation R, class P, class Done>
std::vector<std::vector<Particle<R, Grasp>>> spread_particles(const Ranks& ranks, const P& config,
                                                              std::vector<PipelineObject>& objects,
                                                              std::size_t sigma,
                                                              const LearnOptions& learn,
                                                              Done&& done) {
  const std::vector<std::string> blobs = spread(
      ranks, objects.size(), [&](std::size_t i) { return "object '" + objects[i].name + "'"; },
      [&](std::size_t i) {
        PipelineObject& o = objects[i];
        config.prepare(o, 1, true);
        const auto particles = config.template particles<R>(o, sigma, learn);
        ByteWriter w;
        w.u64(o.grasps.size());
        for (const auto& g : o.grasps) write_grasp(w, g);
        w.u64(o.dropped_grasps).u64(o.grasps_from_cache ? 1U : 0U).u64(particles.size());
        for (const auto& p : particles) write_particle<R>(w, p);
        return w.take();
      },
      done, config.options.threads);
  std::vector<std::vector<Particle<R, Grasp>>> out;
  if (!ranks.root()) return out;
  out.resize(objects.size());
  for (std::size_t i = 0; i < objects.size(); ++i) {
    ByteReader r(blobs[i]);
    PipelineObject& o = objects[i];
    o.grasps.resize(static_cast<std::size_t>(r.u64()));
    for (auto& g : o.grasps) g = read_grasp(r);
    o.dropped_grasps = static_cast<std::size_t>(r.u64());
    o.grasps_from_cache = r.u64() != 0;
    out[i].resize(static_cast<std::size_t>(r.u64()));
    for (auto& p : out[i]) p = read_particle<R>(r);
    if (!r.done()) throw io_error("MPI result blob: trailing bytes");
  }
  return out;
}

}  // namespace afford::cli::mpi
