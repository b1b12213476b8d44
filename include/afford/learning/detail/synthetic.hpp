// SPDX-License-Identifier: MIT
/// @file
/// Internal: structured synthetic particle sets for benchmarks, tests and
/// examples, loosely after the reference implementations' particle generator: positions in
/// thin disc clusters at kind-dependent standoffs within 0.12 m, approach
/// directions with ~6° noise and roll in 32 steps, half of the quaternion
/// signs flipped, plain angles in modes over [0, π], azimuths in modes at
/// 0, ±π/2 and π (straddling the wrap), lengths in [0.01, 0.15], E ≈ 20–40 %.
/// Deterministic for (n, seed). No stability promise.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "afford/core/angles.hpp"
#include "afford/core/concepts.hpp"
#include "afford/core/pose.hpp"
#include "afford/core/random.hpp"
#include "afford/learning/particle.hpp"

namespace afford::detail {

/// Generates @p n particles of relation R, action A.
template <FeatureRelation R, Action A = PoseAction>
std::vector<Particle<R, A>> synthetic_particles(std::size_t n, std::uint64_t seed) {
  constexpr std::size_t K = relation_traits<R>::parameter_count;
  RandomStream rng(seed, {0x5157ULL});
  const std::size_t faces = 8 + rng.below(5);
  struct Face {
    Eigen::Vector3d normal, centre, e1, e2;
    double spread1, spread2, spread_n, roll, quality, p_kind1;
  };
  std::vector<Face> f(faces);
  for (auto& fc : f) {
    const double r = rng.uniform();
    Eigen::Vector3d nrm;
    if (r < 0.4) {
      nrm = Eigen::Vector3d(rng.normal(0, 0.08), rng.normal(0, 0.08), 1.0);
      fc.centre = Eigen::Vector3d(rng.normal(0, 0.04), rng.normal(0, 0.04), 0.0);
    } else if (r < 0.8) {
      const double phi = static_cast<double>(rng.below(4)) * 0.5 * pi + rng.normal(0, 0.1);
      nrm = Eigen::Vector3d(std::cos(phi), std::sin(phi), rng.normal(0, 0.1));
      fc.centre = nrm.normalized() * rng.uniform(0.02, 0.06) +
                  Eigen::Vector3d(0, 0, -rng.uniform(0.02, 0.06));
    } else {
      nrm = Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal() + 0.8);
      fc.centre = Eigen::Vector3d(rng.normal(0, 0.035), rng.normal(0, 0.035), rng.normal(0, 0.035));
    }
    fc.normal = nrm.normalized();
    fc.e1 = any_orthogonal(fc.normal);
    fc.e2 = fc.normal.cross(fc.e1);
    fc.spread1 = rng.uniform(0.01, 0.03);
    fc.spread2 = rng.uniform(0.01, 0.03);
    fc.spread_n = rng.uniform(0.002, 0.005);
    fc.roll = rng.uniform(-pi, pi);
    fc.quality = rng.normal(0.0, 1.5);
    fc.p_kind1 = rng.uniform(0.2, 0.8);
  }
  const double offset = rng.uniform(-1.8, -0.8);
  std::vector<Particle<R, A>> out(n);
  const std::array<double, 2> standoff{0.012, 0.035};
  for (std::size_t i = 0; i < n; ++i) {
    RandomStream r(seed, {0x5157ULL, i + 1});
    const Face& fc = f[r.below(faces)];
    Particle<R, A> p;
    p.kind = r.uniform() < fc.p_kind1 ? 1 : 0;
    p.object = static_cast<std::int32_t>(r.below(8));
    Eigen::Vector3d pos;
    double u1 = 0.0;
    double u2 = 0.0;
    for (int tries = 0; tries < 100; ++tries) {
      u1 = r.normal() * fc.spread1;
      u2 = r.normal() * fc.spread2;
      const double h = standoff[static_cast<std::size_t>(p.kind)] + r.normal() * fc.spread_n;
      pos = fc.centre + u1 * fc.e1 + u2 * fc.e2 + h * fc.normal;
      if (pos.norm() < 0.12) break;
    }
    p.position = pos;
    const Eigen::Vector3d noise(r.normal(0, 0.105), r.normal(0, 0.105), r.normal(0, 0.105));
    const Eigen::Vector3d approach =
        (Eigen::AngleAxisd(noise.norm(),
                           noise.norm() > 0 ? noise.normalized() : Eigen::Vector3d::UnitZ()) *
         (-fc.normal))
            .normalized();
    const double roll =
        fc.roll + static_cast<double>(r.below(32)) * (two_pi / 32.0) + r.normal(0, 0.01);
    const Eigen::Matrix3d base =
        frame_from_normal_and_direction(approach, any_orthogonal(approach));
    Eigen::Quaterniond q(base * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()));
    q.normalize();
    if (r.uniform() < 0.5) q.coeffs() = -q.coeffs();
    p.rotation = q;
    double a2 = 0.0;
    for (std::size_t j = 0; j < K; ++j) {
      const auto jj = static_cast<Eigen::Index>(j);
      switch (relation_traits<R>::parameter_kinds[j]) {
        case ParameterKind::angle: {
          const double mode = static_cast<double>(r.below(3)) * 0.5 * pi;
          const double v = std::fabs(wrap_angle(mode + r.normal(0, 0.08)));
          p.parameters[jj] = v;
          a2 = v;
          break;
        }
        case ParameterKind::azimuth: {
          const double mode = static_cast<double>(r.below(4)) * 0.5 * pi - pi;
          p.parameters[jj] = r.uniform() < 0.2 ? wrap_angle(r.uniform(-pi, pi))
                                               : wrap_angle(mode + r.normal(0, 0.08));
          break;
        }
        case ParameterKind::length:
          p.parameters[jj] = std::clamp(r.uniform(0.01, 0.15) + r.normal(0, 0.002), 0.01, 0.15);
          break;
      }
    }
    const double in_plane = std::hypot(u1 / fc.spread1, u2 / fc.spread2);
    const double score = fc.quality + (p.kind == 1 ? 1.0 : -1.0) * (fc.p_kind1 - 0.5) * 3.0 -
                         0.6 * in_plane + 0.5 * std::cos(2.0 * a2) + offset;
    p.evaluation = r.uniform() < 1.0 / (1.0 + std::exp(-score)) ? 1.0 : 0.0;
    p.relation_index = p.action_index = static_cast<std::uint32_t>(i);
    out[i] = p;
  }
  return out;
}

}  // namespace afford::detail
