// SPDX-License-Identifier: MIT
/// @file
/// One row of a grasp CSV read back (`afford hand --grasps FILE --row N`):
/// the CSVs of `afford simulate` (object,template,x,y,z,qw,qx,qy,qz,outcome,
/// reason[,robust_e]) and of `afford predict --csv` (candidate,gripper,x,...,
/// no object, no outcome), columns found by name; and what the CSV's meta
/// file (GRASPS.csv.meta.txt of simulate) records: the hand, the seed, each
/// user mesh's density and the simulator's version.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "afford/action/gripper.hpp"
#include "afford/action/hand.hpp"
#include "afford/core/csv.hpp"
#include "afford/core/error.hpp"
#include "afford/core/pose.hpp"
#include "args.hpp"

namespace afford::cli {

/// One row of a grasp CSV.
struct GraspCsvRow {
  std::string object;  ///< empty when the CSV has no object column (predict's)
  GripperTemplate gripper = GripperTemplate::side_pinch;
  /// The pose as read (from_xyzq()), in the mesh's own frame.
  Eigen::Isometry3d T_object_gripper = Eigen::Isometry3d::Identity();
  std::string outcome;  ///< empty when the CSV has no outcome column
  std::string reason;   ///< empty when the CSV has no reason column
};

namespace detail_grasp_csv {

/// The index of the first of @p names in @p header, or std::nullopt.
inline std::optional<std::size_t> column(const std::vector<std::string>& header,
                                         std::initializer_list<const char*> names) {
  for (const char* n : names) {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == n) return i;
    }
  }
  return std::nullopt;
}

/// The row's number in column @p c (named @p col), or an io_error naming
/// the file, line and column.
inline double number(const std::vector<std::string>& f, std::size_t c, const std::string& col,
                     const std::string& where) {
  double v = 0.0;
  if (!parse_number(f[c], v) || !std::isfinite(v)) {
    throw io_error(where + ", column '" + col + "': expected a finite number, got '" + f[c] + "'");
  }
  return v;
}

}  // namespace detail_grasp_csv

/// Row @p row (1 = the first after the header) of the grasp CSV @p path.
/// @throws usage_error when a column the row needs is missing (naming it and
///         the header) or the CSV has fewer rows (naming how many);
///         afford::io_error for an unreadable file or a bad field (naming
///         file, line and column).
inline GraspCsvRow read_grasp_csv_row(const std::filesystem::path& path, std::size_t row) {
  namespace d = detail_grasp_csv;
  std::ifstream in(path);
  const std::string file = path.string();
  if (!in) throw io_error("cannot read --grasps '" + file + "'");
  std::string line;
  if (!std::getline(in, line)) throw io_error("--grasps '" + file + "' is empty (no header)");
  const auto header = split_csv_record(line);
  if (!header) throw io_error(file + ", line 1: unclosed quote in the header");
  const auto need = [&](std::initializer_list<const char*> names) {
    if (const auto c = d::column(*header, names)) return *c;
    throw usage_error("hand: --grasps " + file + " has no column '" + *names.begin() +
                      "' (its header: " + line +
                      "); a grasp CSV of afford simulate or afford predict --csv has "
                      "template (or gripper),x,y,z,qw,qx,qy,qz");
  };
  const std::size_t c_template = need({"template", "gripper"});
  std::vector<std::size_t> c_pose;
  for (const char* n : {"x", "y", "z", "qw", "qx", "qy", "qz"}) c_pose.push_back(need({n}));
  std::size_t rows = 0;
  std::string wanted;
  while (std::getline(in, line)) {
    if (line.empty() || line == "\r") continue;
    if (++rows == row) wanted = line;
  }
  if (rows < row) {
    throw usage_error("hand: --row " + std::to_string(row) + ": " + file + " has " +
                      std::to_string(rows) + " rows" +
                      (rows > 0 ? " (--row 1.." + std::to_string(rows) + ")" : std::string()));
  }
  const std::string where = file + ", row " + std::to_string(row);
  const auto f = split_csv_record(wanted);
  if (!f || f->size() != header->size()) {
    throw io_error(where + ": expected " + std::to_string(header->size()) + " fields, got " +
                   (f ? std::to_string(f->size()) : std::string("an unclosed quote")));
  }
  GraspCsvRow r;
  const std::string& t = (*f)[c_template];
  const auto g = gripper_template_from_name(t);
  if (!g) throw io_error(where + ": unknown template '" + t + "' (SidePinch or Top)");
  r.gripper = *g;
  std::vector<double> v;
  for (std::size_t k = 0; k < c_pose.size(); ++k) {
    v.push_back(d::number(*f, c_pose[k], (*header)[c_pose[k]], where));
  }
  const Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
  if (!(q.norm() > 0.0)) throw io_error(where + ": the quaternion qw,qx,qy,qz is zero");
  r.T_object_gripper = from_xyzq({v[0], v[1], v[2]}, q);
  if (const auto c = d::column(*header, {"object"})) r.object = (*f)[*c];
  if (const auto c = d::column(*header, {"outcome"})) r.outcome = (*f)[*c];
  if (const auto c = d::column(*header, {"reason"})) r.reason = (*f)[*c];
  return r;
}

/// What a grasp CSV's meta file (GRASPS.csv.meta.txt) records.
struct GraspCsvMeta {
  bool exists = false;
  std::optional<Hand> hand;  ///< the parallel jaw unless it says hand=sdh2
  std::optional<std::uint64_t> seed;
  std::map<std::string, double> densities;  ///< density.<object>
  std::string simulator;                    ///< simulator=<version>
};

/// Reads @p path's key=value lines (a missing file: nothing known).
/// @throws afford::io_error for a seed or density that is not a number.
inline GraspCsvMeta read_grasp_csv_meta(const std::filesystem::path& path) {
  GraspCsvMeta m;
  std::ifstream in(path);
  if (!in) return m;
  m.exists = true;
  m.hand = Hand::parallel;
  std::string line;
  for (std::size_t n = 1; std::getline(in, line); ++n) {
    const auto eq = line.find('=');
    if (line.empty() || line[0] == '#' || eq == std::string::npos) continue;
    const std::string key = line.substr(0, eq), value = line.substr(eq + 1);
    const std::string where = path.string() + ", line " + std::to_string(n) + ": " + key;
    if (key == "hand") {
      m.hand = hand_from_name(value);
      if (!m.hand) throw io_error(where + ": unknown hand '" + value + "'");
    } else if (key == "simulator") {
      m.simulator = value;
    } else if (key == "seed") {
      std::int64_t s = 0;
      if (!parse_integer(value, s) || s < 0) throw io_error(where + ": not a seed: " + value);
      m.seed = static_cast<std::uint64_t>(s);
    } else if (key.rfind("density.", 0) == 0) {
      double d = 0.0;
      if (!parse_number(value, d) || !(d > 0.0)) throw io_error(where + ": not a density");
      m.densities[key.substr(8)] = d;
    }
  }
  return m;
}

}  // namespace afford::cli
