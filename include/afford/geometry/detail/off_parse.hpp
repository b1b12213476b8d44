// SPDX-License-Identifier: MIT
/// @file
/// Internal: the OFF parser behind read_mesh_off() (geometry/off_reader.hpp).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "afford/core/error.hpp"
#include "afford/core/input_file.hpp"
#include "afford/geometry/detail/ply_format.hpp"
#include "afford/geometry/triangle_mesh.hpp"

namespace afford::detail::off {

/// The largest OFF file read (the whole file is held in memory once).
inline constexpr std::uintmax_t max_file_bytes = 8ULL << 30;

/// Cursor over the text one significant line at a time: a '#' starts a
/// comment to the end of the line, and lines blank after that are skipped
/// but counted, so reported numbers match an editor's.
class OffLines {
 public:
  explicit OffLines(std::string_view all) : all_(all) {}
  /// The next significant line split into @p tok, or false at the end.
  bool next(std::vector<std::string_view>& tok) {
    while (pos_ < all_.size()) {
      const std::size_t e = std::min(all_.find('\n', pos_), all_.size());
      std::string_view line = all_.substr(pos_, e - pos_);
      pos_ = e + 1;
      ++line_;
      line = line.substr(0, std::min(line.find('#'), line.size()));
      ply::tokens(line, tok);
      if (!tok.empty()) return true;
    }
    return false;
  }
  [[nodiscard]] std::size_t line() const { return line_; }
  /// Bytes not yet read.
  [[nodiscard]] std::size_t left() const { return all_.size() - std::min(pos_, all_.size()); }

 private:
  std::string_view all_;
  std::size_t pos_ = 0;
  std::size_t line_ = 0;
};

/// Checks the header keyword, [ST][C][N][4][n]OFF (or "off"): `4` (4-D
/// vertices) and `n` (n-D) are refused by name, and so is binary OFF.
/// @return the index of the first count token.
inline std::size_t check_keyword(const std::vector<std::string_view>& tok, const std::string& file,
                                 std::size_t line) {
  std::string_view k = tok[0];
  const bool off = k == "off" || k.ends_with("OFF");
  if (off) k.remove_suffix(3);
  for (const std::string_view p : {"ST", "C", "N"}) {
    if (k.starts_with(p)) k.remove_prefix(p.size());
  }
  if (!off || (k != "" && k != "4" && k != "n" && k != "4n")) {
    throw io_error(where(file, line) +
                   ": not an OFF file (expected the keyword OFF, COFF, NOFF, STOFF, ..., found '" +
                   std::string(tok[0]) + "')");
  }
  if (!k.empty()) {
    throw io_error(where(file, line) + ": '" + std::string(tok[0]) +
                   "' (4-D or n-D vertices) is not supported, only 3-D OFF");
  }
  if (tok.size() > 1 && (tok[1] == "BINARY" || tok[1] == "binary")) {
    throw io_error(where(file, line) + ": binary OFF is not supported");
  }
  return 1;
}

/// Reads "nv nf [ne]" from @p tok starting at @p first.
inline void parse_counts(const std::vector<std::string_view>& tok, std::size_t first,
                         const std::string& file, std::size_t line, std::uint64_t& nv,
                         std::uint64_t& nf) {
  const std::size_t n = tok.size() - first;
  std::uint64_t ne = 0;
  if ((n != 2 && n != 3) || !ply::parse_u64(tok[first], nv) ||
      !ply::parse_u64(tok[first + 1], nf) || (n == 3 && !ply::parse_u64(tok[first + 2], ne))) {
    throw io_error(where(file, line, "counts") +
                   ": expected '<vertices> <faces> [<edges>]' (non-negative integers)");
  }
}

/// Reads one vertex line: x y z, then anything (normal, colour, texture) ignored.
inline Eigen::Vector3d parse_vertex(const std::vector<std::string_view>& tok,
                                    const std::string& file, std::size_t line, std::uint64_t v) {
  static constexpr std::array<std::string_view, 3> names{"x", "y", "z"};
  Eigen::Vector3d p;
  for (std::size_t k = 0; k < 3; ++k) {
    const std::string at = where(file, line) + ": vertex " + std::to_string(v) + ": field '" +
                           std::string(names[k]) + "'";
    if (k >= tok.size()) throw io_error(at + ": missing (a vertex needs x y z)");
    if (!ply::parse_double(tok[k], p[static_cast<Eigen::Index>(k)])) {
      throw io_error(at + ": '" + std::string(tok[k]) + "' is not a number");
    }
    if (!std::isfinite(p[static_cast<Eigen::Index>(k)])) throw io_error(at + ": is not finite");
  }
  return p;
}

/// Reads one face line "n i0 … i(n−1) [colour]" and appends its fan to @p mesh.
inline void parse_face(const std::vector<std::string_view>& tok, const std::string& file,
                       std::size_t line, std::uint64_t f, std::uint64_t nv,
                       std::vector<std::uint32_t>& polygon, TriangleMesh& mesh) {
  const std::string at = where(file, line) + ": face " + std::to_string(f);
  std::uint64_t n = 0;
  if (!ply::parse_u64(tok[0], n)) {
    throw io_error(at + ": '" + std::string(tok[0]) + "' is not a vertex count");
  }
  if (n > tok.size() - 1) {
    throw io_error(at + ": declares " + std::to_string(n) + " vertices, the line has " +
                   std::to_string(tok.size() - 1) + " values");
  }
  polygon.clear();
  for (std::size_t k = 1; k <= n; ++k) {
    std::uint64_t i = 0;
    if (!ply::parse_u64(tok[k], i) || i >= nv) {
      throw io_error(at + ": vertex index '" + std::string(tok[k]) + "' is not in 0.." +
                     std::to_string(nv == 0 ? 0 : nv - 1));
    }
    polygon.push_back(static_cast<std::uint32_t>(i));
  }
  // Fewer than three indices: a point or a line, not a surface; skipped.
  for (std::size_t k = 1; k + 1 < polygon.size(); ++k) {
    mesh.faces.push_back({polygon[0], polygon[k], polygon[k + 1]});
  }
}

/// The parser of an OFF file's whole content @p all (named @p file in
/// messages); see afford::read_mesh_off() for the contract.
inline TriangleMesh parse_mesh(std::string_view all, const std::string& file) {
  OffLines lines(all);
  std::vector<std::string_view> tok;
  if (!lines.next(tok)) throw io_error(file + ": empty file, expected 'OFF'");
  std::size_t first = check_keyword(tok, file, lines.line());
  if (first == tok.size()) {  // the counts on their own line
    if (!lines.next(tok)) throw io_error(where(file, lines.line()) + ": no counts after 'OFF'");
    first = 0;
  }
  std::uint64_t nv = 0, nf = 0;
  parse_counts(tok, first, file, lines.line(), nv, nf);
  // The shortest vertex line is "0 0 0\n" (6 bytes), the shortest face "0\n"
  // (2): a header that claims more than the file holds is refused before
  // anything is reserved (docs/architecture.md §12).
  const long double needed =
      6.0L * static_cast<long double>(nv) + 2.0L * static_cast<long double>(nf);
  if (needed > static_cast<long double>(lines.left()) + 1.0L) {
    throw io_error(where(file, lines.line(), "counts") + ": header declares " + std::to_string(nv) +
                   " vertices and " + std::to_string(nf) + " faces, more than the " +
                   std::to_string(lines.left()) + " bytes after it can hold (wrong count?)");
  }
  if (nv > std::numeric_limits<std::uint32_t>::max()) {
    throw io_error(where(file, lines.line(), "counts") + ": more than 2^32 - 1 vertices");
  }
  TriangleMesh mesh;
  mesh.vertices.reserve(static_cast<std::size_t>(nv));
  // A face that adds a triangle takes at least "3 0 1 2\n" (8 bytes).
  mesh.faces.reserve(static_cast<std::size_t>(std::min<std::uint64_t>(nf, lines.left() / 8)));
  auto truncated = [&](const char* what, std::uint64_t done, std::uint64_t of) {
    throw io_error(where(file, lines.line() + 1) + ": file ends after " + std::to_string(done) +
                   " of " + std::to_string(of) + " " + what + " (truncated or wrong count)");
  };
  for (std::uint64_t v = 0; v < nv; ++v) {
    if (!lines.next(tok)) truncated("vertices", v, nv);
    mesh.vertices.push_back(parse_vertex(tok, file, lines.line(), v));
  }
  std::vector<std::uint32_t> polygon;
  for (std::uint64_t f = 0; f < nf; ++f) {
    if (!lines.next(tok)) truncated("faces", f, nf);
    parse_face(tok, file, lines.line(), f, nv, polygon, mesh);
  }
  if (lines.next(tok)) {
    throw io_error(where(file, lines.line()) +
                   ": more data than the header declares (wrong count?)");
  }
  return mesh;
}

/// The reader; see afford::read_mesh_off() for the contract.
inline TriangleMesh read_mesh(const std::filesystem::path& path) {
  const std::string data = read_input_file(path, InputLimits{max_file_bytes, 0});
  return parse_mesh(data, path.string());
}

}  // namespace afford::detail::off
