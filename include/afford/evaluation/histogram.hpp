// SPDX-License-Identifier: MIT
/// @file
/// The learning outcome of the paper's §6.1 (Figs. 20–21): a 2D histogram of
/// the support s and probability P of a learned database's particles, with
/// the log10 of each bin's count as the colour.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <limits>
#include <ostream>
#include <string>
#include <vector>

#include "afford/core/atomic_file.hpp"
#include "afford/core/error.hpp"
#include "afford/evaluation/curves.hpp"

namespace afford {

/// A support × probability histogram.
/// Bin (i, j) counts the particles with support in [support_edges[i],
/// support_edges[i+1]) and probability in [probability_edges[j],
/// probability_edges[j+1]); the last bin of each axis is closed on the right.
/// Invariant: counts.size() == support_bins · probability_bins, row-major in
/// support (counts[i · probability_bins + j]).
struct SupportProbabilityHistogram {
  std::size_t support_bins = 0;
  std::size_t probability_bins = 0;
  std::vector<double> support_edges;      ///< support_bins + 1 increasing edges
  std::vector<double> probability_edges;  ///< probability_bins + 1 edges over [0, 1]
  std::vector<std::size_t> counts;        ///< per bin
  std::size_t total = 0;                  ///< particles counted

  /// Count of bin (i, j).
  [[nodiscard]] std::size_t count(std::size_t i, std::size_t j) const {
    return counts[i * probability_bins + j];
  }
  /// log10 of the count of bin (i, j); NaN for an empty bin (drawn blank, as in Fig. 20).
  [[nodiscard]] double log10_count(std::size_t i, std::size_t j) const {
    const std::size_t c = count(i, j);
    return c == 0 ? std::numeric_limits<double>::quiet_NaN() : std::log10(static_cast<double>(c));
  }
};

/// Options of support_probability_histogram().
struct HistogramOptions {
  std::size_t support_bins = 40;      ///< bins along the support axis
  std::size_t probability_bins = 20;  ///< bins along the probability axis
  /// Upper end of the support axis; 0 = the largest support in the data.
  double max_support = 0.0;
};

/// Bins the (support, probability) pairs of a learned database (eq. 8–9).
/// Supports above the axis' end fall in the last bin.
/// @param supports s_k per particle (≥ 1 for a database entry)
/// @param probabilities P_k per particle, in [0, 1]
/// @throws afford::invalid_argument on size mismatch, zero bins, or a P
///         outside [0, 1] / a negative or non-finite support (naming the index).
inline SupportProbabilityHistogram support_probability_histogram(
    const std::vector<double>& supports, const std::vector<double>& probabilities,
    const HistogramOptions& options = {}) {
  if (supports.size() != probabilities.size()) {
    throw invalid_argument("support_probability_histogram: " + std::to_string(supports.size()) +
                           " supports but " + std::to_string(probabilities.size()) +
                           " probabilities");
  }
  if (options.support_bins == 0 || options.probability_bins == 0) {
    throw invalid_argument("support_probability_histogram: bin counts must be positive");
  }
  double max_s = options.max_support;
  for (std::size_t k = 0; k < supports.size(); ++k) {
    if (!std::isfinite(supports[k]) || supports[k] < 0.0) {
      throw invalid_argument("support_probability_histogram: particle " + std::to_string(k) +
                             ": support " + format_number(supports[k]) + " is invalid");
    }
    if (!std::isfinite(probabilities[k]) || probabilities[k] < 0.0 || probabilities[k] > 1.0) {
      throw invalid_argument("support_probability_histogram: particle " + std::to_string(k) +
                             ": probability " + format_number(probabilities[k]) +
                             " is not in [0, 1]");
    }
    if (options.max_support <= 0.0) max_s = std::max(max_s, supports[k]);
  }
  if (!(max_s > 0.0)) max_s = 1.0;
  SupportProbabilityHistogram h;
  h.support_bins = options.support_bins;
  h.probability_bins = options.probability_bins;
  const auto ns = static_cast<double>(h.support_bins);
  const auto np = static_cast<double>(h.probability_bins);
  for (std::size_t i = 0; i <= h.support_bins; ++i) {
    h.support_edges.push_back(max_s * static_cast<double>(i) / ns);
  }
  for (std::size_t j = 0; j <= h.probability_bins; ++j) {
    h.probability_edges.push_back(static_cast<double>(j) / np);
  }
  h.counts.assign(h.support_bins * h.probability_bins, 0);
  for (std::size_t k = 0; k < supports.size(); ++k) {
    const double fs = std::floor(supports[k] / max_s * ns);
    const double fp = std::floor(probabilities[k] * np);
    const auto i = static_cast<std::size_t>(std::clamp(fs, 0.0, ns - 1.0));
    const auto j = static_cast<std::size_t>(std::clamp(fp, 0.0, np - 1.0));
    ++h.counts[i * h.probability_bins + j];
    ++h.total;
  }
  return h;
}

/// Writes @p h as CSV: `support_lo,support_hi,p_lo,p_hi,count,log10_count`
/// (log10_count "nan" for empty bins), one row per bin, support-major.
inline void write_histogram_csv(std::ostream& out, const SupportProbabilityHistogram& h) {
  out << "support_lo,support_hi,p_lo,p_hi,count,log10_count\n";
  for (std::size_t i = 0; i < h.support_bins; ++i) {
    for (std::size_t j = 0; j < h.probability_bins; ++j) {
      out << csv_number(h.support_edges[i]) << ',' << csv_number(h.support_edges[i + 1]) << ','
          << csv_number(h.probability_edges[j]) << ',' << csv_number(h.probability_edges[j + 1])
          << ',' << h.count(i, j) << ',' << csv_number(h.log10_count(i, j)) << '\n';
    }
  }
}

/// Writes @p h to @p path atomically. @throws afford::io_error
inline void write_histogram_csv(const std::filesystem::path& path,
                                const SupportProbabilityHistogram& h) {
  write_file_atomically(path, [&](std::ostream& out) { write_histogram_csv(out, h); });
}

}  // namespace afford
