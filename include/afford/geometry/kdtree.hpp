// SPDX-License-Identifier: MIT
/// @file
/// KdTree3: a static 3D KD-tree over std::vector<Eigen::Vector3d> with
/// k-nearest and radius search. This is the only header of the project that
/// includes <nanoflann.hpp> (STYLE.md); everything else searches through it.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <nanoflann.hpp>
#include <utility>
#include <vector>

#include "afford/core/error.hpp"

namespace afford {

/// One search result: the index of a point in the tree's point list and its
/// squared Euclidean distance to the query.
struct Neighbour {
  std::uint32_t index = 0;
  double distance_sq = 0.0;
};

namespace detail {
/// nanoflann dataset adaptor over a vector of Vector3d.
struct KdPointsAdaptor {
  std::vector<Eigen::Vector3d> points;
  [[nodiscard]] std::size_t kdtree_get_point_count() const { return points.size(); }
  [[nodiscard]] double kdtree_get_pt(std::size_t i, std::size_t dim) const {
    return points[i][static_cast<Eigen::Index>(dim)];
  }
  template <class Bbox>
  bool kdtree_get_bbox(Bbox& /*bb*/) const {
    return false;
  }
};

using KdIndex =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, KdPointsAdaptor>,
                                        KdPointsAdaptor, 3, std::uint32_t>;

#if NANOFLANN_VERSION >= 0x150
using KdSearchParams = nanoflann::SearchParameters;
#else
using KdSearchParams = nanoflann::SearchParams;
#endif

/// Radius result set collecting every point with squared distance <= r²
/// (inclusive, unlike nanoflann's own RadiusResultSet).
class InclusiveRadiusSet {
 public:
  using DistanceType = double;
  using IndexType = std::uint32_t;
  InclusiveRadiusSet(double radius_sq, std::vector<Neighbour>& out)
      : radius_sq_(radius_sq), out_(out) {}
  void init() { out_.clear(); }
  [[nodiscard]] std::size_t size() const { return out_.size(); }
  [[nodiscard]] bool empty() const { return out_.empty(); }
  [[nodiscard]] bool full() const { return true; }
  // nanoflann prunes branches with distance > worstDist(): report a value a
  // hair above r² so that points exactly on the sphere are still visited.
  [[nodiscard]] double worstDist() const { return std::nextafter(radius_sq_, radius_sq_ * 2 + 1); }
  bool addPoint(double dist, std::uint32_t index) {
    if (dist <= radius_sq_) out_.push_back({index, dist});
    return true;
  }

 private:
  double radius_sq_;
  std::vector<Neighbour>& out_;
};

inline void sort_neighbours(std::vector<Neighbour>& v) {
  std::sort(v.begin(), v.end(), [](const Neighbour& a, const Neighbour& b) {
    return a.distance_sq < b.distance_sq || (a.distance_sq == b.distance_sq && a.index < b.index);
  });
}
}  // namespace detail

/// A static 3D KD-tree (nanoflann) that owns a copy of its points.
///
/// Results are sorted by squared distance, ties by index, so every query is
/// deterministic. Queries are const and safe to run from many threads at
/// once; building is not. Copying rebuilds the index; moving is cheap.
/// Invariant: points() never changes after construction.
class KdTree3 {
 public:
  /// An empty tree (every query returns nothing).
  KdTree3() = default;

  /// Builds the tree over @p points.
  /// @param points the points (finite; checked)
  /// @param leaf_size nanoflann leaf size (10 is a good default for 3D)
  /// @throws afford::invalid_argument if a point is not finite or there are
  ///         more than 2³²−1 points.
  explicit KdTree3(std::vector<Eigen::Vector3d> points, std::size_t leaf_size = 10) {
    build(std::move(points), leaf_size);
  }

  KdTree3(const KdTree3& other) { build(other.points(), other.leaf_size_); }
  KdTree3& operator=(const KdTree3& other) {
    if (this != &other) build(other.points(), other.leaf_size_);
    return *this;
  }
  KdTree3(KdTree3&&) noexcept = default;
  KdTree3& operator=(KdTree3&&) noexcept = default;
  ~KdTree3() = default;

  /// Number of points in the tree.
  [[nodiscard]] std::size_t size() const { return data_ ? data_->points.size() : 0; }
  /// True when the tree holds no points.
  [[nodiscard]] bool empty() const { return size() == 0; }
  /// The points, in the order given at construction (indices refer to it).
  [[nodiscard]] const std::vector<Eigen::Vector3d>& points() const {
    static const std::vector<Eigen::Vector3d> none;
    return data_ ? data_->points : none;
  }

  /// The @p k nearest points to @p query (fewer if the tree is smaller),
  /// sorted by distance then index, written to @p out (cleared first).
  /// @return the number found
  std::size_t knn(const Eigen::Vector3d& query, std::size_t k, std::vector<Neighbour>& out) const {
    out.clear();
    if (empty() || k == 0) return 0;
    k = std::min(k, size());
    std::vector<std::uint32_t> idx(k);
    std::vector<double> d2(k);
    nanoflann::KNNResultSet<double, std::uint32_t> result(k);
    result.init(idx.data(), d2.data());
    index_->findNeighbors(result, query.data(), detail::KdSearchParams());
    const std::size_t n = result.size();
    out.reserve(n);
    for (std::size_t i = 0; i < n; ++i) out.push_back({idx[i], d2[i]});
    detail::sort_neighbours(out);
    return n;
  }
  /// As knn(query, k, out), returning a new vector.
  [[nodiscard]] std::vector<Neighbour> knn(const Eigen::Vector3d& query, std::size_t k) const {
    std::vector<Neighbour> out;
    knn(query, k, out);
    return out;
  }

  /// Every point within distance @p radius of @p query (inclusive:
  /// |p − q| ≤ radius), sorted by distance then index (or, with
  /// @p sorted = false, in the tree's traversal order — still deterministic,
  /// and cheaper when the caller only accumulates), written to @p out.
  /// @return the number found (0 for a negative or NaN radius)
  std::size_t radius(const Eigen::Vector3d& query, double radius, std::vector<Neighbour>& out,
                     bool sorted = true) const {
    out.clear();
    if (empty() || !(radius >= 0.0)) return 0;
    detail::InclusiveRadiusSet result(radius * radius, out);
    detail::KdSearchParams params;
    params.sorted = false;
    index_->findNeighbors(result, query.data(), params);
    if (sorted) detail::sort_neighbours(out);
    return out.size();
  }
  /// As radius(query, r, out), returning a new vector.
  [[nodiscard]] std::vector<Neighbour> radius(const Eigen::Vector3d& query, double r) const {
    std::vector<Neighbour> out;
    radius(query, r, out);
    return out;
  }

  /// The nearest point to @p query. @throws afford::invalid_argument on an empty tree.
  [[nodiscard]] Neighbour nearest(const Eigen::Vector3d& query) const {
    std::vector<Neighbour> out;
    if (knn(query, 1, out) == 0) throw invalid_argument("KdTree3::nearest: the tree is empty");
    return out.front();
  }

 private:
  void build(std::vector<Eigen::Vector3d> points, std::size_t leaf_size) {
    if (points.size() >= std::numeric_limits<std::uint32_t>::max()) {
      throw invalid_argument("KdTree3: too many points (" + std::to_string(points.size()) + ")");
    }
    for (std::size_t i = 0; i < points.size(); ++i) {
      if (!points[i].allFinite()) {
        throw invalid_argument("KdTree3: point " + std::to_string(i) + " is not finite");
      }
    }
    leaf_size_ = std::max<std::size_t>(leaf_size, 1);
    index_.reset();
    data_ = std::make_unique<detail::KdPointsAdaptor>();
    data_->points = std::move(points);
    if (data_->points.empty()) return;
    index_ = std::make_unique<detail::KdIndex>(
        3, *data_, nanoflann::KDTreeSingleIndexAdaptorParams(leaf_size_));
    index_->buildIndex();
  }

  std::size_t leaf_size_ = 10;
  // Heap-held so that the index's reference to the adaptor survives a move.
  std::unique_ptr<detail::KdPointsAdaptor> data_;
  std::unique_ptr<detail::KdIndex> index_;
};

}  // namespace afford
