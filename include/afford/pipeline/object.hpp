// SPDX-License-Identifier: MIT
/// @file
/// One object carried through the pipeline — its mesh, what the sensors saw,
/// its sub-features and surflings, its candidate grasps with their simulated
/// outcomes — and the two ways to get one: a built-in object set or a user's
/// mesh.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "afford/action/grasp.hpp"
#include "afford/core/hash.hpp"
#include "afford/core/row_pose.hpp"
#include "afford/geometry/object_sets.hpp"
#include "afford/geometry/point_cloud.hpp"
#include "afford/geometry/triangle_mesh.hpp"
#include "afford/perception/subfeatures.hpp"
#include "afford/perception/surflings.hpp"
#include "afford/pipeline/candidate_frames.hpp"

namespace afford {

/// One object in the pipeline.
///
/// Invariants (once prepared):
///  - every grasp in `grasps` and in `training_grasps` has a verdict that
///    usable_for_training() accepts, so every E is ground truth; candidates
///    of `grasps` without one (timeout, simulation failure) are counted in
///    dropped_grasps;
///  - `grasps` are the candidates the object is voted on, scored or
///    predicted with as a test object (PipelineOptions::candidate_frames);
///    training_candidates() those its particles come from as a training
///    object (PipelineOptions::training_frames): `training_grasps` when the
///    two draws of frames differ, else `grasps` themselves (nullopt);
///  - both are in candidate order (frame by frame, in surfling order) and
///    each equals, pose, order and verdict, the candidates of its frames
///    made and simulated directly (the smaller draw's frames are the first
///    of the larger's, and a verdict depends on its grasp and the mesh
///    alone: docs/architecture.md §5.2, §13).
/// Not thread-safe: one object is worked on by one thread at a time.
struct PipelineObject {
  std::string name;           ///< unique within its set
  std::string set;            ///< "box", "round", "open" or a user folder's name
  std::string category;       ///< e.g. "mug" (user meshes: the file's stem)
  int id = 0;                 ///< index within its set (part of its random streams' key)
  int fold = 0;               ///< 0 or 1
  TriangleMesh mesh;          ///< in the object frame (centred)
  PointCloud cloud;           ///< fused cloud of the sensors
  SubFeatureSet subfeatures;  ///< with boundaries detected
  std::map<std::size_t, std::vector<Surfling>> surflings;  ///< by σ (built on first use)
  std::vector<Grasp> grasps;                               ///< test candidates with verdicts
  /// Training candidates with verdicts, when the object's training frames
  /// differ from its test frames; nullopt: training_candidates() = grasps.
  std::optional<std::vector<Grasp>> training_grasps;
  std::size_t dropped_grasps = 0;  ///< candidates without a verdict
  bool grasps_from_cache = false;  ///< outcomes came from the cache
  /// kg/m³ the simulator weighs the object with (a built-in object: its
  /// category's, object_sets.hpp); 0: the simulator's default.
  double density = 0.0;

  /// Takes @p simulated (candidates with their outcomes) as this object's
  /// grasps: those usable_for_training() accepts are kept, the others counted
  /// in dropped_grasps (the invariant above).
  void keep_simulated(const std::vector<Grasp>& simulated, bool from_cache) {
    grasps.clear();
    training_grasps.reset();
    dropped_grasps = 0;
    grasps_from_cache = from_cache;
    for (const auto& g : simulated) {
      if (usable_for_training(g.outcome)) {
        grasps.push_back(g);
      } else {
        ++dropped_grasps;
      }
    }
  }

  /// Takes @p simulated, the candidates of a draw of frames that holds both
  /// @p test_frames and @p training_frames (sorted surfling indices,
  /// draw_candidate_frames()), with their outcomes: `grasps` become those on
  /// the test frames (as keep_simulated() above, dropped ones counted),
  /// `training_grasps` those on the training frames with a usable verdict.
  void keep_simulated(std::vector<Grasp> simulated, bool from_cache,
                      std::span<const std::uint32_t> test_frames,
                      std::span<const std::uint32_t> training_frames) {
    keep_simulated(grasps_on_frames(simulated, test_frames), from_cache);
    std::erase_if(simulated, [&](const Grasp& g) {
      return !on_frames(g, training_frames) || !usable_for_training(g.outcome);
    });
    training_grasps = std::move(simulated);
  }

  /// The candidates the object's particles come from as a training object.
  [[nodiscard]] std::span<const Grasp> training_candidates() const {
    return training_grasps ? std::span<const Grasp>(*training_grasps)
                           : std::span<const Grasp>(grasps);
  }

  /// Stream key of this object (set and id), for every random choice about it.
  [[nodiscard]] std::uint64_t key() const {
    return Fnv1a().str(set).u64(static_cast<std::uint64_t>(id)).value();
  }
  /// Mean E of the candidates (the object's random chance); 0 without any.
  [[nodiscard]] double random_chance() const {
    if (grasps.empty()) return 0.0;
    double s = 0.0;
    for (const auto& g : grasps) s += g.evaluation();
    return s / static_cast<double>(grasps.size());
  }
};

/// The objects of a built-in set as pipeline objects (mesh and labels only).
/// @param max_objects 0 = all; else the first objects of each fold, balanced
///        (half from fold 0, half from fold 1), so both folds stay populated.
inline std::vector<PipelineObject> builtin_objects(ObjectSet set, std::size_t max_objects,
                                                   std::uint64_t seed) {
  std::vector<Object> all = make_object_set(set, seed);
  std::vector<PipelineObject> out;
  std::array<std::size_t, 2> per_fold{0, 0};
  const std::size_t cap = max_objects == 0 ? all.size() : (max_objects + 1) / 2;
  std::size_t taken = 0;
  for (auto& o : all) {
    const auto f = static_cast<std::size_t>(o.info.fold == 0 ? 0 : 1);
    if (max_objects != 0 && (per_fold[f] >= cap || taken >= max_objects)) continue;
    ++per_fold[f];
    ++taken;
    PipelineObject p;
    p.name = o.info.name;
    p.set = std::string(format_object_set(set));
    p.category = o.info.category;
    p.id = o.info.id;
    p.fold = o.info.fold;
    const double volume = o.mesh.volume();
    p.density = volume > 0.0 ? o.info.mass_hint / volume : 0.0;  // the recipe's density
    p.mesh = std::move(o.mesh);
    out.push_back(std::move(p));
  }
  return out;
}

/// A user's mesh as a pipeline object, centred on its volume centroid (or,
/// for an open or degenerate mesh, its bounding-box centre), since the
/// sensors look at the origin. Its fold is id % 2.
/// @param shift receives the translation applied (original = centred − shift).
/// @throws afford::invalid_argument for a mesh validate() refuses.
inline PipelineObject user_object(const TriangleMesh& mesh, const std::string& name,
                                  const std::string& set, int id,
                                  Eigen::Vector3d* shift = nullptr) {
  PipelineObject p;
  p.name = name;
  p.set = set;
  p.category = name;
  p.id = id;
  p.fold = id % 2;
  p.mesh = mesh;
  const MeshReport report = validate(p.mesh, name);
  Eigen::Vector3d c = report.closed() ? p.mesh.volume_centroid() : Eigen::Vector3d::Zero();
  if (!report.closed() || !c.allFinite()) c = p.mesh.bounding_box().center();
  // On row_exact()'s grid, so that a grasp moved back by it stays exact.
  for (int i = 0; i < 3; ++i) c[i] = snap_to_row_grid(c[i]);
  for (auto& v : p.mesh.vertices) v -= c;
  if (shift != nullptr) *shift = -c;
  return p;
}

}  // namespace afford
