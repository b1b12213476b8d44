// SPDX-License-Identifier: MIT
// quickstart: the library's whole job through the pipeline facade. Learns an
// ActionPerceptionDB (relation U2, sigma 5) from six built-in box-like
// objects, then predicts which candidate grasps on an unseen one will hold
// and checks the prediction against the simulator.
#include <cstdio>

#include "afford/afford.hpp"
#include "ode/describe.hpp"        // the ODE simulator, cacheable by the pipeline
#include "scene/depth_camera.hpp"  // the four-camera rig of the paper's Fig. 16

int main() {
  afford::Pipeline<afford::scene::DepthCameraRig, afford::ode::OdeGraspSimulator> pipeline(
      afford::scene::make_fig16_rig(), afford::ode::OdeGraspSimulator{});
  pipeline.options.candidate_frames = 6;  // small: 6 surflings x 2 templates x 32 rotations
  afford::LearnOptions learn;
  learn.particles_per_object = 3000;

  auto objects = afford::builtin_objects(afford::ObjectSet::box, 7, /*seed=*/1);
  afford::PipelineObject unseen = std::move(objects.back());
  objects.pop_back();
  const auto model = afford::learn_database<afford::U2>(pipeline, objects, /*sigma=*/5, learn);
  std::printf("learned %zu particles from %zu objects\n", model.db.size(), objects.size());

  pipeline.prepare(unseen);  // sense and simulate the unseen object: ground truth to compare
  const afford::DatabaseVoter<afford::U2> voter(model.db, false);
  const auto predictions = pipeline.predict<afford::U2>(voter, unseen, 5, learn, 0);
  const afford::SelectionCurve curve = afford::selection_curve({predictions});
  const afford::TopPoint top = afford::top_point(curve);
  std::printf("%s: random chance %.2f, success of the grasps predicted best %.2f (tau %.2f)\n",
              unseen.name.c_str(), curve.random, top.avg1, top.tau);
  return top.avg1 >= curve.random ? 0 : 1;
}
