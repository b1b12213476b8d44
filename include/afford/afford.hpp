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
#include "afford/core/parallel.hpp"
#include "afford/core/pose.hpp"
#include "afford/core/random.hpp"
#include "afford/core/rotation.hpp"

#include "afford/geometry/io.hpp"
#include "afford/geometry/point_cloud.hpp"
#include "afford/geometry/sampling.hpp"
#include "afford/geometry/triangle_mesh.hpp"
