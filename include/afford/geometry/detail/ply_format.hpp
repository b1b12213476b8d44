// SPDX-License-Identifier: MIT
/// @file
/// Internal: the PLY format machinery shared by the point-cloud and mesh
/// parsers (detail/ply_parse.hpp): scalar types and their typed readers (either
/// byte order), the header parser, and one record walker per encoding
/// (ASCII, binary) that hands values to a RecordVisitor.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "afford/core/error.hpp"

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

/// Reads a scalar of type t in the host's byte order at p (caller checked the bounds).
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

/// Reads a scalar of type t at p, byte-swapped first when @p swap (the file's
/// byte order is not the host's).
inline double read_scalar(const char* p, Type t, bool swap) {
  if (!swap) return read_binary(p, t);
  std::array<char, 8> b{};
  const std::size_t n = type_size(t);
  for (std::size_t i = 0; i < n; ++i) b[i] = p[n - 1 - i];
  return read_binary(b.data(), t);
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

/// Parses a whole token as a float, rounded once from the decimal (as a
/// `float` property's value is), widened to double.
inline bool parse_float(std::string_view s, double& v) {
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (b != e && *b == '+') ++b;
  float f = 0.0F;
  const auto r = std::from_chars(b, e, f);
  v = static_cast<double>(f);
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

/// The body encoding a header declares.
enum class Format : std::uint8_t { ascii, binary_little_endian, binary_big_endian };

/// What the header parser accepts beyond the common core.
struct HeaderRules {
  bool big_endian = false;     ///< accept binary_big_endian (else "unsupported format")
  bool sensor_origins = true;  ///< parse "comment sensor_origin <id> <x> <y> <z>"
  bool skip_unknown = false;   ///< skip lines with an unknown keyword (else an error)
  std::string_view formats = "ascii or binary_little_endian only";  ///< for the message
};

/// A parsed header: the elements in file order and where the body starts.
struct Header {
  Format format = Format::ascii;
  std::vector<Element> elements;
  std::vector<Eigen::Vector3d> sensor_origins;  ///< NaN where an id has no comment
  std::size_t body = 0;   ///< offset of the body's first byte (after end_header's '\n')
  std::size_t lines = 0;  ///< header lines; the body's first line is lines + 1
  [[nodiscard]] bool binary() const { return format != Format::ascii; }
  /// Whether binary values must be byte-swapped on this host.
  [[nodiscard]] bool swap() const {
    return binary() &&
           (format == Format::binary_little_endian) != (std::endian::native == std::endian::little);
  }
  /// The index of the first element called @p name, elements.size() when none.
  [[nodiscard]] std::size_t find(std::string_view name) const {
    for (std::size_t e = 0; e < elements.size(); ++e) {
      if (elements[e].name == name) return e;
    }
    return elements.size();
  }
};

/// Parses "comment sensor_origin <id> <x> <y> <z>" into @p origins.
inline void parse_sensor_origin(const std::vector<std::string_view>& tok, const std::string& file,
                                std::size_t line_no, std::vector<Eigen::Vector3d>& origins) {
  std::uint64_t id = 0;
  Eigen::Vector3d o;
  if (tok.size() != 6 || !parse_u64(tok[2], id) || id > 65535 || !parse_double(tok[3], o.x()) ||
      !parse_double(tok[4], o.y()) || !parse_double(tok[5], o.z()) || !o.allFinite()) {
    throw io_error(where(file, line_no, "sensor_origin") +
                   ": expected 'comment sensor_origin <id 0..65535> <x> <y> <z>' (finite)");
  }
  if (origins.size() <= id)
    origins.resize(static_cast<std::size_t>(id) + 1, Eigen::Vector3d::Constant(std::nan("")));
  origins[static_cast<std::size_t>(id)] = o;
}

/// Parses a "property ..." line's tokens into a Property.
inline Property parse_property(const std::vector<std::string_view>& tok, const std::string& file,
                               std::size_t line_no) {
  if (tok.size() == 5 && tok[1] == "list") {
    const auto ct = parse_type(tok[2]);
    const auto vt = parse_type(tok[3]);
    if (!ct || !vt || *ct == Type::f32 || *ct == Type::f64) {
      throw io_error(where(file, line_no, std::string(tok[4])) + ": bad list types");
    }
    return {std::string(tok[4]), *vt, true, *ct};
  }
  if (tok.size() == 3) {
    const auto t = parse_type(tok[1]);
    if (!t) {
      throw io_error(where(file, line_no, std::string(tok[2])) + ": unknown type '" +
                     std::string(tok[1]) + "'");
    }
    return {std::string(tok[2]), *t, false, Type::u8};
  }
  throw io_error(where(file, line_no, "property") + ": malformed property line");
}

/// Parses the "format <type> 1.0" line's tokens.
inline Format parse_format(const std::vector<std::string_view>& tok, const std::string& file,
                           std::size_t line_no, const HeaderRules& rules) {
  if (tok.size() != 3 || tok[2] != "1.0") {
    throw io_error(where(file, line_no, "format") + ": expected 'format <type> 1.0'");
  }
  if (tok[1] == "ascii") return Format::ascii;
  if (tok[1] == "binary_little_endian") return Format::binary_little_endian;
  if (tok[1] == "binary_big_endian" && rules.big_endian) return Format::binary_big_endian;
  throw io_error(where(file, line_no, "format") + ": unsupported format '" + std::string(tok[1]) +
                 "' (" + std::string(rules.formats) + ")");
}

/// Parses the header of the PLY content @p all (named @p file in messages).
/// The header is read line by line from the same buffer as the body, so the
/// body starts exactly after the '\n' of end_header (binary data may follow
/// immediately). Every error names the header line it was found on.
inline Header parse_header(std::string_view all, const std::string& file,
                           const HeaderRules& rules) {
  Header h;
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
  tokens(line, tok);
  if (tok.size() != 1 || tok[0] != "ply") {
    throw io_error(where(file, 1) + ": not a PLY file (first line is not 'ply')");
  }
  bool have_format = false;
  bool ended = false;
  while (next_header_line(line)) {
    tokens(line, tok);
    if (tok.empty()) continue;
    if (rules.sensor_origins && tok[0] == "comment" && tok.size() >= 2 &&
        tok[1] == "sensor_origin") {
      parse_sensor_origin(tok, file, line_no, h.sensor_origins);
    } else if (tok[0] == "comment" || tok[0] == "obj_info") {
      continue;
    } else if (tok[0] == "end_header") {
      ended = true;
      break;
    } else if (tok[0] == "format") {
      h.format = parse_format(tok, file, line_no, rules);
      have_format = true;
    } else if (tok[0] == "element") {
      std::uint64_t count = 0;
      if (tok.size() != 3 || !parse_u64(tok[2], count)) {
        throw io_error(where(file, line_no, "element") +
                       ": expected 'element <name> <non-negative count>'");
      }
      h.elements.push_back({std::string(tok[1]), count, {}, line_no});
    } else if (tok[0] == "property") {
      if (h.elements.empty()) {
        throw io_error(where(file, line_no, "property") + ": property before any element");
      }
      h.elements.back().properties.push_back(parse_property(tok, file, line_no));
    } else if (!rules.skip_unknown) {
      throw io_error(where(file, line_no) + ": unknown header keyword '" + std::string(tok[0]) +
                     "'");
    }
  }
  if (!ended) throw io_error(where(file, line_no) + ": header has no end_header (truncated?)");
  if (!have_format) throw io_error(file + ": header has no format line");
  h.body = pos;
  h.lines = line_no;
  return h;
}

/// The fewest body bytes the header's elements can take: per record the
/// scalar sizes and a list's count (binary), or one digit and one separator
/// per value (ASCII). long double: counts up to 2^64 times record sizes must
/// not overflow. A header claiming more than the file holds is rejected with
/// this before anything is reserved (docs/architecture.md §12).
inline long double min_body_bytes(const Header& h) {
  long double needed = 0.0L;
  for (const auto& e : h.elements) {
    std::size_t per = 0;
    for (const auto& p : e.properties) {
      per += h.binary() ? (p.is_list ? type_size(p.count_type) : type_size(p.type)) : 2;
    }
    needed +=
        static_cast<long double>(e.count) * static_cast<long double>(std::max<std::size_t>(per, 1));
  }
  return needed;
}

/// min_body_bytes() as text: the integer below 2^64, else in scientific
/// notation (a hostile header's count times its record size can exceed
/// every integer type, and converting such a value to one is undefined).
inline std::string byte_count_text(long double bytes) {
  if (bytes < 0x1p64L) return std::to_string(static_cast<unsigned long long>(bytes));
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3Le", bytes);
  return buf;
}

/// What a record walker calls; `line` is the ASCII line (0 in binary).
template <class V>
concept RecordVisitor = requires(V v, std::size_t e, std::uint64_t r, std::size_t p, double x,
                                 const std::vector<double>& list) {
  { v.wants(e) } -> std::convertible_to<bool>;  ///< whether element e's values matter
  v.scalar(e, p, x);                            ///< scalar property p of the record
  v.list(e, r, p, list, std::size_t{});         ///< list property p of record r
  v.record(e, r, std::size_t{});                ///< record r of element e is complete
  /// ASCII: a `float` property's text is rounded to float (as a binary file
  /// stores it), or kept as the nearest double.
  { V::round_to_declared } -> std::convertible_to<bool>;
};

/// Walks a binary body record by record with a bounds check before each
/// read; list lengths are checked against the remaining bytes before
/// anything is read or skipped. `at` never passes all.size(). Values of an
/// element the visitor does not want are skipped, not decoded.
template <RecordVisitor V>
void walk_binary(std::string_view all, const Header& h, const std::string& file, V& visit) {
  const bool swap = h.swap();
  std::size_t at = h.body;
  std::vector<double> list;
  for (std::size_t e = 0; e < h.elements.size(); ++e) {
    const auto& el = h.elements[e];
    const bool wanted = visit.wants(e);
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
          need(type_size(prop.count_type));
          const double c = read_scalar(all.data() + at, prop.count_type, swap);
          at += type_size(prop.count_type);
          if (!(c >= 0.0)) {
            throw io_error(file + ": element '" + el.name + "' record " + std::to_string(r) +
                           ": field '" + prop.name + "': negative list length");
          }
          const std::size_t size = type_size(prop.type);
          const long double bytes = static_cast<long double>(c) * size;
          if (bytes > static_cast<long double>(all.size() - at)) need(all.size() - at + 1);
          if (wanted) {
            list.resize(static_cast<std::size_t>(c));
            for (std::size_t k = 0; k < list.size(); ++k) {
              list[k] = read_scalar(all.data() + at + k * size, prop.type, swap);
            }
            visit.list(e, r, p, list, 0);
          }
          at += static_cast<std::size_t>(bytes);
        } else {
          need(type_size(prop.type));
          if (wanted) visit.scalar(e, p, read_scalar(all.data() + at, prop.type, swap));
          at += type_size(prop.type);
        }
      }
      if (wanted) visit.record(e, r, 0);
    }
  }
  if (at != all.size()) {
    throw io_error(file + ": " + std::to_string(all.size() - at) +
                   " bytes after the last element (wrong count in the header?)");
  }
}

/// Walks an ASCII body: one record per non-empty line; a record must have
/// exactly the values its properties (and list lengths) call for, so a wrong
/// count in the header surfaces as a line that is too short, too long,
/// missing or left over — each reported with its line number.
template <RecordVisitor V>
void walk_ascii(std::string_view all, const Header& h, const std::string& file, V& visit) {
  LineCursor cursor(all.substr(h.body), h.lines + 1);
  std::string_view line;
  std::vector<std::string_view> tok;
  std::vector<double> list;
  for (std::size_t e = 0; e < h.elements.size(); ++e) {
    const auto& el = h.elements[e];
    const bool wanted = visit.wants(e);
    for (std::uint64_t r = 0; r < el.count; ++r) {
      if (!cursor.next(line)) {
        throw io_error(where(file, cursor.line() + 1) + ": element '" + el.name +
                       "': file ends after " + std::to_string(r) + " of " +
                       std::to_string(el.count) + " records (truncated or wrong count)");
      }
      tokens(line, tok);
      std::size_t t = 0;
      for (std::size_t p = 0; p < el.properties.size(); ++p) {
        const auto& prop = el.properties[p];
        auto fail = [&](const std::string& what) {
          throw io_error(where(file, cursor.line(), prop.name) + ": " + what);
        };
        std::size_t n_values = 1;
        if (prop.is_list) {
          std::uint64_t c = 0;
          if (t >= tok.size() || !parse_u64(tok[t], c)) fail("missing or bad list length");
          ++t;
          if (c > tok.size() - t) fail("list longer than the line");
          n_values = static_cast<std::size_t>(c);
          list.clear();
        }
        for (std::size_t k = 0; k < n_values; ++k) {
          if (t >= tok.size()) fail("missing value (line has too few values)");
          double v = 0.0;
          const bool as_float = V::round_to_declared && prop.type == Type::f32;
          if (!(as_float ? parse_float(tok[t], v) : parse_double(tok[t], v))) {
            fail("'" + std::string(tok[t]) + "' is not a number");
          }
          if (wanted && prop.is_list) list.push_back(v);
          if (wanted && !prop.is_list) visit.scalar(e, p, v);
          ++t;
        }
        if (wanted && prop.is_list) visit.list(e, r, p, list, cursor.line());
      }
      if (t != tok.size()) {
        throw io_error(where(file, cursor.line()) + ": element '" + el.name + "': line has " +
                       std::to_string(tok.size()) + " values, expected " + std::to_string(t));
      }
      if (wanted) visit.record(e, r, cursor.line());
    }
  }
  if (cursor.next(line)) {
    throw io_error(where(file, cursor.line()) +
                   ": more data than the header declares (wrong count?)");
  }
}

/// Walks the body in the header's encoding.
template <RecordVisitor V>
void walk(std::string_view all, const Header& h, const std::string& file, V& visit) {
  if (h.binary()) {
    walk_binary(all, h, file, visit);
  } else {
    walk_ascii(all, h, file, visit);
  }
}

inline constexpr std::size_t none = std::numeric_limits<std::size_t>::max();

/// slot[w] = the index of the scalar vertex property named wanted[w] (or
/// one of its aliases), `none` when absent; a list or a duplicate is an error.
template <std::size_t N>
std::array<std::size_t, N> find_slots(const Element& ve, const std::string& file,
                                      const std::array<std::string_view, N>& wanted,
                                      std::string_view alias_of_last = {}) {
  std::array<std::size_t, N> slot{};
  slot.fill(none);
  for (std::size_t p = 0; p < ve.properties.size(); ++p) {
    for (std::size_t w = 0; w < N; ++w) {
      const bool alias =
          w + 1 == N && !alias_of_last.empty() && ve.properties[p].name == alias_of_last;
      if (ve.properties[p].name == wanted[w] || alias) {
        if (ve.properties[p].is_list) {
          throw io_error(where(file, ve.header_line, std::string(wanted[w])) +
                         ": is a list, expected a scalar");
        }
        if (slot[w] != none) {
          throw io_error(where(file, ve.header_line, std::string(wanted[w])) +
                         ": vertex property declared twice");
        }
        slot[w] = p;
      }
    }
  }
  for (std::size_t w = 0; w < 3; ++w) {
    if (slot[w] == none) {
      throw io_error(where(file, ve.header_line, std::string(wanted[w])) +
                     ": vertex element has no property '" + std::string(wanted[w]) + "'");
    }
  }
  return slot;
}

/// "file:line: vertex v" (ASCII) or "file: vertex v" (binary, line 0).
inline std::string record_at(const std::string& file, std::size_t line, std::string_view what,
                             std::uint64_t r) {
  return (line > 0 ? where(file, line) : file) + ": " + std::string(what) + " " + std::to_string(r);
}

}  // namespace afford::detail::ply
