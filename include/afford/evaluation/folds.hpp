// SPDX-License-Identifier: MIT
/// @file
/// The 2-fold cross-validation of the paper's §6: each object set is split in
/// two halves; learn on one, test on the other, and back. Every object is
/// tested exactly once, by a database that never saw it.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "afford/core/error.hpp"

namespace afford {

/// One train/test split: indices into the caller's object list.
/// Invariant: train and test are disjoint and sorted.
struct FoldSplit {
  int test_fold = 0;               ///< the fold held out
  std::vector<std::size_t> train;  ///< objects to learn from
  std::vector<std::size_t> test;   ///< objects to predict
};

/// Splits objects by their fold labels (0 or 1 for the 2-fold protocol):
/// split k tests fold k and trains on every other fold. Folds with no object
/// give no split.
/// @param fold_of_object fold label per object, in [0, folds)
/// @param folds number of folds (2 in the paper)
/// @throws afford::invalid_argument on a label out of range or folds < 2.
inline std::vector<FoldSplit> fold_splits(const std::vector<int>& fold_of_object, int folds = 2) {
  if (folds < 2)
    throw invalid_argument("fold_splits: need at least 2 folds, got " + std::to_string(folds));
  for (std::size_t i = 0; i < fold_of_object.size(); ++i) {
    if (fold_of_object[i] < 0 || fold_of_object[i] >= folds) {
      throw invalid_argument("fold_splits: object " + std::to_string(i) + " has fold " +
                             std::to_string(fold_of_object[i]) + ", expected [0, " +
                             std::to_string(folds) + ")");
    }
  }
  std::vector<FoldSplit> out;
  for (int k = 0; k < folds; ++k) {
    FoldSplit s;
    s.test_fold = k;
    for (std::size_t i = 0; i < fold_of_object.size(); ++i) {
      (fold_of_object[i] == k ? s.test : s.train).push_back(i);
    }
    if (!s.test.empty()) out.push_back(std::move(s));
  }
  return out;
}

/// Alternating fold labels 0, 1, 0, 1, … for @p n objects: a balanced
/// 2-fold split when the objects come in category order (each category is
/// spread over both halves), used for user meshes without fold labels.
/// @throws afford::invalid_argument when folds < 1.
inline std::vector<int> alternating_folds(std::size_t n, int folds = 2) {
  if (folds < 1) throw invalid_argument("alternating_folds: folds must be >= 1");
  std::vector<int> f(n);
  for (std::size_t i = 0; i < n; ++i) f[i] = static_cast<int>(i % static_cast<std::size_t>(folds));
  return f;
}

}  // namespace afford
