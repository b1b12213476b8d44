// SPDX-License-Identifier: MIT
/// @file
/// Internal: the PLY parser behind read_point_cloud_ply() (geometry/ply_reader.hpp).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "afford/core/error.hpp"
#include "afford/core/input_file.hpp"
#include "afford/geometry/point_cloud.hpp"

namespace afford::detail::ply {

enum class Type : std::uint8_t { i8, u8, i16, u16, i32, u32, f32, f64 };

inline std::optional<Type> parse_type(std::string_view s) {
  if (s == "char" || s == "int8") return Type::i8;
  if (s == "uchar" || s == "uint8") return Type::u8;
  if (s == "short" || s == "int16") return Type::i16;
  if (s == "ushort" || s == "uint16") return Type::u16;
  if (s == "int" || s == "int32") return Type::i32;
  if (s == "uint" || s == "uint32") return Type::u32;
  if (s == "float" || s == "float32") return Type::f32;
  if (s == "double" || s == "float64") return Type::f64;
  return std::nullopt;
}

inline std::size_t type_size(Type t) {
  switch (t) {
    case Type::i8:
    case Type::u8:
      return 1;
    case Type::i16:
    case Type::u16:
      return 2;
    case Type::i32:
    case Type::u32:
    case Type::f32:
      return 4;
    case Type::f64:
      return 8;
  }
  return 1;
}

/// One declared property: a scalar of `type`, or a list of `type` whose
/// length is stored as `count_type`.
struct Property {
  std::string name;
  Type type = Type::f32;
  bool is_list = false;
  Type count_type = Type::u8;
};

/// One declared element (vertex, face, edge, ...) and its properties.
struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
  std::size_t header_line = 0;
};

/// Reads a little-endian scalar of type t at p (caller checked the bounds).
/// memcpy, not a cast: the data is unaligned and type punning is UB.
inline double read_binary(const char* p, Type t) {
  switch (t) {
    case Type::i8: {
      std::int8_t v;
      std::memcpy(&v, p, 1);
      return v;
    }
    case Type::u8: {
      std::uint8_t v;
      std::memcpy(&v, p, 1);
      return v;
    }
    case Type::i16: {
      std::int16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case Type::u16: {
      std::uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case Type::i32: {
      std::int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case Type::u32: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case Type::f32: {
      float v;
      std::memcpy(&v, p, 4);
      return static_cast<double>(v);
    }
    case Type::f64: {
      double v;
      std::memcpy(&v, p, 8);
      return v;
    }
  }
  return 0.0;
}

/// Splits a line into whitespace-separated tokens.
inline void tokens(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    const std::size_t b = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
    if (i > b) out.push_back(line.substr(b, i - b));
  }
}

/// Parses a whole token as a double (from_chars: locale-independent, no
/// allocation; "nan"/"inf" parse and are then rejected as not finite).
inline bool parse_double(std::string_view s, double& v) {
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (b != e && *b == '+') ++b;
  const auto r = std::from_chars(b, e, v);
  return r.ec == std::errc() && r.ptr == e;
}

/// Parses a whole token as an unsigned 64-bit count (fails on overflow).
inline bool parse_u64(std::string_view s, std::uint64_t& v) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

/// Cursor over the ASCII body, one line at a time, with line numbers.
/// Blank lines are skipped but counted, so reported numbers match an editor's.
class LineCursor {
 public:
  LineCursor(std::string_view body, std::size_t first_line) : body_(body), line_(first_line - 1) {}
  /// Next non-empty line, or false at the end.
  bool next(std::string_view& line) {
    while (pos_ < body_.size()) {
      const std::size_t e = std::min(body_.find('\n', pos_), body_.size());
      line = body_.substr(pos_, e - pos_);
      pos_ = e + 1;
      ++line_;
      if (line.find_first_not_of(" \t\r") != std::string_view::npos) return true;
    }
    return false;
  }
  [[nodiscard]] std::size_t line() const { return line_; }

 private:
  std::string_view body_;
  std::size_t pos_ = 0;
  std::size_t line_;
};

/// The largest PLY file read (the whole file is held in memory once).
inline constexpr std::uintmax_t max_file_bytes = 8ULL << 30;

/// The parser of a PLY file's whole content @p all (named @p file in messages).
inline PointCloud parse_cloud(std::string_view all, const std::string& file) {
  namespace ply = afford::detail::ply;

  // ---- header ----------------------------------------------------------
  // The header is parsed line by line from the same buffer as the body, so
  // the body starts exactly after the '\n' of end_header (binary data may
  // follow immediately). Every error names the header line it was found on.
  std::size_t pos = 0;
  std::size_t line_no = 0;
  auto next_header_line = [&](std::string_view& line) -> bool {
    if (pos >= all.size()) return false;
    const std::size_t e = all.find('\n', pos);
    if (e == std::string_view::npos) {
      line = all.substr(pos);
      pos = all.size();
    } else {
      line = all.substr(pos, e - pos);
      pos = e + 1;
    }
    ++line_no;
    if (line.size() > 65536) {
      throw io_error(where(file, line_no) + ": header line longer than 65536 bytes (not a PLY?)");
    }
    return true;
  };
  std::string_view line;
  std::vector<std::string_view> tok;
  if (!next_header_line(line)) throw io_error(where(file, 1) + ": empty file, expected 'ply'");
  ply::tokens(line, tok);
  if (tok.size() != 1 || tok[0] != "ply") {
    throw io_error(where(file, 1) + ": not a PLY file (first line is not 'ply')");
  }
  bool binary = false;
  bool have_format = false;
  std::vector<Eigen::Vector3d> sensor_origins;
  std::vector<ply::Element> elements;
  bool ended = false;
  while (next_header_line(line)) {
    ply::tokens(line, tok);
    if (tok.empty()) continue;
    if (tok[0] == "comment" && tok.size() >= 2 && tok[1] == "sensor_origin") {
      // "comment sensor_origin <id> <x> <y> <z>" (examples/scene write_sensed_ply)
      std::uint64_t id = 0;
      Eigen::Vector3d o;
      if (tok.size() != 6 || !ply::parse_u64(tok[2], id) || id > 65535 ||
          !ply::parse_double(tok[3], o.x()) || !ply::parse_double(tok[4], o.y()) ||
          !ply::parse_double(tok[5], o.z()) || !o.allFinite()) {
        throw io_error(where(file, line_no, "sensor_origin") +
                       ": expected 'comment sensor_origin <id 0..65535> <x> <y> <z>' (finite)");
      }
      if (sensor_origins.size() <= id)
        sensor_origins.resize(static_cast<std::size_t>(id) + 1,
                              Eigen::Vector3d::Constant(std::nan("")));
      sensor_origins[static_cast<std::size_t>(id)] = o;
      continue;
    }
    if (tok[0] == "comment" || tok[0] == "obj_info") continue;
    if (tok[0] == "end_header") {
      ended = true;
      break;
    }
    if (tok[0] == "format") {
      if (tok.size() != 3 || tok[2] != "1.0") {
        throw io_error(where(file, line_no, "format") + ": expected 'format <type> 1.0'");
      }
      if (tok[1] == "ascii") {
        binary = false;
      } else if (tok[1] == "binary_little_endian") {
        binary = true;
      } else {
        throw io_error(where(file, line_no, "format") + ": unsupported format '" +
                       std::string(tok[1]) + "' (ascii or binary_little_endian only)");
      }
      have_format = true;
    } else if (tok[0] == "element") {
      std::uint64_t count = 0;
      if (tok.size() != 3 || !ply::parse_u64(tok[2], count)) {
        throw io_error(where(file, line_no, "element") +
                       ": expected 'element <name> <non-negative count>'");
      }
      elements.push_back({std::string(tok[1]), count, {}, line_no});
    } else if (tok[0] == "property") {
      if (elements.empty()) {
        throw io_error(where(file, line_no, "property") + ": property before any element");
      }
      ply::Property p;
      if (tok.size() == 5 && tok[1] == "list") {
        const auto ct = ply::parse_type(tok[2]);
        const auto vt = ply::parse_type(tok[3]);
        if (!ct || !vt || *ct == ply::Type::f32 || *ct == ply::Type::f64) {
          throw io_error(where(file, line_no, std::string(tok[4])) + ": bad list types");
        }
        p = {std::string(tok[4]), *vt, true, *ct};
      } else if (tok.size() == 3) {
        const auto t = ply::parse_type(tok[1]);
        if (!t) {
          throw io_error(where(file, line_no, std::string(tok[2])) + ": unknown type '" +
                         std::string(tok[1]) + "'");
        }
        p = {std::string(tok[2]), *t, false, ply::Type::u8};
      } else {
        throw io_error(where(file, line_no, "property") + ": malformed property line");
      }
      elements.back().properties.push_back(p);
    } else {
      throw io_error(where(file, line_no) + ": unknown header keyword '" + std::string(tok[0]) +
                     "'");
    }
  }
  if (!ended) throw io_error(where(file, line_no) + ": header has no end_header (truncated?)");
  if (!have_format) throw io_error(file + ": header has no format line");

  // Locate the vertex element and its x,y,z / nx,ny,nz / sensor properties.
  // slot[w] = index of the property that holds wanted[w] (max() if absent);
  // the body loops below copy those values and skip every other property.
  std::size_t vertex_element = elements.size();
  for (std::size_t e = 0; e < elements.size(); ++e) {
    if (elements[e].name == "vertex") {
      vertex_element = e;
      break;
    }
  }
  if (vertex_element == elements.size()) throw io_error(file + ": no 'vertex' element");
  const ply::Element& ve = elements[vertex_element];
  constexpr std::array<std::string_view, 7> wanted{"x", "y", "z", "nx", "ny", "nz", "sensor"};
  std::array<std::size_t, 7> slot{};
  slot.fill(std::numeric_limits<std::size_t>::max());
  for (std::size_t p = 0; p < ve.properties.size(); ++p) {
    for (std::size_t w = 0; w < wanted.size(); ++w) {
      if (ve.properties[p].name == wanted[w] || (w == 6 && ve.properties[p].name == "sensor_id")) {
        if (ve.properties[p].is_list) {
          throw io_error(where(file, ve.header_line, std::string(wanted[w])) +
                         ": is a list, expected a scalar");
        }
        if (slot[w] != std::numeric_limits<std::size_t>::max()) {
          throw io_error(where(file, ve.header_line, std::string(wanted[w])) +
                         ": vertex property declared twice");
        }
        slot[w] = p;
      }
    }
  }
  for (std::size_t w = 0; w < 3; ++w) {
    if (slot[w] == std::numeric_limits<std::size_t>::max()) {
      throw io_error(where(file, ve.header_line, std::string(wanted[w])) +
                     ": vertex element has no property '" + std::string(wanted[w]) + "'");
    }
  }
  const std::size_t normal_slots =
      static_cast<std::size_t>(std::count_if(slot.begin() + 3, slot.begin() + 6, [](std::size_t s) {
        return s != std::numeric_limits<std::size_t>::max();
      }));
  if (normal_slots != 0 && normal_slots != 3) {
    throw io_error(where(file, ve.header_line, "nx") +
                   ": vertex has some but not all of nx, ny, nz");
  }
  const bool with_normals = normal_slots == 3;
  const bool with_sensor = slot[6] != std::numeric_limits<std::size_t>::max();
  for (std::size_t k = 0; k < sensor_origins.size(); ++k) {
    if (!sensor_origins[k].allFinite()) {
      throw io_error(file + ": header has sensor_origin comments for some ids but not for id " +
                     std::to_string(k));
    }
  }

  // Sanity: every element needs at least a minimum number of bytes per record
  // (binary: the scalar sizes, a list at least its count; ASCII: one digit and
  // one separator per value). A header that claims more than the file can
  // hold is rejected here, before anything is reserved, so a forged count
  // cannot make the reader allocate (DESIGN: never allocate unboundedly).
  // long double: counts up to 2^64 times record sizes must not overflow.
  const std::size_t body_bytes = all.size() - pos;
  {
    long double needed = 0.0L;
    for (const auto& e : elements) {
      std::size_t per = 0;
      for (const auto& p : e.properties) {
        per += binary ? (p.is_list ? ply::type_size(p.count_type) : ply::type_size(p.type)) : 2;
      }
      needed += static_cast<long double>(e.count) *
                static_cast<long double>(std::max<std::size_t>(per, 1));
    }
    if (needed > static_cast<long double>(body_bytes)) {
      throw io_error(where(file, ve.header_line, "vertex") + ": header declares " +
                     std::to_string(ve.count) + " vertices (and other elements) needing at least " +
                     std::to_string(static_cast<unsigned long long>(needed)) +
                     " bytes, but the file has only " + std::to_string(body_bytes) +
                     " bytes after the header (truncated or wrong count)");
    }
  }

  PointCloud cloud;
  cloud.points.reserve(static_cast<std::size_t>(ve.count));
  if (with_normals) cloud.normals.reserve(static_cast<std::size_t>(ve.count));
  std::array<double, 7> values{};
  if (with_sensor) cloud.sensor_ids.reserve(static_cast<std::size_t>(ve.count));
  cloud.sensor_origins = sensor_origins;

  // Stores one vertex from values[] after checking it: coordinates and
  // normals must be finite, a sensor id integral and with an origin.
  auto check_finite = [&](std::uint64_t v, std::size_t at_line) {
    for (std::size_t w = 0; w < (with_normals ? 6U : 3U); ++w) {
      if (!std::isfinite(values[w])) {
        const std::string loc = binary ? file + ": vertex " + std::to_string(v)
                                       : where(file, at_line) + ": vertex " + std::to_string(v);
        throw io_error(loc + ": field '" + std::string(wanted[w]) + "' is not finite");
      }
    }
    cloud.points.emplace_back(values[0], values[1], values[2]);
    if (with_normals) cloud.normals.emplace_back(values[3], values[4], values[5]);
    if (with_sensor) {
      const double id = values[6];
      if (!(id >= 0.0 && id <= 65535.0 && id == std::floor(id)) ||
          (!sensor_origins.empty() && id >= static_cast<double>(sensor_origins.size()))) {
        const std::string loc = binary ? file + ": vertex " + std::to_string(v)
                                       : where(file, at_line) + ": vertex " + std::to_string(v);
        throw io_error(loc + ": field 'sensor': " + std::to_string(id) +
                       " is not a sensor id with an origin (0.." +
                       std::to_string(sensor_origins.empty() ? 65535 : sensor_origins.size() - 1) +
                       ")");
      }
      cloud.sensor_ids.push_back(static_cast<std::uint16_t>(id));
    }
  };

  if (binary) {
    // Binary little-endian: walk every element record by record with a
    // bounds check before each read; list lengths are checked against the
    // remaining bytes before skipping. `at` never passes all.size().
    std::size_t at = pos;
    for (std::size_t e = 0; e < elements.size(); ++e) {
      const auto& el = elements[e];
      for (std::uint64_t r = 0; r < el.count; ++r) {
        for (std::size_t p = 0; p < el.properties.size(); ++p) {
          const auto& prop = el.properties[p];
          auto need = [&](std::size_t n) {
            if (n > all.size() - at) {
              throw io_error(file + ": element '" + el.name + "' record " + std::to_string(r) +
                             ": field '" + prop.name + "': unexpected end of file (truncated)");
            }
          };
          if (prop.is_list) {
            need(ply::type_size(prop.count_type));
            const double c = ply::read_binary(all.data() + at, prop.count_type);
            at += ply::type_size(prop.count_type);
            if (!(c >= 0.0)) {
              throw io_error(file + ": element '" + el.name + "' record " + std::to_string(r) +
                             ": field '" + prop.name + "': negative list length");
            }
            const long double bytes = static_cast<long double>(c) * ply::type_size(prop.type);
            if (bytes > static_cast<long double>(all.size() - at)) need(all.size() - at + 1);
            at += static_cast<std::size_t>(bytes);
          } else {
            need(ply::type_size(prop.type));
            if (e == vertex_element) {
              for (std::size_t w = 0; w < wanted.size(); ++w) {
                if (slot[w] == p) values[w] = ply::read_binary(all.data() + at, prop.type);
              }
            }
            at += ply::type_size(prop.type);
          }
        }
        if (e == vertex_element) check_finite(r, 0);
      }
    }
    if (at != all.size()) {
      throw io_error(file + ": " + std::to_string(all.size() - at) +
                     " bytes after the last element (wrong count in the header?)");
    }
  } else {
    // ASCII: one record per non-empty line; a record must have exactly the
    // values its properties (and list lengths) call for, so a wrong count
    // in the header surfaces as a line that is too short, too long, missing
    // or left over — each reported with its line number.
    ply::LineCursor cursor(all.substr(pos), line_no + 1);
    for (std::size_t e = 0; e < elements.size(); ++e) {
      const auto& el = elements[e];
      for (std::uint64_t r = 0; r < el.count; ++r) {
        if (!cursor.next(line)) {
          throw io_error(where(file, cursor.line() + 1) + ": element '" + el.name +
                         "': file ends after " + std::to_string(r) + " of " +
                         std::to_string(el.count) + " records (truncated or wrong count)");
        }
        ply::tokens(line, tok);
        std::size_t t = 0;
        for (std::size_t p = 0; p < el.properties.size(); ++p) {
          const auto& prop = el.properties[p];
          auto fail = [&](const std::string& what) {
            throw io_error(where(file, cursor.line(), prop.name) + ": " + what);
          };
          std::size_t n_values = 1;
          if (prop.is_list) {
            std::uint64_t c = 0;
            if (t >= tok.size() || !ply::parse_u64(tok[t], c)) fail("missing or bad list length");
            ++t;
            if (c > tok.size() - t) fail("list longer than the line");
            n_values = static_cast<std::size_t>(c);
          }
          for (std::size_t k = 0; k < n_values; ++k) {
            if (t >= tok.size()) fail("missing value (line has too few values)");
            double v = 0.0;
            if (!ply::parse_double(tok[t], v))
              fail("'" + std::string(tok[t]) + "' is not a number");
            if (e == vertex_element && !prop.is_list) {
              for (std::size_t w = 0; w < wanted.size(); ++w) {
                if (slot[w] == p) values[w] = v;
              }
            }
            ++t;
          }
        }
        if (t != tok.size()) {
          throw io_error(where(file, cursor.line()) + ": element '" + el.name + "': line has " +
                         std::to_string(tok.size()) + " values, expected " + std::to_string(t));
        }
        if (e == vertex_element) check_finite(r, cursor.line());
      }
    }
    if (cursor.next(line)) {
      throw io_error(where(file, cursor.line()) +
                     ": more data than the header declares (wrong count?)");
    }
  }
  return cloud;
}

/// The reader; see afford::read_point_cloud_ply() for the contract.
inline PointCloud read_cloud(const std::filesystem::path& path) {
  // A regular file of bounded size only: a device such as /dev/zero would
  // otherwise be read until memory runs out.
  const std::string data = read_input_file(path, InputLimits{max_file_bytes, 0});
  return parse_cloud(data, path.string());
}

}  // namespace afford::detail::ply
