// SPDX-License-Identifier: MIT
/// @file
/// Umbrella header: the whole library except the simulator backends
/// (examples/ode_sim), which need ODE and are included on their own.
#pragma once

#include "afford/version.hpp"

#include "afford/core/angles.hpp"
#include "afford/core/atomic_file.hpp"
#include "afford/core/concepts.hpp"
#include "afford/core/error.hpp"
#include "afford/core/hash.hpp"
#include "afford/core/parallel.hpp"
#include "afford/core/pose.hpp"
#include "afford/core/random.hpp"
#include "afford/core/rotation.hpp"

#include "afford/geometry/bvh.hpp"
#include "afford/geometry/io.hpp"
#include "afford/geometry/kdtree.hpp"
#include "afford/geometry/object_sets.hpp"
#include "afford/geometry/ply_reader.hpp"
#include "afford/geometry/point_cloud.hpp"
#include "afford/geometry/sampling.hpp"
#include "afford/geometry/shapes.hpp"
#include "afford/geometry/triangle_mesh.hpp"

#include "afford/perception/boundary.hpp"
#include "afford/perception/features_csv.hpp"
#include "afford/perception/pair_sampling.hpp"
#include "afford/perception/relations.hpp"
#include "afford/perception/subfeatures.hpp"
#include "afford/perception/surflings.hpp"
#include "afford/perception/visualise.hpp"

#include "afford/action/candidates.hpp"
#include "afford/action/grasp.hpp"
#include "afford/action/gripper.hpp"

#include "afford/learning/combine.hpp"
#include "afford/learning/database.hpp"
#include "afford/learning/metric.hpp"
#include "afford/learning/neighbourhood.hpp"
#include "afford/learning/particle.hpp"
#include "afford/learning/particle_csv.hpp"
#include "afford/learning/thresholds.hpp"
#include "afford/learning/two_stage.hpp"

#include "afford/prediction/direct.hpp"
#include "afford/prediction/voting.hpp"

#include "afford/evaluation/curves.hpp"
#include "afford/evaluation/folds.hpp"
#include "afford/evaluation/histogram.hpp"
#include "afford/evaluation/relative_action_map.hpp"
#include "afford/evaluation/support_sweep.hpp"

#include "afford/simulation/depth_sensor.hpp"
#include "afford/simulation/grasp_simulator.hpp"
