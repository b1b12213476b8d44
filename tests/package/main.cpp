// SPDX-License-Identifier: MIT
// Consumer of the installed package: includes the umbrella header and uses a
// few types, so a broken install (missing header, missing dependency) fails.
#include <afford/afford.hpp>
#include <cstdio>

int main() {
  afford::RandomStream rng(1, {2, 3});
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()));
  const double theta = afford::rotation_distance(Eigen::Quaterniond::Identity(), q);
  std::printf("afford %s: theta=%.3f u=%.3f\n", afford::version_string, theta, rng.uniform());
  return (theta > 0.49 && theta < 0.51) ? 0 : 1;
}
