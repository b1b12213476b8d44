// SPDX-License-Identifier: MIT
/// @file
/// Pipeline::prepare() of a set of objects on every rank, its simulation
/// spread over the ranks (mpi/simulation.hpp): for commands whose later
/// work (reproduce's cells) needs every object's perception and verdicts on
/// every rank. Sensing is cheap next to simulation, so every rank senses
/// every object; the candidates' simulation, the cost, is dealt in chunks.
#pragma once

#include <cstddef>
#include <utility>
#include <vector>

#include "afford/action/grasp.hpp"
#include "afford/core/parallel.hpp"
#include "afford/pipeline/object.hpp"
#include "ranks.hpp"
#include "simulation.hpp"

namespace afford::cli::mpi {

/// What config.prepare(objects) leaves, on every rank of @p ranks (over
/// config.options.threads threads on each): perception, the grasps with a
/// verdict usable for training (the test and the training candidates,
/// Pipeline::keep_candidates()), dropped_grasps and grasps_from_cache.
/// @param done progress after each simulated chunk of this rank
/// @throws rank_failure (on every rank) naming the rank and the object
template <class P, class Done>
void prepare_everywhere(const Ranks& ranks, const P& config, std::vector<PipelineObject>& objects,
                        Done&& done) {
  const unsigned threads = config.options.threads;
  parallel_for(
      objects.size(), [&](std::size_t i) { config.sense_and_extract(objects[i]); }, threads, 1);
  SimulatedCandidates sim = spread_simulation(
      ranks, config, objects, [&](PipelineObject& o) { return config.simulated_candidates(o); },
      done, threads, 2 * config.options.candidates.rotations, true);
  for (std::size_t i = 0; i < objects.size(); ++i) {
    config.keep_candidates(objects[i], std::move(sim.grasps[i]), sim.from_cache[i]);
  }
}

}  // namespace afford::cli::mpi
