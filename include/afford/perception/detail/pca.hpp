// SPDX-License-Identifier: MIT
/// @file
/// Internal: principal component analysis of small 3D point sets.
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <cstddef>
#include <vector>

namespace afford::detail {

/// Result of pca(): centroid, eigenvalues ascending, eigenvectors as columns
/// in the same order (col(0) = smallest = normal direction, col(2) = largest).
struct Pca {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d eigenvalues = Eigen::Vector3d::Zero();
  Eigen::Matrix3d eigenvectors = Eigen::Matrix3d::Identity();
  std::size_t count = 0;
};

/// PCA of n points given by get(i) -> Vector3d, i in [0, n).
template <class Get>
Pca pca(std::size_t n, Get&& get) {
  Pca r;
  r.count = n;
  if (n == 0) return r;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) c += get(i);
  c /= static_cast<double>(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d d = get(i) - c;
    cov.noalias() += d * d.transpose();
  }
  cov /= static_cast<double>(n);
  // The iterative solver: computeDirect() loses digits on the tiny, nearly
  // degenerate covariances of flat patches, and "plane normals are exact"
  // is a tested property.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  r.centroid = c;
  r.eigenvalues = es.eigenvalues().cwiseMax(0.0);
  r.eigenvectors = es.eigenvectors();
  return r;
}

}  // namespace afford::detail
