// SPDX-License-Identifier: MIT
/// @file
/// Sub-features (paper §3.1, DESIGN.md §3): the voxel-downsampled cloud, each
/// voxel centroid with a PCA normal over its neighbourhood, oriented towards
/// the sensor that saw it, and a planarity measure. Surflings Πσ are built
/// from σ sub-features (perception/surflings.hpp); boundary detection
/// (perception/boundary.hpp) fills the boundary fields.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "afford/core/error.hpp"
#include "afford/core/parallel.hpp"
#include "afford/geometry/kdtree.hpp"
#include "afford/geometry/point_cloud.hpp"
#include "afford/perception/detail/pca.hpp"

namespace afford {

/// How sub-feature normals (whose PCA axis has no sign) are oriented.
enum class NormalOrientation : std::uint8_t {
  automatic,      ///< input normals if the cloud has them, else sensor, else centroid
  input_normals,  ///< agree with the mean input normal of the voxel's points
  sensor,         ///< point towards cloud.sensor_origins[sensor_id] (DESIGN.md §3)
  centroid,       ///< point away from the cloud's centroid (convex objects only)
};

/// Parameters of extract_subfeatures(). Lengths in metres.
struct SubFeatureParams {
  /// Voxel edge for downsampling (default 5 mm, DESIGN.md §3); 0 keeps every
  /// point as its own sub-feature.
  double voxel_size = 0.005;
  /// Radius of the PCA neighbourhood for normals; 0 = 1.5 × voxel_size
  /// (small, so normals near a fold are smeared little and creases stay sharp).
  double normal_radius = 0.0;
  /// When the radius holds fewer than min_normal_neighbours sub-features (or
  /// both voxel_size and normal_radius are 0), the normal uses this many
  /// nearest sub-features instead.
  std::size_t normal_neighbours = 12;
  /// Minimum neighbourhood size for a radius-based normal (≥ 3).
  std::size_t min_normal_neighbours = 6;
  /// Sensor clouds without normals: the side of a voxel's points seen by one
  /// sensor is the normal of that sensor's this many nearest points,
  /// oriented towards it (see split_voxel_sides). ≥ 3.
  std::size_t side_neighbours = 12;
  /// Normal orientation rule.
  NormalOrientation orientation = NormalOrientation::automatic;
  /// Never mix the two faces of a wall thinner than a voxel (a cup's 2–5 mm
  /// wall in 5 mm voxels): split a voxel's points into one sub-feature per
  /// side, and keep each sub-feature's normal neighbourhood on its own side.
  /// The side of a point is its input normal; in a sensor cloud without
  /// normals, the points one sensor saw in a voxel share a side (a camera
  /// sees only faces turned towards it), that of the normal of the surface
  /// the sensor saw there (side_neighbours), oriented towards it. false:
  /// one sub-feature per voxel and no side test (the plain algorithm).
  bool split_voxel_sides = true;
  /// Sides more than this apart are split (default 70°: the faces of a wall,
  /// ~180°, always; a box edge's two faces, 90°, where different sensors saw
  /// them, so each sub-feature lies on one face; the curved surface of a
  /// ball or a can seen by two sensors never).
  double split_angle = 1.22;
  /// Extra normal passes: each re-fits the normal without the neighbours
  /// whose last normal faces away by more than refine_angle (the far face
  /// of a thin wall that sensor directions alone could not tell apart).
  std::size_t refine_passes = 1;
  double refine_angle = 1.92;  ///< rad (110°), see refine_passes
  /// Threads for the per-sub-feature work (0 = all cores). Results do not
  /// depend on it.
  unsigned threads = 0;
};

/// One sub-feature: a voxel centroid with an oriented PCA normal.
/// Invariant: normal is a unit vector; boundary_direction is a unit vector
/// orthogonal to normal when boundary is true and zero otherwise.
struct SubFeature {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< voxel centroid (m)
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();   ///< oriented unit normal
  std::uint32_t point_count = 0;                       ///< cloud points in the voxel
  std::int32_t sensor_id = -1;        ///< majority sensor of the voxel, −1 when unknown
  std::uint32_t neighbour_count = 0;  ///< sub-features in the normal's PCA neighbourhood
  /// Planarity (λ1 − λ0) / λ2 of the neighbourhood (eigenvalues ascending):
  /// ≈ 1 on a plane, → 0 on a line or an isotropic blob; a quality measure.
  double planarity = 0.0;
  /// Surface variation λ0 / (λ0 + λ1 + λ2) ∈ [0, 1/3]: 0 on a plane, large at
  /// creases, corners and in noise.
  double surface_variation = 0.0;

  // ---- filled by detect_boundaries() (perception/boundary.hpp) ----------
  bool boundary = false;       ///< open_boundary || crease
  bool open_boundary = false;  ///< criterion (a): angular gap > threshold
  bool crease = false;         ///< criterion (b): neighbours' normals turn away
  Eigen::Vector3d boundary_direction =
      Eigen::Vector3d::Zero();  ///< unit, tangent, to the gap/crease
  double largest_gap = 0.0;     ///< largest angular gap of the projected neighbours (rad)
  double crease_angle = 0.0;    ///< robust largest normal deviation of the neighbours (rad)
};

/// Sub-features with a KD-tree over their positions (tree index = feature index)
/// and the sampling scale of the set.
struct SubFeatureSet {
  std::vector<SubFeature> features;
  KdTree3 tree;  ///< over features[i].position
  /// Sampling scale (m): max(voxel size, median nearest-neighbour distance).
  double spacing = 0.0;
  [[nodiscard]] std::size_t size() const { return features.size(); }
  [[nodiscard]] bool empty() const { return features.empty(); }
};

namespace detail {

/// Median distance from each point to its nearest other point (0 for < 2 points).
inline double median_nn_distance(const KdTree3& tree) {
  const auto& pts = tree.points();
  if (pts.size() < 2) return 0.0;
  std::vector<double> d(pts.size());
  std::vector<Neighbour> nb;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    tree.knn(pts[i], 2, nb);
    d[i] = nb.size() > 1 ? std::sqrt(nb[1].distance_sq) : 0.0;
  }
  auto mid = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
  std::nth_element(d.begin(), mid, d.end());
  return *mid;
}

/// A run of points of one voxel (order[begin, end)) that face the same side
/// of the surface: one point (input normals), the points one sensor saw
/// (sensor clouds) or the whole voxel (no side information).
struct SideRun {
  std::size_t voxel = 0;
  std::size_t begin = 0, end = 0;
  /// Unit reference direction of the run's side (the input normal, or the
  /// sensor-oriented normal of the surface the sensor saw); zero = unknown.
  Eigen::Vector3d side = Eigen::Vector3d::Zero();
};

/// One run per voxel, without side information.
inline std::vector<SideRun> voxel_runs(const std::vector<std::size_t>& starts) {
  std::vector<SideRun> runs(starts.size() - 1);
  for (std::size_t g = 0; g + 1 < starts.size(); ++g)
    runs[g] = {g, starts[g], starts[g + 1], Eigen::Vector3d::Zero()};
  return runs;
}

/// One run per point; the side is its input normal.
inline std::vector<SideRun> point_runs(const PointCloud& cloud,
                                       const std::vector<std::uint32_t>& order,
                                       const std::vector<std::size_t>& starts) {
  std::vector<SideRun> runs;
  runs.reserve(order.size());
  for (std::size_t g = 0; g + 1 < starts.size(); ++g) {
    for (std::size_t i = starts[g]; i < starts[g + 1]; ++i) {
      runs.push_back({g, i, i + 1, cloud.normals[order[i]]});
    }
  }
  return runs;
}

/// The normal of the surface one sensor saw around @p at: the smallest
/// principal axis of that sensor's @p k nearest points (@p tree), oriented
/// towards @p origin; the unit direction to the sensor when the points give
/// no plane (fewer than 3, or collinear).
inline Eigen::Vector3d view_normal(const KdTree3& tree, const Eigen::Vector3d& at,
                                   const Eigen::Vector3d& origin, std::size_t k) {
  thread_local std::vector<Neighbour> nb;
  const Eigen::Vector3d to_sensor = (origin - at).normalized();
  tree.knn(at, k, nb);
  if (nb.size() < 3) return to_sensor;
  const Pca pc = pca(nb.size(), [&](std::size_t q) -> const Eigen::Vector3d& {
    return tree.points()[nb[q].index];
  });
  const Eigen::Vector3d n = pc.eigenvectors.col(0);
  if (!(pc.eigenvalues(1) > 1e-4 * pc.eigenvalues(2)) || !n.allFinite()) return to_sensor;
  return n.dot(to_sensor) < 0.0 ? Eigen::Vector3d(-n) : n;
}

/// Runs of a sensor cloud: each voxel's points are ordered by (sensor,
/// index) in @p order and split per sensor. A camera sees only the faces
/// turned towards it, so one sensor's points in a voxel lie on one side of a
/// thin wall; the run's side is view_normal() at the run's centroid among
/// that sensor's points. The normals are computed in parallel (@p threads);
/// the result does not depend on it.
inline std::vector<SideRun> sensor_runs(const PointCloud& cloud, std::vector<std::uint32_t>& order,
                                        const std::vector<std::size_t>& starts, std::size_t k,
                                        unsigned threads) {
  const std::size_t sensors = cloud.sensor_origins.size();
  std::vector<std::vector<Eigen::Vector3d>> seen(sensors);
  for (std::size_t i = 0; i < cloud.size(); ++i)
    seen[cloud.sensor_ids[i]].push_back(cloud.points[i]);
  std::vector<KdTree3> trees;
  trees.reserve(sensors);
  for (auto& pts : seen) trees.emplace_back(std::move(pts));
  const auto sensor_of = [&](std::size_t i) { return cloud.sensor_ids[order[i]]; };
  std::vector<SideRun> runs;
  for (std::size_t g = 0; g + 1 < starts.size(); ++g) {
    const auto b = order.begin() + static_cast<std::ptrdiff_t>(starts[g]);
    const auto e = order.begin() + static_cast<std::ptrdiff_t>(starts[g + 1]);
    std::sort(b, e, [&](std::uint32_t x, std::uint32_t y) {
      const auto sx = cloud.sensor_ids[x], sy = cloud.sensor_ids[y];
      return sx < sy || (sx == sy && x < y);
    });
    for (std::size_t i = starts[g]; i < starts[g + 1]; ++i) {
      if (i == starts[g] || sensor_of(i) != sensor_of(i - 1))
        runs.push_back({g, i, i, Eigen::Vector3d::Zero()});
      runs.back().end = i + 1;
    }
  }
  parallel_for(
      runs.size(),
      [&](std::size_t r) {
        SideRun& run = runs[r];
        Eigen::Vector3d c = Eigen::Vector3d::Zero();
        for (std::size_t i = run.begin; i < run.end; ++i) c += cloud.points[order[i]];
        c /= static_cast<double>(run.end - run.begin);
        const std::uint16_t s = sensor_of(run.begin);
        run.side = view_normal(trees[s], c, cloud.sensor_origins[s], k);
      },
      threads, 64);
  return runs;
}

/// The points of one side of a voxel, accumulated.
struct VoxelCluster {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Vector3d side = Eigen::Vector3d::Zero();  ///< Σ run side × run size
  Eigen::Vector3d normal_sum = Eigen::Vector3d::Zero();
  std::uint32_t count = 0;
  std::vector<std::uint32_t> votes;  ///< points per sensor id

  /// The sensor that saw most points, ties to the lowest id; −1 when unknown.
  [[nodiscard]] std::int32_t majority_sensor() const {
    std::int32_t id = -1;
    std::uint32_t best = 0;
    for (std::size_t s = 0; s < votes.size(); ++s) {
      if (votes[s] > best) {
        best = votes[s];
        id = static_cast<std::int32_t>(s);
      }
    }
    return id;
  }
};

/// Groups the runs [r0, r1) of one voxel into @p clusters: each run joins
/// the first cluster whose side is within the angle of @p cos_split of its
/// own, else starts a new one; a run or cluster without a side joins the
/// first cluster. The two faces of a wall (sides ~180° apart) never share a
/// cluster.
inline void cluster_runs(const PointCloud& cloud, const std::vector<std::uint32_t>& order,
                         const std::vector<SideRun>& runs, std::size_t r0, std::size_t r1,
                         double cos_split, std::vector<VoxelCluster>& clusters) {
  clusters.clear();
  for (std::size_t r = r0; r < r1; ++r) {
    const SideRun& run = runs[r];
    const Eigen::Vector3d& d = run.side;
    const bool known = d.squaredNorm() > 0.0;
    std::size_t c = 0;
    while (c < clusters.size() && known && clusters[c].side.squaredNorm() > 0.0 &&
           !(d.dot(clusters[c].side) > cos_split * d.norm() * clusters[c].side.norm())) {
      ++c;
    }
    if (c == clusters.size()) clusters.emplace_back();
    VoxelCluster& cl = clusters[c];
    cl.side += static_cast<double>(run.end - run.begin) * d;
    for (std::size_t i = run.begin; i < run.end; ++i) {
      const std::uint32_t p = order[i];
      cl.sum += cloud.points[p];
      ++cl.count;
      if (cloud.has_normals()) cl.normal_sum += cloud.normals[p];
      if (cloud.has_sensor_ids()) {
        const std::uint16_t s = cloud.sensor_ids[p];
        if (cl.votes.size() <= s) cl.votes.resize(std::size_t{s} + 1, 0);
        ++cl.votes[s];
      }
    }
  }
}

}  // namespace detail

/// Extracts sub-features from a point cloud (DESIGN.md §3).
///
/// Steps: (1) voxel downsampling — points are grouped by the voxel
/// floor(p / voxel_size); a voxel's points are split by side
/// (split_voxel_sides: per point by its input normal, or in a sensor cloud
/// per sensor by the sensor-oriented normal of the surface it saw; sides
/// more than split_angle apart never share a sub-feature), and each group's
/// centroid becomes a sub-feature (voxels in lexicographic key order, then
/// groups in order of their first run; points within a group in input order,
/// or by (sensor, index) in a sensor cloud — never hash order); (2) the
/// normal is the smallest principal axis of the same-side (sides < 120°
/// apart) sub-feature positions within normal_radius (k-nearest fallback),
/// re-fitted refine_passes times without neighbours whose normals face away
/// (thin walls); (3) the sign follows params.orientation. The boundary fields stay false/zero: call
/// detect_boundaries() next.
///
/// Deterministic, and independent of params.threads.
/// Cost: O(n log n) for n points plus one radius search per sub-feature and
/// pass; a sensor cloud adds one KD-tree per sensor and one
/// side_neighbours-nearest search per (voxel, sensor) run.
/// @param cloud the input cloud (validated: finite points, consistent sizes)
/// @param params see SubFeatureParams
/// @return the sub-features with their KD-tree and spacing
/// @throws afford::invalid_argument for an invalid cloud or parameters, or an
///         orientation rule the cloud cannot serve (sensor without origins,
///         input_normals without normals).
inline SubFeatureSet extract_subfeatures(const PointCloud& cloud,
                                         const SubFeatureParams& params = {}) {
  validate(cloud, "extract_subfeatures: cloud");
  if (!(params.voxel_size >= 0.0) || !std::isfinite(params.voxel_size)) {
    throw invalid_argument("extract_subfeatures: voxel_size must be finite and >= 0");
  }
  if (!(params.normal_radius >= 0.0) || !std::isfinite(params.normal_radius)) {
    throw invalid_argument("extract_subfeatures: normal_radius must be finite and >= 0");
  }
  if (!(params.split_angle > 0.0) || !(params.split_angle <= 3.14159265358979323846)) {
    throw invalid_argument("extract_subfeatures: split_angle must be in (0, pi]");
  }
  if (params.normal_neighbours < 3 || params.min_normal_neighbours < 3 ||
      params.side_neighbours < 3) {
    throw invalid_argument(
        "extract_subfeatures: normal_neighbours, min_normal_neighbours and side_neighbours must be "
        ">= 3");
  }
  const bool sensors_known = cloud.has_sensor_ids() && !cloud.sensor_origins.empty();
  NormalOrientation orient = params.orientation;
  if (orient == NormalOrientation::automatic) {
    orient = cloud.has_normals() ? NormalOrientation::input_normals
             : sensors_known     ? NormalOrientation::sensor
                                 : NormalOrientation::centroid;
  }
  if (orient == NormalOrientation::sensor && !sensors_known) {
    throw invalid_argument(
        "extract_subfeatures: sensor orientation needs sensor_ids and sensor_origins");
  }
  if (orient == NormalOrientation::input_normals && !cloud.has_normals()) {
    throw invalid_argument(
        "extract_subfeatures: input_normals orientation needs a cloud with normals");
  }

  SubFeatureSet set;
  const std::size_t n = cloud.size();
  if (n == 0) return set;
  if (n >= std::numeric_limits<std::uint32_t>::max()) {
    throw invalid_argument("extract_subfeatures: too many points (" + std::to_string(n) + ")");
  }

  // ---- (1) voxel grouping -----------------------------------------------
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0U);
  std::vector<std::array<std::int64_t, 3>> keys;
  const double v = params.voxel_size;
  if (v > 0.0) {
    keys.resize(n);
    constexpr double limit = 4.0e18;
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) {
        const double q = std::floor(cloud.points[i][k] / v);
        if (!(std::fabs(q) < limit)) {
          throw invalid_argument("extract_subfeatures: point " + std::to_string(i) +
                                 " is too far from the origin for voxel_size " + format_number(v));
        }
        keys[i][static_cast<std::size_t>(k)] = static_cast<std::int64_t>(q);
      }
    }
    // Lexicographic (key, index) order. When the keys span < 2^21 voxels per
    // axis (any object-sized cloud) they pack into one integer, which sorts
    // several times faster and gives the same order.
    std::array<std::int64_t, 3> lo = keys[0], hi = keys[0];
    for (const auto& k : keys) {
      for (std::size_t a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], k[a]);
        hi[a] = std::max(hi[a], k[a]);
      }
    }
    constexpr std::int64_t span = std::int64_t{1} << 21;
    if (hi[0] - lo[0] < span && hi[1] - lo[1] < span && hi[2] - lo[2] < span) {
      std::vector<std::pair<std::uint64_t, std::uint32_t>> packed(n);
      for (std::uint32_t i = 0; i < n; ++i) {
        const auto u = [&](std::size_t a) {
          return static_cast<std::uint64_t>(keys[i][a] - lo[a]);
        };
        packed[i] = {(u(0) << 42U) | (u(1) << 21U) | u(2), i};
      }
      std::sort(packed.begin(), packed.end());
      for (std::size_t i = 0; i < n; ++i) order[i] = packed[i].second;
    } else {
      std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
        return keys[a] < keys[b] || (keys[a] == keys[b] && a < b);
      });
    }
  }
  // Group boundaries in `order`.
  std::vector<std::size_t> starts;
  starts.reserve(v > 0.0 ? n / 4 + 1 : n + 1);
  for (std::size_t i = 0; i < n; ++i) {
    if (i == 0 || v <= 0.0 || keys[order[i]] != keys[order[i - 1]]) starts.push_back(i);
  }
  starts.push_back(n);
  // Side references: the input normals, or (sensor clouds) the normal of the
  // surface each sensor saw, oriented towards it — never the bare direction
  // to the sensor, which on the two faces of a wall seen by two cameras can
  // be as little as ~110° apart.
  const bool split = params.split_voxel_sides && (cloud.has_normals() || sensors_known);
  std::vector<detail::SideRun> runs;
  if (split && cloud.has_normals()) {
    runs = detail::point_runs(cloud, order, starts);
  } else if (split) {
    runs = detail::sensor_runs(cloud, order, starts, params.side_neighbours, params.threads);
  } else {
    runs = detail::voxel_runs(starts);
  }
  std::vector<Eigen::Vector3d> input_normal_sum;
  std::vector<Eigen::Vector3d> positions;
  positions.reserve(starts.size());
  // Unit side reference per sub-feature (zero when unknown), used to keep the
  // far face of a thin wall out of the normal's neighbourhood.
  std::vector<Eigen::Vector3d> sides;
  std::vector<detail::VoxelCluster> clusters;
  const double cos_split = std::cos(params.split_angle);
  for (std::size_t r0 = 0; r0 < runs.size();) {
    std::size_t r1 = r0 + 1;
    while (r1 < runs.size() && runs[r1].voxel == runs[r0].voxel) ++r1;
    detail::cluster_runs(cloud, order, runs, r0, r1, cos_split, clusters);
    for (const detail::VoxelCluster& cl : clusters) {
      SubFeature f;
      f.point_count = cl.count;
      f.position = cl.sum / static_cast<double>(cl.count);
      f.sensor_id = cl.majority_sensor();
      positions.push_back(f.position);
      set.features.push_back(f);
      const double side_norm = cl.side.norm();
      sides.push_back(split && side_norm > 0.0 ? Eigen::Vector3d(cl.side / side_norm)
                                               : Eigen::Vector3d::Zero());
      if (orient == NormalOrientation::input_normals) input_normal_sum.push_back(cl.normal_sum);
    }
    r0 = r1;
  }
  const std::size_t m = set.features.size();
  set.tree = KdTree3(std::move(positions));
  // The sampling scale: the voxel size, or the median nearest-neighbour
  // distance when that is larger (a sparse cloud). Noise scatters voxel
  // centroids off the surface and shrinks nearest-neighbour distances, so
  // the voxel size is the steadier floor.
  set.spacing = std::max(v, detail::median_nn_distance(set.tree));

  // ---- (2) PCA normals, (3) orientation ----------------------------------
  Eigen::Vector3d cloud_centroid = Eigen::Vector3d::Zero();
  for (const auto& p : cloud.points) cloud_centroid += p;
  cloud_centroid /= static_cast<double>(n);
  const double radius = params.normal_radius > 0.0 ? params.normal_radius : 1.5 * v;
  const auto& pts = set.tree.points();
  // One normal estimate; `previous` (when given) holds the normals of the
  // last pass, and neighbours whose normal faces away from this one's are
  // dropped — the far face of a thin wall that the first pass could only
  // separate by the sides of the input (see split_voxel_sides).
  const double cos_facing_away = std::cos(params.refine_angle);
  auto estimate = [&](std::size_t i, const std::vector<Eigen::Vector3d>* previous,
                      Eigen::Vector3d& out_normal) {
    thread_local std::vector<Neighbour> nb;
    SubFeature& f = set.features[i];
    const Eigen::Vector3d& side = sides[i];
    auto same_side = [&]() {
      if (previous != nullptr) {
        const Eigen::Vector3d& ni = (*previous)[i];
        nb.erase(std::remove_if(nb.begin(), nb.end(),
                                [&](const Neighbour& b) {
                                  return (*previous)[b.index].dot(ni) < cos_facing_away;
                                }),
                 nb.end());
        return;
      }
      if (!(side.squaredNorm() > 0.0)) return;
      nb.erase(std::remove_if(nb.begin(), nb.end(),
                              [&](const Neighbour& b) { return sides[b.index].dot(side) < -0.5; }),
               nb.end());
    };
    if (radius > 0.0) {
      set.tree.radius(f.position, radius, nb, /*sorted=*/false);
      same_side();
    }
    if (radius <= 0.0 || nb.size() < params.min_normal_neighbours) {
      set.tree.knn(f.position, 2 * params.normal_neighbours, nb);
      same_side();
      if (nb.size() > params.normal_neighbours) nb.resize(params.normal_neighbours);
    }
    f.neighbour_count = static_cast<std::uint32_t>(nb.size());
    const detail::Pca pc = detail::pca(
        nb.size(), [&](std::size_t k) -> const Eigen::Vector3d& { return pts[nb[k].index]; });
    const Eigen::Vector3d& ev = pc.eigenvalues;
    Eigen::Vector3d normal = pc.eigenvectors.col(0);
    if (nb.size() < 3 || !(ev(2) > 0.0) || !normal.allFinite()) {
      // Isolated point: no shape information; keep the last estimate.
      normal = previous != nullptr ? (*previous)[i] : Eigen::Vector3d::UnitZ();
      f.planarity = 0.0;
      f.surface_variation = 1.0 / 3.0;
    } else {
      f.planarity = (ev(1) - ev(0)) / ev(2);
      f.surface_variation = ev(0) / ev.sum();
    }
    normal.normalize();
    // Orientation.
    Eigen::Vector3d ref = Eigen::Vector3d::Zero();
    if (orient == NormalOrientation::input_normals) ref = input_normal_sum[i];
    if (orient == NormalOrientation::sensor && f.sensor_id >= 0 &&
        static_cast<std::size_t>(f.sensor_id) < cloud.sensor_origins.size()) {
      ref = cloud.sensor_origins[static_cast<std::size_t>(f.sensor_id)] - f.position;
    }
    if (!(ref.squaredNorm() > 0.0)) ref = f.position - cloud_centroid;
    if (normal.dot(ref) < 0.0) normal = -normal;
    out_normal = normal;
  };
  std::vector<Eigen::Vector3d> normals(m), refined(m);
  parallel_for(
      m, [&](std::size_t i) { estimate(i, nullptr, normals[i]); }, params.threads, 64);
  for (std::size_t pass = 0; pass < params.refine_passes; ++pass) {
    parallel_for(
        m, [&](std::size_t i) { estimate(i, &normals, refined[i]); }, params.threads, 64);
    normals.swap(refined);
  }
  for (std::size_t i = 0; i < m; ++i) set.features[i].normal = normals[i];
  return set;
}

}  // namespace afford
