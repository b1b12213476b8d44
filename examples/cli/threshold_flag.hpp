// SPDX-License-Identifier: MIT
/// @file
/// The one parser of `--threshold manual:M|scott:M`, shared by learn,
/// evaluate, reproduce (through pipeline_flags.hpp) and neighbourhood.
#pragma once

#include <string>
#include <vector>

#include "args.hpp"

namespace afford::cli {

/// A parsed threshold policy flag: Scott's rule (eq. 15–16) or the manual
/// thresholds (eq. 14), each times a multiplier M in (0, 1e6).
struct ThresholdSpec {
  bool scott = true;        ///< scott:M (true) or manual:M (false)
  double multiplier = 1.0;  ///< M
};

/// Parses "manual:M" or "scott:M" ("manual" or "scott" alone: M = 1).
/// @throws usage_error naming @p command and the bad part.
inline ThresholdSpec parse_threshold_spec(const std::string& spec, const std::string& command) {
  const std::vector<std::string> parts = split_list(spec, ':');
  if (parts.empty() || parts.size() > 2 || (parts[0] != "manual" && parts[0] != "scott")) {
    throw usage_error(command + ": --threshold expects manual:M or scott:M, got '" + spec + "'");
  }
  ThresholdSpec t;
  t.scott = parts[0] == "scott";
  if (parts.size() == 1) return t;
  if (!parse_number(parts[1], t.multiplier) || !(t.multiplier > 0.0) || !(t.multiplier < 1e6)) {
    throw usage_error(command + ": --threshold multiplier must be a positive number, got '" +
                      parts[1] + "'");
  }
  return t;
}

}  // namespace afford::cli
