// SPDX-License-Identifier: MIT
/// @file
/// The qualitative view of the paper's §6.3 (Fig. 25): every particle of a
/// learned database drawn with its action expressed in the relation's frame
/// (the feature sits at the origin, its normal along z), coloured by the
/// particle's probability P. Gives a scatter (CSV) and a top-view grid of
/// mean P over the feature's tangent plane; examples/scene/relative_actions.hpp
/// draws the scatter into a PLY scene (evaluation draws nothing).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <limits>
#include <ostream>
#include <string>
#include <vector>

#include "afford/core/atomic_file.hpp"
#include "afford/core/error.hpp"
#include "afford/evaluation/curves.hpp"

namespace afford {

/// One database particle seen from its relation: the action pose in the
/// relation's frame (T_relation_action of eq. 6) with the particle's P and s.
struct RelativeAction {
  Eigen::Isometry3d T_relation_action = Eigen::Isometry3d::Identity();
  int kind = 0;              ///< gripper template
  double probability = 0.0;  ///< P_k (eq. 9)
  double support = 0.0;      ///< s_k (eq. 8)
};

/// A top view (x, y in the relation frame) of mean P over a square grid.
/// Invariant: mean_probability and counts have bins · bins cells, row-major
/// in y (cell (ix, iy) at iy · bins + ix); empty cells have NaN mean.
struct RelativeActionMap {
  double half_extent = 0.0;  ///< the grid spans [−half_extent, half_extent]² metres
  std::size_t bins = 0;      ///< cells per axis
  /// Mean P of the actions whose position falls in the cell (NaN when none);
  /// the z coordinate (height above the feature) is projected away.
  std::vector<double> mean_probability;
  /// Number of actions per cell.
  std::vector<std::size_t> counts;

  /// Centre of cell index @p i along either axis.
  [[nodiscard]] double centre(std::size_t i) const {
    return -half_extent +
           (static_cast<double>(i) + 0.5) * 2.0 * half_extent / static_cast<double>(bins);
  }
};

/// Options of relative_action_map().
struct RelativeActionMapOptions {
  double half_extent = 0.12;  ///< metres; the default locality radius r_loc
  std::size_t bins = 48;      ///< cells per axis
  int kind = -1;              ///< only this gripper template; −1 = all
};

/// Grids the action positions of @p actions over the relation's tangent plane
/// and averages their P per cell. Actions outside the square are skipped.
/// For order-1 relations this is Fig. 25 as a heat map: with Υ1β the x axis
/// is the boundary direction, so boundary grasps line up along it.
/// Deterministic; O(actions + bins²).
/// @throws afford::invalid_argument on bins == 0 or a non-positive extent.
inline RelativeActionMap relative_action_map(const std::vector<RelativeAction>& actions,
                                             const RelativeActionMapOptions& options = {}) {
  if (options.bins == 0 || !(options.half_extent > 0.0)) {
    throw invalid_argument("relative_action_map: bins and half_extent must be positive");
  }
  RelativeActionMap map;
  map.half_extent = options.half_extent;
  map.bins = options.bins;
  map.counts.assign(options.bins * options.bins, 0);
  std::vector<double> sums(options.bins * options.bins, 0.0);
  const double scale = static_cast<double>(options.bins) / (2.0 * options.half_extent);
  for (const auto& a : actions) {
    if (options.kind >= 0 && a.kind != options.kind) continue;
    const Eigen::Vector3d p = a.T_relation_action.translation();
    const double fx = std::floor((p.x() + options.half_extent) * scale);
    const double fy = std::floor((p.y() + options.half_extent) * scale);
    if (!(fx >= 0.0 && fy >= 0.0 && fx < static_cast<double>(options.bins) &&
          fy < static_cast<double>(options.bins))) {
      continue;
    }
    const std::size_t cell =
        static_cast<std::size_t>(fy) * options.bins + static_cast<std::size_t>(fx);
    ++map.counts[cell];
    sums[cell] += a.probability;
  }
  map.mean_probability.resize(sums.size());
  for (std::size_t c = 0; c < sums.size(); ++c) {
    map.mean_probability[c] = map.counts[c] == 0 ? std::numeric_limits<double>::quiet_NaN()
                                                 : sums[c] / static_cast<double>(map.counts[c]);
  }
  return map;
}

/// Writes the grid as CSV `x,y,count,mean_p` (cell centres; "nan" for empty cells).
inline void write_relative_action_map_csv(std::ostream& out, const RelativeActionMap& map) {
  out << "x,y,count,mean_p\n";
  for (std::size_t iy = 0; iy < map.bins; ++iy) {
    for (std::size_t ix = 0; ix < map.bins; ++ix) {
      const std::size_t c = iy * map.bins + ix;
      out << csv_number(map.centre(ix)) << ',' << csv_number(map.centre(iy)) << ',' << map.counts[c]
          << ',' << csv_number(map.mean_probability[c]) << '\n';
    }
  }
}

/// Writes the grid to @p path atomically. @throws afford::io_error
inline void write_relative_action_map_csv(const std::filesystem::path& path,
                                          const RelativeActionMap& map) {
  write_file_atomically(path, [&](std::ostream& out) { write_relative_action_map_csv(out, map); });
}

/// Writes the scatter as CSV `x,y,z,ax,ay,az,kind,p,support` (position and
/// approach direction, the action frame's z axis, in the relation frame).
inline void write_relative_actions_csv(const std::filesystem::path& path,
                                       const std::vector<RelativeAction>& actions) {
  write_file_atomically(path, [&](std::ostream& out) {
    out << "x,y,z,ax,ay,az,kind,p,support\n";
    for (const auto& a : actions) {
      const Eigen::Vector3d p = a.T_relation_action.translation();
      const Eigen::Vector3d z = a.T_relation_action.linear().col(2);
      out << csv_number(p.x()) << ',' << csv_number(p.y()) << ',' << csv_number(p.z()) << ','
          << csv_number(z.x()) << ',' << csv_number(z.y()) << ',' << csv_number(z.z()) << ','
          << a.kind << ',' << csv_number(a.probability) << ',' << csv_number(a.support) << '\n';
    }
  });
}

}  // namespace afford
