// SPDX-License-Identifier: MIT
/// @file
/// Grasps as MPI byte blobs (mpi/bytes.hpp): the pose matrix by bit
/// pattern, the template, the outcome and the source surfling, so a grasp
/// arrives on another rank exactly as it left.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>

#include "afford/action/grasp.hpp"
#include "afford/core/error.hpp"
#include "bytes.hpp"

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

}  // namespace afford::cli::mpi
