// SPDX-License-Identifier: MIT
/// @file
/// Particle CSV files, the exchange format with other neighbourhood
/// implementations and tools: `object,gripper,x,y,z,qw,qx,qy,qz,[a1,a2,a3,[a4,]d1,]E`.
///
/// The header decides the relation family: no parameter columns → the U1
/// family (U1, U1_bhat, U1_beta); `a1,a2,a3,d1` → U2 or U2_bhat;
/// `a1,a2,a3,a4,d1` → U2_beta. Generally the parameter columns must be the
/// relation's parameter_names in order. `gripper` is the action kind,
/// (x, y, z, q) the action pose in the relation frame, E the evaluation.
/// Values are checked for meaning, not just form (particle_defect(): finite
/// coordinates within ±max_particle_coordinate, parameters within their
/// kind's range, a known gripper kind, E within the action type's range) and
/// kept as written, so that a file means the same to every tool; only a
/// quaternion whose norm is off 1 by more than quaternion_unit_tolerance is
/// normalised (a zero one is refused). Errors name file, line and column.
/// Only regular files are read, with bounded line length and size
/// (core/input_file.hpp). Also the `support,probability` output of the
/// neighbourhood analysis.
#pragma once

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <istream>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "afford/core/atomic_file.hpp"
#include "afford/core/concepts.hpp"
#include "afford/core/error.hpp"
#include "afford/core/input_file.hpp"
#include "afford/learning/particle.hpp"
#include "afford/learning/particle_checks.hpp"

namespace afford {

namespace detail {

inline constexpr std::array<std::string_view, 9> particle_csv_fixed_columns{
    "object", "gripper", "x", "y", "z", "qw", "qx", "qy", "qz"};

/// Splits one CSV line at commas, trimming spaces and a trailing '\r'.
inline void split_csv_line(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  std::size_t a = 0;
  for (;;) {
    const std::size_t b = line.find(',', a);
    std::string_view f =
        line.substr(a, b == std::string_view::npos ? std::string_view::npos : b - a);
    while (!f.empty() && f.front() == ' ') f.remove_prefix(1);
    while (!f.empty() && f.back() == ' ') f.remove_suffix(1);
    out.push_back(f);
    if (b == std::string_view::npos) break;
    a = b + 1;
  }
}

/// Parses a finite double; throws io_error naming file, line and column.
inline double parse_csv_double(std::string_view f, const std::string& file, std::size_t line,
                               std::size_t column, std::string_view name) {
  double v = 0.0;
  const char* b = f.data();
  const char* e = f.data() + f.size();
  if (!f.empty() && *b == '+') ++b;
  const auto r = std::from_chars(b, e, v);
  if (f.empty() || r.ec != std::errc() || r.ptr != e || !std::isfinite(v)) {
    throw io_error(where(file, line, std::string(name)) + " (column " + std::to_string(column) +
                   "): not a finite number: '" + std::string(f) + "'");
  }
  return v;
}

/// Parses an integer-valued number that fits an int32.
inline std::int32_t parse_csv_int(std::string_view f, const std::string& file, std::size_t line,
                                  std::size_t column, std::string_view name) {
  const double v = parse_csv_double(f, file, line, column, name);
  if (v != std::floor(v) || v < -2147483648.0 || v > 2147483647.0) {
    throw io_error(where(file, line, std::string(name)) + " (column " + std::to_string(column) +
                   "): not an integer in int32 range: '" + std::string(f) + "'");
  }
  return static_cast<std::int32_t>(v);
}

/// Checks a parsed particle for meaning (particle_defect()), first
/// normalising a quaternion that is clearly not unit (and refusing a zero one).
/// @throws afford::io_error naming file, line, field and column.
template <FeatureRelation R, Action A>
void check_csv_particle(Particle<R, A>& p, const std::string& file, std::size_t line) {
  constexpr std::size_t K = relation_traits<R>::parameter_count;
  auto column_of = [&](std::string_view field) {
    for (std::size_t c = 0; c < particle_csv_fixed_columns.size(); ++c) {
      if (particle_csv_fixed_columns[c] == field) return c + 1;
    }
    for (std::size_t j = 0; j < K; ++j) {
      if (relation_traits<R>::parameter_names[j] == field) return 10 + j;
    }
    return 10 + K;  // E
  };
  const double n = p.rotation.coeffs().norm();
  if (!(n >= 1e-6)) {
    throw io_error(where(file, line, "qw") + " (column 6): quaternion (qw, qx, qy, qz) is zero " +
                   "(norm " + detail::format_g(n) + "), not a rotation");
  }
  if (std::fabs(n - 1.0) > quaternion_unit_tolerance) p.rotation.coeffs() /= n;
  const ParticleDefect d = particle_defect(p);
  if (!d.field.empty()) {
    throw io_error(where(file, line, d.field) + " (column " + std::to_string(column_of(d.field)) +
                   "): " + d.reason);
  }
}

/// Reads the header line of a particle CSV from @p in and returns its
/// parameter column names (see particle_csv_parameter_names()).
inline std::vector<std::string> read_particle_header(std::istream& in, const std::string& file,
                                                     const InputLimits& limits) {
  std::string line;
  if (!read_bounded_line(in, line, limits.max_line, file, 1)) {
    throw io_error(where(file, 1) + ": empty file, no header");
  }
  std::vector<std::string_view> f;
  detail::split_csv_line(line, f);
  const auto& fixed = detail::particle_csv_fixed_columns;
  if (f.size() < fixed.size() + 1) {
    throw io_error(where(file, 1) + ": header has " + std::to_string(f.size()) +
                   " columns, want at least 10 (object,gripper,x,y,z,qw,qx,qy,qz,...,E)");
  }
  for (std::size_t c = 0; c < fixed.size(); ++c) {
    if (f[c] != fixed[c]) {
      throw io_error(where(file, 1) + ": header column " + std::to_string(c + 1) + " is '" +
                     std::string(f[c]) + "', want '" + std::string(fixed[c]) + "'");
    }
  }
  if (f.back() != "E") {
    throw io_error(where(file, 1) + ": last header column is '" + std::string(f.back()) +
                   "', want 'E'");
  }
  std::vector<std::string> names;
  for (std::size_t c = fixed.size(); c + 1 < f.size(); ++c) names.emplace_back(f[c]);
  return names;
}

}  // namespace detail

/// The parameter column names of a particle CSV (between `qz` and `E`),
/// read from its header: empty for the U1 family, {a1,a2,a3,d1} for U2 and
/// U2_bhat, {a1,a2,a3,a4,d1} for U2_beta. Lets a caller pick R at run time.
/// @throws afford::io_error if the file cannot be read or its header is not a
/// particle header.
inline std::vector<std::string> particle_csv_parameter_names(const std::filesystem::path& path,
                                                             const InputLimits& limits = {}) {
  std::ifstream in = open_input_file(path, limits);
  return detail::read_particle_header(in, path.string(), limits);
}

/// Reads a particle CSV (from @p in, named @p file in messages) whose
/// parameter columns are R's parameter_names.
/// Blank lines are skipped; every other line must have exactly the header's
/// columns, finite numbers, integer object and gripper, and values that pass
/// particle_defect() (see the file comment). relation_index and
/// action_index are set to the data row number (0-based).
/// @throws afford::io_error naming file, line and column on any defect, and
/// for a non-regular file, a file over @p limits.max_bytes or a line over
/// @p limits.max_line.
template <FeatureRelation R, Action A = PoseAction>
std::vector<Particle<R, A>> read_particles_csv(std::istream& in, const std::string& file,
                                               const InputLimits& limits = {}) {
  constexpr std::size_t K = relation_traits<R>::parameter_count;
  // The header must name exactly R's parameters, in R's order: a U2 file read
  // as U2_beta (or the other way round) is refused rather than misread.
  const std::vector<std::string> names = detail::read_particle_header(in, file, limits);
  bool match = names.size() == K;
  for (std::size_t j = 0; match && j < K; ++j)
    match = names[j] == relation_traits<R>::parameter_names[j];
  if (!match) {
    std::string want;
    std::string got;
    for (std::size_t j = 0; j < K; ++j)
      want += std::string(j ? "," : "") + std::string(relation_traits<R>::parameter_names[j]);
    for (std::size_t j = 0; j < names.size(); ++j) got += (j ? "," : "") + names[j];
    throw io_error(where(file, 1) + ": parameter columns are '" + got + "', relation " +
                   std::string(relation_traits<R>::name) + " wants '" + want + "'");
  }
  // object, gripper, x, y, z, qw, qx, qy, qz, K parameters, E.
  constexpr std::size_t ncol = 10 + K;
  std::string line;
  std::vector<Particle<R, A>> out;
  std::vector<std::string_view> f;
  std::size_t lineno = 1;
  const auto& fixed = detail::particle_csv_fixed_columns;
  auto col_name = [&](std::size_t c) -> std::string_view {
    if (c < 9) return fixed[c];
    if (c + 1 == ncol) return "E";
    return relation_traits<R>::parameter_names[c - 9];
  };
  // Streamed line by line: memory is the particles only, not the file text
  // (a 2M-particle file is ~340 MB of text).
  std::uintmax_t bytes = 0;
  while (read_bounded_line(in, line, limits.max_line, file, lineno + 1)) {
    ++lineno;
    bytes += line.size() + 1;
    if (bytes > limits.max_bytes + 1) {
      throw io_error(where(file, lineno) + ": input is more than the limit of " +
                     std::to_string(limits.max_bytes) + " bytes");
    }
    std::string_view sv(line);
    while (!sv.empty() && (sv.back() == '\r' || sv.back() == ' ')) sv.remove_suffix(1);
    if (sv.empty()) continue;
    detail::split_csv_line(sv, f);
    if (f.size() != ncol) {
      throw io_error(where(file, lineno) + ": " + std::to_string(f.size()) +
                     " columns, header has " + std::to_string(ncol));
    }
    // Columns are numbered from 1 in messages, as a spreadsheet shows them.
    Particle<R, A> p;
    p.object = detail::parse_csv_int(f[0], file, lineno, 1, col_name(0));
    p.kind = detail::parse_csv_int(f[1], file, lineno, 2, col_name(1));
    double v[7];
    for (std::size_t c = 0; c < 7; ++c)
      v[c] = detail::parse_csv_double(f[2 + c], file, lineno, 3 + c, col_name(2 + c));
    p.position = Eigen::Vector3d(v[0], v[1], v[2]);
    // Kept as written, not normalised: the predicate uses the raw values, as
    // every tool reading this format should, so all decide ties alike.
    p.rotation = Eigen::Quaterniond(v[3], v[4], v[5], v[6]);
    for (std::size_t j = 0; j < K; ++j) {
      p.parameters[static_cast<Eigen::Index>(j)] =
          detail::parse_csv_double(f[9 + j], file, lineno, 10 + j, col_name(9 + j));
    }
    p.evaluation = detail::parse_csv_double(f[ncol - 1], file, lineno, ncol, "E");
    detail::check_csv_particle(p, file, lineno);
    if (out.size() >= std::numeric_limits<std::uint32_t>::max()) {
      throw io_error(where(file, lineno) + ": too many particles");
    }
    p.relation_index = p.action_index = static_cast<std::uint32_t>(out.size());
    out.push_back(p);
  }
  if (in.bad()) throw io_error(file + ": read error");
  return out;
}

/// read_particles_csv() of the file at @p path (a regular file only).
/// @throws afford::io_error as the stream version, and for a non-regular
/// file or one over @p limits.max_bytes.
template <FeatureRelation R, Action A = PoseAction>
std::vector<Particle<R, A>> read_particles_csv(const std::filesystem::path& path,
                                               const InputLimits& limits = {}) {
  std::ifstream in = open_input_file(path, limits);
  return read_particles_csv<R, A>(in, path.string(), limits);
}

/// Writes particles as CSV (atomically; numbers with 17 significant digits,
/// so reading them back gives the same doubles).
/// @throws afford::io_error when the file cannot be written.
template <FeatureRelation R, Action A>
void write_particles_csv(const std::filesystem::path& path,
                         std::span<const Particle<R, A>> particles) {
  constexpr std::size_t K = relation_traits<R>::parameter_count;
  write_file_atomically(path, [&](std::ostream& os) {
    std::string head = "object,gripper,x,y,z,qw,qx,qy,qz";
    for (std::size_t j = 0; j < K; ++j)
      head += "," + std::string(relation_traits<R>::parameter_names[j]);
    os << head << ",E\n";
    // %.17g round-trips every double exactly.
    char buf[64];
    auto num = [&](double x) {
      const int n = std::snprintf(buf, sizeof buf, ",%.17g", x);
      os.write(buf, n);
    };
    for (const auto& p : particles) {
      os << p.object << ',' << p.kind;
      num(p.position.x());
      num(p.position.y());
      num(p.position.z());
      num(p.rotation.w());
      num(p.rotation.x());
      num(p.rotation.y());
      num(p.rotation.z());
      for (std::size_t j = 0; j < K; ++j) num(p.parameters[static_cast<Eigen::Index>(j)]);
      num(p.evaluation);
      os << '\n';
    }
  });
}

/// Writes the analysis output `support,probability`, one row per particle in
/// order, probability with 17 significant digits (`nan` for support 0, the
/// common convention of the format). Atomic.
inline void write_neighbourhoods_csv(const std::filesystem::path& path,
                                     std::span<const Neighbourhood> rows) {
  write_file_atomically(path, [&](std::ostream& os) {
    os << "support,probability\n";
    char buf[64];
    for (const Neighbourhood& r : rows) {
      const int n = std::isnan(r.probability)
                        ? std::snprintf(buf, sizeof buf, "%u,nan\n", r.support)
                        : std::snprintf(buf, sizeof buf, "%u,%.17g\n", r.support, r.probability);
      os.write(buf, n);
    }
  });
}

/// Reads a `support,probability` file (for tests and comparisons).
/// @throws afford::io_error naming file and line on any defect.
/// @param path a file written by write_neighbourhoods_csv() or another tool
/// @return one row per data line, in order (`nan` → NaN probability)
inline std::vector<Neighbourhood> read_neighbourhoods_csv(const std::filesystem::path& path) {
  const std::string file = path.string();
  const InputLimits limits;
  std::ifstream in = open_input_file(path, limits);
  std::string line;
  if (!read_bounded_line(in, line, limits.max_line, file, 1) ||
      (line != "support,probability" && line != "support,probability\r")) {
    throw io_error(where(file, 1) + ": header must be 'support,probability'");
  }
  std::vector<Neighbourhood> out;
  std::vector<std::string_view> f;
  std::size_t lineno = 1;
  while (read_bounded_line(in, line, limits.max_line, file, lineno + 1)) {
    ++lineno;
    if (line.empty() || line == "\r") continue;
    detail::split_csv_line(line, f);
    if (f.size() != 2) throw io_error(where(file, lineno) + ": want 2 columns");
    Neighbourhood r;
    const std::int32_t s = detail::parse_csv_int(f[0], file, lineno, 1, "support");
    if (s < 0) throw io_error(where(file, lineno, "support") + ": negative");
    r.support = static_cast<std::uint32_t>(s);
    r.probability = f[1] == "nan" ? std::numeric_limits<double>::quiet_NaN()
                                  : detail::parse_csv_double(f[1], file, lineno, 2, "probability");
    out.push_back(r);
  }
  return out;
}

}  // namespace afford
