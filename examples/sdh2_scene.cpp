// SPDX-License-Identifier: MIT
// sdh2_scene: the Schunk SDH-2 in its two pre-shapes (paper Fig. 18) and in
// simulated grasps (Fig. 15), as PLY scenes and PNG renderings. For each
// template it simulates SDH-2 candidates on an object (SidePinch: a cup of
// the open set; Top: a pitcher of the open set and a 6 cm cube) until the
// first success, and writes
//   sdh2_<Template>_<object>_open.{ply,png}   the open, pre-shaped hand at the start pose
//   sdh2_<Template>_<object>_grasp.{ply,png}  where hand and object ended (green: held)
//   sdh2_<Template>_preshape.{ply,png}        the open hand alone, in its grasp frame
//
//   sdh2_scene [OUT_DIR]      (default: the current directory)
//
// `afford hand` (docs/cli.md) draws the same pictures for any object, grasp
// CSV row and either hand, with the same rendering (ode/grasp_scene.hpp).
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "afford/action/candidates.hpp"
#include "afford/action/hand.hpp"
#include "afford/core/angles.hpp"
#include "afford/core/pose.hpp"
#include "afford/geometry/object_sets.hpp"
#include "afford/geometry/sampling.hpp"
#include "afford/simulation/grasp_simulator.hpp"
#include "ode/grasp_scene.hpp"
#include "ode/hands.hpp"
#include "ode/ode_grasp_simulator.hpp"

static_assert(afford::GraspSimulator<afford::ode::OdeGraspSimulator>);

namespace {

using afford::GripperTemplate;

/// The open hand of template @p t alone, in its grasp frame.
void write_preshape(const afford::ode::SimulatorParams& params, GripperTemplate t,
                    const std::filesystem::path& dir) {
  afford::ode::write_picture(dir, "sdh2_" + std::string(afford::name(t)) + "_preshape",
                             afford::ode::preshape_scene(params, t), afford::Grasp{},
                             afford::ode::default_view(afford::Hand::sdh2, t));
}

/// Simulates SDH-2 candidates of template @p t on @p object until the first
/// success and writes its open and final scenes; returns 0 when one was found.
int show(const afford::ode::SimulatorParams& params, const afford::Object& object,
         GripperTemplate t, std::size_t samples_n, const std::filesystem::path& dir) {
  afford::ode::OdeGraspSimulator sim(params);
  const auto prepared = sim.prepare(object.mesh, object.info.mass_hint / object.mesh.volume());
  afford::RandomStream rng(3, {static_cast<std::uint64_t>(object.info.id)});
  const afford::PointCloud samples = afford::sample_surface(object.mesh, samples_n, rng);
  std::vector<Eigen::Isometry3d> frames;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    frames.push_back(afford::make_pose(samples.points[i], samples.normals[i],
                                       afford::any_orthogonal(samples.normals[i])));
  }
  const std::vector<GripperTemplate> templates{t};
  for (const auto& g : afford::make_candidates(frames, templates)) {
    afford::ode::GraspTrace trace;
    const auto r = sim.evaluate(prepared, g, &trace);
    if (r.outcome != afford::GraspOutcome::success) continue;
    const std::string stem = "sdh2_" + std::string(afford::name(t)) + "_" + object.info.name;
    const afford::ode::GraspTrace open = afford::ode::open_trace(params, g);
    const afford::ode::PictureView view = afford::ode::default_view(afford::Hand::sdh2, t);
    afford::ode::write_picture(
        dir, stem + "_open",
        afford::ode::grasp_scene(object.mesh, g, open, afford::GraspOutcome::unevaluated), g, view);
    afford::ode::write_picture(dir, stem + "_grasp",
                               afford::ode::grasp_scene(object.mesh, g, trace, r.outcome), g, view);
    std::printf("%s: %s (%s), slip %.4f m / %.3f rad, %u steps, contacts %d/%d/%d\n", stem.c_str(),
                std::string(afford::name(r.outcome)).c_str(), r.reason.c_str(), r.slip_distance,
                r.slip_angle, r.steps, r.finger_contacts[0], r.finger_contacts[1],
                r.finger_contacts[2]);
    return 0;
  }
  std::fprintf(stderr, "%s: no successful %s grasp among the candidates\n",
               object.info.name.c_str(), std::string(afford::name(t)).c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::filesystem::path dir = argc > 1 ? argv[1] : ".";
    std::filesystem::create_directories(dir);
    const afford::ode::SimulatorParams params = afford::ode::simulator_params(afford::Hand::sdh2);
    int rc = 0;
    for (const GripperTemplate t : afford::all_gripper_templates) write_preshape(params, t, dir);
    rc |= show(params, afford::find_object(afford::ObjectSet::open, "cup_0"),
               GripperTemplate::side_pinch, 200, dir);
    rc |= show(params, afford::find_object(afford::ObjectSet::open, "pitcher_0"),
               GripperTemplate::top, 200, dir);
    rc |= show(params, afford::find_object(afford::ObjectSet::box, "cube_1"), GripperTemplate::top,
               40, dir);
    return rc;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
