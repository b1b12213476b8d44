// SPDX-License-Identifier: MIT
/// @file
/// CSV field quoting per RFC 4180: a field that holds a comma, a double
/// quote, a CR or an LF (or leading / trailing spaces, which readers trim) is
/// written in double quotes, its double quotes doubled; any other field is
/// written as is, so files of plain names and numbers are unchanged; and the
/// reader that splits such a line back into its fields.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace afford {

/// Whether @p field must be quoted to survive a CSV round trip.
constexpr bool csv_needs_quotes(std::string_view field) {
  if (field.empty()) return false;
  if (field.front() == ' ' || field.back() == ' ') return true;
  for (const char c : field) {
    if (c == ',' || c == '"' || c == '\r' || c == '\n') return true;
  }
  return false;
}

/// @p field as one RFC 4180 CSV field: quoted when it needs to be.
/// Example: `a,b"q` → `"a,b""q"`; `box_03` → `box_03`.
inline std::string csv_field(std::string_view field) {
  if (!csv_needs_quotes(field)) return std::string(field);
  std::string out;
  out.reserve(field.size() + 2);
  out.push_back('"');
  for (const char c : field) {
    if (c == '"') out.push_back('"');
    out.push_back(c);
  }
  out.push_back('"');
  return out;
}

/// The fields of one CSV line, the inverse of csv_field() (RFC 4180: a field
/// in double quotes may hold commas and doubled quotes; a CR is dropped);
/// std::nullopt for an unclosed quote. Example: `a,"b,""c"""` → {`a`, `b,"c"`}.
inline std::optional<std::vector<std::string>> split_csv_record(const std::string& line) {
  std::vector<std::string> out(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c != '"') {
        out.back() += c;
      } else if (i + 1 < line.size() && line[i + 1] == '"') {
        out.back() += '"';
        ++i;
      } else {
        quoted = false;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.emplace_back();
    } else if (c != '\r') {
      out.back() += c;
    }
  }
  if (quoted) return std::nullopt;
  return out;
}

}  // namespace afford
