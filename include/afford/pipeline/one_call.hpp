// SPDX-License-Identifier: MIT
/// @file
/// The library's whole job in one call each, over a Pipeline
/// (pipeline/pipeline.hpp): learn a database from objects, and predict the
/// success of candidate grasps on a novel object.
#pragma once

#include <cstddef>
#include <vector>

#include "afford/pipeline/pipeline.hpp"

namespace afford {

/// Prepares @p objects (sense, features, candidates, simulation) and learns
/// an ActionPerceptionDB of relation type R at granularity @p sigma from
/// all of them, recording how it was learned in the model.
/// @tparam R a FeatureRelation (e.g. afford::U2)
/// @param pipeline a Pipeline (its sensor, simulator, cache and options are used)
/// @throws afford::invalid_argument when the objects give no particles.
template <FeatureRelation R, class P>
LearnedModel<R> learn_database(const P& pipeline, std::vector<PipelineObject>& objects,
                               std::size_t sigma, const LearnOptions& learn = {}) {
  pipeline.prepare(objects);
  std::vector<PipelineObject*> training;
  training.reserve(objects.size());
  for (auto& o : objects) training.push_back(&o);
  return pipeline.template learn<R>(training, sigma, learn);
}

/// Senses @p object, makes its candidate grasps (not simulated: a novel
/// object's outcomes are what is predicted) and votes on each with @p db
/// (Alg. 3). Prediction i belongs to object.grasps[i]; a candidate with no
/// vote has no probability.
template <FeatureRelation R, class P>
std::vector<CandidatePrediction> predict_grasps(const P& pipeline,
                                                const ActionPerceptionDB<R, Grasp>& db,
                                                PipelineObject& object, std::size_t sigma,
                                                const LearnOptions& learn = {}) {
  pipeline.prepare(object, pipeline.options.threads, /*simulate_grasps=*/false);
  std::vector<CandidatePrediction> details;
  pipeline.template predict<R>(DatabaseVoter<R>(db, learn.database_probability), object, sigma,
                               learn, pipeline.options.threads, &details);
  return details;
}

}  // namespace afford
