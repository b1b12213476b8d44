// SPDX-License-Identifier: MIT
/// @file
/// Surflings as CSV, one row per surfling, with the columns
/// `x,y,z,nx,ny,nz,ax,ay,az,boundary,bx,by,bz,size` (the `afford features`
/// output): centre, unit normal, the PCA frame's x axis, boundary flag
/// (0/1), boundary direction (zeros when not a boundary surfling) and size
/// (the surfling's radius, m). Written atomically.
#pragma once

#include <filesystem>
#include <limits>
#include <ostream>
#include <string_view>
#include <vector>

#include "afford/core/atomic_file.hpp"
#include "afford/perception/surflings.hpp"

namespace afford {

/// The CSV header line (without newline).
inline constexpr std::string_view features_csv_header =
    "x,y,z,nx,ny,nz,ax,ay,az,boundary,bx,by,bz,size";

/// Writes the CSV (header + one row per surfling) to @p out. Numbers are
/// written with 12 significant digits.
inline void write_features_csv(std::ostream& out, const std::vector<Surfling>& surflings) {
  out.precision(12);
  out << features_csv_header << '\n';
  for (const Surfling& s : surflings) {
    const Eigen::Vector3d c = s.centre();
    const Eigen::Vector3d n = s.normal();
    const Eigen::Vector3d a = s.x_axis();
    const Eigen::Vector3d b = s.boundary ? s.boundary_direction : Eigen::Vector3d::Zero();
    out << c.x() << ',' << c.y() << ',' << c.z() << ',' << n.x() << ',' << n.y() << ',' << n.z()
        << ',' << a.x() << ',' << a.y() << ',' << a.z() << ',' << (s.boundary ? 1 : 0) << ','
        << b.x() << ',' << b.y() << ',' << b.z() << ',' << s.radius << '\n';
  }
}

/// Writes the CSV to @p path atomically.
/// @throws afford::io_error when the file cannot be written.
inline void write_features_csv(const std::filesystem::path& path,
                               const std::vector<Surfling>& surflings) {
  write_file_atomically(path, [&](std::ostream& out) { write_features_csv(out, surflings); });
}

}  // namespace afford
