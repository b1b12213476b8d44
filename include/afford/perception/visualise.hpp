// SPDX-License-Identifier: MIT
/// @file
/// Feature visualisation in the manner of the paper's Fig. 17 and Fig. 5a:
/// each surfling as a small disc in its tangent plane sized by its extent,
/// boundary surflings in blue with their boundary direction as a red line,
/// normals as short dark lines. Output goes to a PlyScene
/// (geometry/io.hpp), so features and the cloud can share one PLY file.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

#include "afford/core/angles.hpp"
#include "afford/geometry/io.hpp"
#include "afford/perception/subfeatures.hpp"
#include "afford/perception/surflings.hpp"

namespace afford {

/// Colours and sizes of the feature glyphs.
struct FeatureStyle {
  Rgb surfling{175, 175, 175};         ///< disc of a plain surfling
  Rgb boundary_surfling{40, 90, 230};  ///< disc of a boundary surfling (blue, Fig. 5a)
  Rgb direction{230, 30, 30};          ///< boundary direction line (red)
  Rgb normal{25, 25, 25};              ///< normal line
  int disc_segments = 12;              ///< polygon sides of a disc (≥ 3)
  /// Disc semi-axes = disc_scale × the surfling's extent along x and y (for
  /// points spread uniformly on a disc of radius ρ the standard deviation
  /// is ρ/2, so 2 covers the patch), at least min_disc_radius.
  double disc_scale = 2.0;
  double min_disc_radius = 0.0015;  ///< m
  double normal_scale = 1.0;        ///< normal length = normal_scale × the disc's larger semi-axis
  double direction_scale = 1.6;     ///< direction length = direction_scale × the larger semi-axis
  bool draw_normals = true;
  bool draw_directions = true;
};

/// Adds one disc (triangle fan), normal line and, for boundary surflings,
/// the boundary direction line per surfling to @p scene.
inline void add_surflings(PlyScene& scene, const std::vector<Surfling>& surflings,
                          const FeatureStyle& style = {}) {
  const int segments = std::max(style.disc_segments, 3);
  for (const Surfling& s : surflings) {
    const Eigen::Matrix3d R = s.T_world_surfling.linear();
    const Eigen::Vector3d c = s.centre();
    const double a = std::max(style.disc_scale * s.extent.x(), style.min_disc_radius);
    const double b = std::max(style.disc_scale * s.extent.y(), style.min_disc_radius);
    const Rgb colour = s.boundary ? style.boundary_surfling : style.surfling;
    const std::uint32_t centre = scene.add_vertex(c, colour);
    const auto ring = static_cast<std::uint32_t>(scene.vertices.size());
    for (int k = 0; k < segments; ++k) {
      const double t = two_pi * k / segments;
      scene.add_vertex(c + a * std::cos(t) * R.col(0) + b * std::sin(t) * R.col(1), colour);
    }
    for (int k = 0; k < segments; ++k) {
      const auto u = static_cast<std::uint32_t>(k);
      const auto v = static_cast<std::uint32_t>((k + 1) % segments);
      scene.faces.push_back({centre, ring + u, ring + v});
    }
    const double len = std::max(a, b);
    if (style.draw_normals)
      scene.add_segment(c, c + style.normal_scale * len * R.col(2), style.normal);
    if (style.draw_directions && s.boundary) {
      scene.add_segment(c, c + style.direction_scale * len * s.boundary_direction, style.direction);
    }
  }
}

/// Adds the sub-features as points: boundary ones in @p boundary_colour,
/// the rest in @p colour.
inline void add_subfeatures(PlyScene& scene, const SubFeatureSet& set, Rgb colour = {120, 120, 120},
                            Rgb boundary_colour = {40, 90, 230}) {
  for (const SubFeature& f : set.features) {
    scene.add_vertex(f.position, f.boundary ? boundary_colour : colour);
  }
}

/// Writes the surfling glyphs of add_surflings() to a PLY file, atomically.
/// @throws afford::io_error when the file cannot be written.
inline void write_features_ply(const std::filesystem::path& path,
                               const std::vector<Surfling>& surflings,
                               const FeatureStyle& style = {},
                               PlyFormat format = PlyFormat::binary) {
  PlyScene scene;
  add_surflings(scene, surflings, style);
  write_ply(path, scene, format);
}

}  // namespace afford
