// SPDX-License-Identifier: MIT
/// @file
/// Which σ = 3 surflings carry an object's candidate grasps (§5.4,
/// docs/architecture.md §5.2): a number of them drawn from the object's
/// stream, and the candidates of a smaller draw taken from those of a
/// larger one, so that an object's training candidates (every frame, say)
/// and its test candidates (a few frames) are simulated once.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "afford/action/grasp.hpp"
#include "afford/core/random.hpp"

namespace afford {

/// The indices (into @p count surflings) of the @p frames surflings drawn
/// from @p rng, sorted: the first @p frames of a partial Fisher–Yates
/// shuffle of 0 … count − 1; every surfling (no draw from @p rng) when
/// @p frames is 0 or at least @p count.
///
/// Prefix property: swap k of the shuffle fixes position k for good and
/// draws the same number from the stream whatever @p frames is, so a draw
/// of k frames is a subset of the draw of any k' ≥ k (or of 0 = every one)
/// from the same stream; candidate_frames_subset() relies on it.
inline std::vector<std::uint32_t> draw_candidate_frames(std::size_t count, std::size_t frames,
                                                        RandomStream& rng) {
  std::vector<std::uint32_t> order(count);
  for (std::uint32_t i = 0; i < order.size(); ++i) order[i] = i;
  const std::size_t take = frames == 0 ? order.size() : std::min(frames, order.size());
  for (std::size_t k = 0; k < take && take < order.size(); ++k) {
    const std::size_t j = k + static_cast<std::size_t>(rng.below(order.size() - k));
    std::swap(order[k], order[j]);
  }
  order.resize(take);
  std::sort(order.begin(), order.end());
  return order;
}

/// Whether every index of @p small (sorted) is in @p large (sorted): the
/// frames of one draw_candidate_frames() within those of another.
[[nodiscard]] inline bool candidate_frames_subset(std::span<const std::uint32_t> small,
                                                  std::span<const std::uint32_t> large) {
  return std::includes(large.begin(), large.end(), small.begin(), small.end());
}

/// Whether @p g was made from one of @p frames (sorted surfling indices;
/// Grasp::source is its surfling's index).
[[nodiscard]] inline bool on_frames(const Grasp& g, std::span<const std::uint32_t> frames) {
  return std::binary_search(frames.begin(), frames.end(), g.source);
}

/// The grasps of @p grasps made from one of @p frames, in their order. On the
/// candidates of a draw holding @p frames (frame by frame, in surfling
/// order: make_candidates()), these are the candidates of @p frames made
/// directly, pose for pose and in the same order.
inline std::vector<Grasp> grasps_on_frames(std::span<const Grasp> grasps,
                                           std::span<const std::uint32_t> frames) {
  std::vector<Grasp> out;
  for (const auto& g : grasps) {
    if (on_frames(g, frames)) out.push_back(g);
  }
  return out;
}

}  // namespace afford
