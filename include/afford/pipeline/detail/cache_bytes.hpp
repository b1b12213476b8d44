// SPDX-License-Identifier: MIT
/// @file
/// The pipeline's cache bytes (pipeline/pipeline.hpp): the hashes its keys
/// are made of (meshes, grasps, particles) and the verdicts of simulated
/// grasps as stored and read back. No stability promise beyond the keys.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "afford/action/grasp.hpp"
#include "afford/core/hash.hpp"
#include "afford/geometry/triangle_mesh.hpp"
#include "afford/learning/particle.hpp"
#include "afford/perception/relations.hpp"

namespace afford::detail::pipeline {

inline void hash_mesh(Fnv1a& h, const TriangleMesh& mesh) {
  h.u64(mesh.vertices.size());
  for (const auto& v : mesh.vertices) h.f64(v.x()).f64(v.y()).f64(v.z());
  h.u64(mesh.faces.size());
  for (const auto& f : mesh.faces) h.u64(f[0]).u64(f[1]).u64(f[2]);
}

inline void hash_grasps(Fnv1a& h, std::span<const Grasp> grasps) {
  h.u64(grasps.size());
  for (const auto& g : grasps) {
    const Eigen::Matrix4d& m = g.T_world_gripper.matrix();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) h.f64(m(r, c));
    }
    h.u64(static_cast<std::uint64_t>(g.gripper));
  }
}

template <FeatureRelation R>
void hash_particles(Fnv1a& h, const std::vector<std::vector<Particle<R, Grasp>>>& objects) {
  h.u64(objects.size());
  for (const auto& o : objects) {
    h.u64(o.size());
    for (const auto& p : o) {
      for (Eigen::Index j = 0; j < p.parameters.size(); ++j) h.f64(p.parameters[j]);
      h.f64(p.position.x()).f64(p.position.y()).f64(p.position.z());
      h.f64(p.rotation.w()).f64(p.rotation.x()).f64(p.rotation.y()).f64(p.rotation.z());
      h.u64(static_cast<std::uint64_t>(p.kind)).f64(p.evaluation);
      // Stored in the database (and used by voting's back-projection).
      h.u64(p.relation_index).u64(p.action_index).u64(static_cast<std::uint64_t>(p.object));
    }
  }
}

/// Verdicts as cache bytes: per grasp, its outcome (one byte) and its
/// reason (GraspResult::reason) up to a newline.
inline std::string verdict_bytes(std::span<const Grasp> grasps,
                                 std::span<const std::string> reasons) {
  std::string out;
  for (std::size_t i = 0; i < grasps.size(); ++i) {
    out.push_back(static_cast<char>(grasps[i].outcome));
    out += reasons[i];
    out.push_back('\n');
  }
  return out;
}

/// Reads verdict_bytes() into @p grasps and @p reasons; false (nothing
/// written) unless the bytes hold exactly one valid verdict per grasp.
inline bool read_verdicts(std::string_view bytes, std::span<Grasp> grasps,
                          std::vector<std::string>& reasons) {
  std::vector<GraspOutcome> outcomes;
  std::vector<std::string> why;
  std::size_t at = 0;
  while (at < bytes.size() && outcomes.size() < grasps.size()) {
    const auto b = static_cast<unsigned char>(bytes[at]);
    const std::size_t nl = bytes.find('\n', at + 1);
    if (b > static_cast<unsigned char>(GraspOutcome::unevaluated) || nl == std::string_view::npos) {
      return false;
    }
    outcomes.push_back(static_cast<GraspOutcome>(b));
    why.emplace_back(bytes.substr(at + 1, nl - at - 1));
    at = nl + 1;
  }
  if (outcomes.size() != grasps.size() || at != bytes.size()) return false;
  for (std::size_t i = 0; i < grasps.size(); ++i) grasps[i].outcome = outcomes[i];
  reasons = std::move(why);
  return true;
}

}  // namespace afford::detail::pipeline
