// SPDX-License-Identifier: MIT
/// @file
/// CSV field quoting per RFC 4180: a field that holds a comma, a double
/// quote, a CR or an LF (or leading / trailing spaces, which readers trim) is
/// written in double quotes, its double quotes doubled; any other field is
/// written as is, so files of plain names and numbers are unchanged.
#pragma once

#include <string>
#include <string_view>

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

}  // namespace afford
