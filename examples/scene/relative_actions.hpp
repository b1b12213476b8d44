// SPDX-License-Identifier: MIT
/// @file
/// The relative-action scatter of Fig. 25 (afford::RelativeAction, from
/// afford/evaluation/relative_action_map.hpp) drawn in 3D: a PLY scene a
/// viewer such as MeshLab opens. It lives with the programs because the
/// evaluation layer judges predictions and draws nothing.
#pragma once

#include <Eigen/Geometry>
#include <vector>

#include "afford/evaluation/relative_action_map.hpp"
#include "afford/geometry/io.hpp"

namespace afford::scene {

/// Adds the scatter to a PLY scene: the feature's frame at the origin and
/// each action as a short segment along its approach direction, ending at
/// the action's position, coloured red (P = 0) → green (P = 1).
inline void add_relative_actions(afford::PlyScene& scene,
                                 const std::vector<RelativeAction>& actions,
                                 double segment_length = 0.01) {
  scene.add_frame(Eigen::Isometry3d::Identity(), 0.03);
  for (const auto& a : actions) {
    const Eigen::Vector3d p = a.T_relation_action.translation();
    const Eigen::Vector3d z = a.T_relation_action.linear().col(2);
    scene.add_segment(p - segment_length * z, p, red_to_green(a.probability));
  }
}

}  // namespace afford::scene
