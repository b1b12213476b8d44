// SPDX-License-Identifier: MIT
/// @file
/// A simulated grasp as a picture: the object where it ended, palm and
/// fingers (green for success, red otherwise), the contact points (yellow)
/// and the grasp frame, as a PlyScene (for MeshLab & co.) and as a PNG from a
/// tiny per-face-coloured orthographic rasteriser; the open hand of either
/// hand (the parallel jaw or the SDH-2 in its pre-shape) at a grasp's start
/// pose; and write_picture(), which writes a scene as PLY and PNG seen in
/// its grasp's frame (the pictures of `afford hand` and examples/sdh2_scene).
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "afford/action/grasp.hpp"
#include "afford/action/gripper.hpp"
#include "afford/action/hand.hpp"
#include "afford/action/sdh2.hpp"
#include "afford/core/angles.hpp"
#include "afford/core/pose.hpp"
#include "afford/geometry/io.hpp"
#include "afford/geometry/triangle_mesh.hpp"
#include "ode_grasp_simulator.hpp"
#include "scene/preview.hpp"

namespace afford::ode {

/// The scene of one simulated grasp.
/// @param mesh the object's mesh in the frame the grasp refers to
/// @param grasp the grasp (its frame is drawn at the start pose)
/// @param trace the simulator's final state (OdeGraspSimulator::evaluate with a trace)
/// @param outcome colours the hand: green for success, grey when unevaluated
///        (an open hand before closing), red otherwise
inline PlyScene grasp_scene(const TriangleMesh& mesh, const Grasp& grasp, const GraspTrace& trace,
                            GraspOutcome outcome) {
  PlyScene scene;
  TriangleMesh moved = mesh;
  moved.transform(trace.T_world_object);
  scene.add_mesh(moved, {190, 190, 200});
  const Rgb hand = outcome == GraspOutcome::success       ? Rgb{40, 170, 60}
                   : outcome == GraspOutcome::unevaluated ? Rgb{150, 150, 160}
                                                          : Rgb{200, 50, 40};
  scene.add_box(trace.T_world_palm, trace.palm_half_extents, hand);
  if (trace.finger_half_extents.squaredNorm() > 0.0) {
    for (const auto& T : trace.T_world_finger) scene.add_box(T, trace.finger_half_extents, hand);
  }
  for (const TraceBox& b : trace.links) scene.add_box(b.T_world_box, b.half_extents, hand);
  for (const auto& c : trace.contacts) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = c;
    scene.add_box(T, Eigen::Vector3d::Constant(0.0015), {250, 220, 0});
  }
  scene.add_frame(grasp.T_world_gripper, 0.03);
  return scene;
}

/// The SDH-2 of @p model open in its pre-shape for @p grasp's template, at
/// @p grasp's pose (the start of a grasp, before any closing), as a trace
/// (no contacts; the object's pose is the identity: its mesh where it is).
inline GraspTrace sdh2_open_trace(const Sdh2Model& model, const Grasp& grasp) {
  GraspTrace trace;
  const Eigen::Isometry3d& T = grasp.T_world_gripper;
  const Sdh2Box palm = model.palm_box(grasp.gripper);
  trace.T_world_palm = T * palm.T_grasp_box;
  trace.palm_half_extents = palm.half_extents;
  const Sdh2Preshape p = model.preshape(grasp.gripper);
  const auto frames = model.finger_frames(grasp.gripper);
  for (const Sdh2FingerFrame& f : frames) {
    for (int k = 0; k < 2; ++k) {
      const Sdh2Box b = model.link_box(f, k, p.proximal, p.distal);
      trace.links.push_back({T * b.T_grasp_box, b.half_extents});
    }
  }
  for (const Sdh2FingerFrame& f : frames) {
    const Sdh2Box b = model.knuckle_box(f);
    trace.links.push_back({T * b.T_grasp_box, b.half_extents});
  }
  return trace;
}

/// Renders the triangles of @p scene (flat shading, per-vertex colour of each
/// face's first vertex; edges are not drawn) orthographically from azimuth /
/// elevation (rad), fitted to the scene.
inline scene::preview::Image render_scene(const PlyScene& scene, double azimuth = 0.6,
                                          double elevation = 0.45, int size = 480) {
  scene::preview::View view(azimuth, elevation, size);
  std::vector<Eigen::Vector3d> points;
  points.reserve(scene.vertices.size());
  for (const auto& v : scene.vertices) points.push_back(v.cast<double>());
  view.fit(points);
  scene::preview::Image img(size, size);
  std::vector<double> zbuf(img.pixels.size(), std::numeric_limits<double>::infinity());
  const Eigen::Vector3d key = (-view.forward + 0.6 * view.up + 0.4 * view.right).normalized();
  for (const auto& t : scene.faces) {
    const Eigen::Vector3d A = points[t[0]], B = points[t[1]], C = points[t[2]];
    const Eigen::Vector3d nn = (B - A).cross(C - A);
    if (!(nn.norm() > 0.0)) continue;
    const Eigen::Vector3d n = nn.normalized();
    const double shade =
        0.3 + 0.45 * std::abs(n.dot(view.forward)) + 0.25 * std::max(0.0, n.dot(key));
    const Rgb c0 = scene.colours[t[0]];
    const auto sh = [shade](std::uint8_t v) {
      return static_cast<std::uint8_t>(std::min(255.0, static_cast<double>(v) * shade));
    };
    const Rgb colour{sh(c0.r), sh(c0.g), sh(c0.b)};
    const Eigen::Vector3d a = view.project(A), b = view.project(B), c = view.project(C);
    scene::preview::fill_triangle(a, b, c, size, zbuf, img.pixels, colour);
  }
  return img;
}

/// The parallel jaw of geometry @p g open at @p grasp's pose (the start of
/// a grasp, before any closing), as a trace: the palm behind the fingers and
/// the two fingers with their inner faces g.opening apart across the grasp
/// frame's x, fingertips at its origin (afford/action/gripper.hpp,
/// GripperGeometry; where ParallelJaw places them). No contacts; the
/// object's pose is the identity.
inline GraspTrace parallel_open_trace(const GripperGeometry& g, const Grasp& grasp) {
  GraspTrace trace;
  const Eigen::Isometry3d& T = grasp.T_world_gripper;
  const auto at = [&T](const Eigen::Vector3d& centre) {
    Eigen::Isometry3d B = Eigen::Isometry3d::Identity();
    B.translation() = centre;
    return T * B;
  };
  trace.T_world_palm = at({0.0, 0.0, -g.finger_length - 0.5 * g.palm_thickness});
  trace.palm_half_extents = 0.5 * Eigen::Vector3d(g.palm_width, g.palm_depth, g.palm_thickness);
  for (std::size_t i = 0; i < 2; ++i) {
    const double side = i == 0 ? -1.0 : 1.0;
    trace.T_world_finger[i] =
        at({side * (0.5 * g.opening + 0.5 * g.finger_thickness), 0.0, -0.5 * g.finger_length});
  }
  trace.finger_half_extents =
      0.5 * Eigen::Vector3d(g.finger_thickness, g.finger_width, g.finger_length);
  return trace;
}

/// The open hand of @p params (its hand: the parallel jaw or the SDH-2 in
/// the pre-shape of @p grasp's template) at @p grasp's start pose.
inline GraspTrace open_trace(const SimulatorParams& params, const Grasp& grasp) {
  return params.hand == Hand::sdh2 ? sdh2_open_trace(params.sdh2.model, grasp)
                                   : parallel_open_trace(params.grippers[grasp.gripper], grasp);
}

/// The open hand of @p params for template @p t alone, in its grasp frame
/// (the grasp at the identity): palm darker than fingers, and the frame.
inline PlyScene preshape_scene(const SimulatorParams& params, GripperTemplate t) {
  Grasp g;
  g.gripper = t;
  const GraspTrace trace = open_trace(params, g);
  PlyScene scene;
  const Rgb palm{120, 120, 130}, finger{150, 150, 160};
  scene.add_box(trace.T_world_palm, trace.palm_half_extents, palm);
  if (trace.finger_half_extents.squaredNorm() > 0.0) {
    for (const auto& T : trace.T_world_finger) scene.add_box(T, trace.finger_half_extents, finger);
  }
  for (const TraceBox& b : trace.links) scene.add_box(b.T_world_box, b.half_extents, finger);
  scene.add_frame(g.T_world_gripper, 0.04);
  return scene;
}

/// How a picture is seen: azimuth and elevation (rad) of the orthographic
/// view in the grasp's frame turned so that the hand approaches from above,
/// and the PNG's width and height in pixels.
struct PictureView {
  double azimuth = 0.35;
  double elevation = 0.3;
  int size = 560;
};

/// The default view of @p hand's template @p t: the SDH-2's SidePinch from
/// the thumb's side, so that the two fingers opposing it stand side by side
/// behind it; its Top from aside, the three spread fingers apart; the
/// parallel jaw from across its closing axis, the two fingers apart.
inline PictureView default_view(Hand hand, GripperTemplate t) {
  PictureView v;
  if (hand == Hand::parallel) {
    v.azimuth = 1.2;
  } else {
    v.azimuth = t == GripperTemplate::side_pinch ? 0.35 : -1.1;
  }
  return v;
}

/// Writes @p scene as <dir>/<stem>.ply and its rendering as <dir>/<stem>.png
/// (both atomically), the scene moved into the frame of @p grasp turned so
/// that the hand approaches from above (the grasp's z downwards), seen as
/// @p view says.
inline void write_picture(const std::filesystem::path& dir, const std::string& stem, PlyScene scene,
                          const Grasp& grasp, const PictureView& view) {
  const Eigen::Isometry3d T_view_world =
      Eigen::Isometry3d(Eigen::AngleAxisd(pi, Eigen::Vector3d::UnitX())) *
      rigid_inverse(grasp.T_world_gripper);
  for (auto& v : scene.vertices) v = (T_view_world * v.cast<double>()).cast<float>();
  write_ply(dir / (stem + ".ply"), scene);
  scene::preview::write_png(dir / (stem + ".png"),
                            render_scene(scene, view.azimuth, view.elevation, view.size));
}

}  // namespace afford::ode
