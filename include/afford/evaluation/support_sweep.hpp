// SPDX-License-Identifier: MIT
/// @file
/// The support-filter sweep of the paper's §6.4 (Figs. 27–28): the same
/// learning and voting repeated with the stage-1 support filter at the
/// deciles 0, 0.1, …, 1.0, one selection curve per level. The filter itself
/// belongs to the two-stage analysis (learning/); this header only holds the
/// levels and the results and writes them.
#pragma once

#include <cmath>
#include <cstddef>
#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include "afford/core/atomic_file.hpp"
#include "afford/core/error.hpp"
#include "afford/evaluation/curves.hpp"

namespace afford {

/// Support levels 0, step, …, 1 (the paper's deciles for step = 0.1).
/// Level q keeps each training object's top (1 − q) fraction of stage-1
/// particles by support, ties broken by particle index (SupportFilterKind::rank,
/// learning/two_stage.hpp), so every level keeps a different number of
/// particles (level 1: the single best-supported particle of each object).
/// @throws afford::invalid_argument unless 1/step is a positive integer.
inline std::vector<double> support_levels(double step = 0.1) {
  if (!(step > 0.0) || step > 1.0 || std::fabs(std::round(1.0 / step) * step - 1.0) > 1e-9) {
    throw invalid_argument("support_levels: 1/step must be a positive integer, got step " +
                           format_number(step));
  }
  const auto n = static_cast<std::size_t>(std::round(1.0 / step));
  std::vector<double> levels;
  for (std::size_t k = 0; k <= n; ++k) {
    levels.push_back(static_cast<double>(k) / static_cast<double>(n));
  }
  return levels;
}

/// One level of the sweep: the level, the resulting database size and curve.
struct SupportSweepEntry {
  double level = 0.0;            ///< support level in [0, 1]
  std::size_t db_particles = 0;  ///< particles in the stage-2 database at this level
  SelectionCurve curve;          ///< voting curve on the test objects
};

/// True when the database shrinks strictly from each level of @p sweep to
/// the next (sorted by level): what the rank filter guarantees whenever every
/// object has more particles than levels, unlike a filter by support value,
/// whose ties made levels 0 and 0.5 one database.
inline bool strictly_shrinking(const std::vector<SupportSweepEntry>& sweep) {
  for (std::size_t i = 1; i < sweep.size(); ++i) {
    if (!(sweep[i].level > sweep[i - 1].level) ||
        !(sweep[i].db_particles < sweep[i - 1].db_particles)) {
      return false;
    }
  }
  return true;
}

/// Writes a sweep as one long CSV:
/// `level,db_particles,tau,avg1,avg2,random,coverage`.
inline void write_support_sweep_csv(std::ostream& out,
                                    const std::vector<SupportSweepEntry>& sweep) {
  out << "level,db_particles,tau,avg1,avg2,random,coverage\n";
  for (const auto& e : sweep) {
    for (const auto& p : e.curve.points) {
      out << csv_number(e.level) << ',' << e.db_particles << ',' << csv_number(p.tau) << ','
          << csv_number(p.avg1) << ',' << csv_number(p.avg2) << ',' << csv_number(e.curve.random)
          << ',' << csv_number(p.coverage) << '\n';
    }
  }
}

/// Writes a sweep to @p path atomically. @throws afford::io_error
inline void write_support_sweep_csv(const std::filesystem::path& path,
                                    const std::vector<SupportSweepEntry>& sweep) {
  write_file_atomically(path, [&](std::ostream& out) { write_support_sweep_csv(out, sweep); });
}

}  // namespace afford
