// SPDX-License-Identifier: MIT
/// @file
/// The library's error types and its precondition check.
///
/// Four tiers (STYLE.md): misuse at compile time (concepts, static_assert);
/// broken preconditions by AFFORD_ASSERT (on in Debug, handler replaceable);
/// bad runtime input throws afford::invalid_argument or afford::io_error with a
/// message that names the file, line and field; algorithm outcomes are data.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace afford {

/// Bad runtime input: a parameter out of range, a malformed record, a NaN.
/// The message names what was wrong and, where known, where (file, line, field).
class invalid_argument : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// A file could not be read or written, or its content is not what it claims.
class io_error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Builds "file:line: field: message" style locations for error messages.
/// @param file path of the file (may be empty)
/// @param line 1-based line number, 0 when unknown
/// @param field column or field name (may be empty)
inline std::string where(const std::string& file, std::size_t line = 0,
                         const std::string& field = {}) {
  std::string s = file;
  if (line > 0) {
    s.append(":");
    s.append(std::to_string(line));
  }
  if (!field.empty()) {
    if (!s.empty()) s.append(": ");
    s.append("field '");
    s.append(field);
    s.append("'");
  }
  return s;
}

/// A number for messages, printed with %g: 1e-09 stays 1e-09 (std::to_string
/// would print 0.000000), 0.12 stays 0.12, and NaN and infinity read "nan" and "inf".
inline std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

/// Signature of the handler AFFORD_ASSERT calls on a broken precondition.
using assert_handler = void (*)(const char* expr, const char* file, int line, const char* msg);

namespace detail {
[[noreturn]] inline void default_assert_handler(const char* expr, const char* file, int line,
                                                const char* msg) {
  std::fprintf(stderr, "%s:%d: afford precondition failed: %s (%s)\n", file, line, expr, msg);
  std::abort();
}
inline assert_handler& current_assert_handler() {
  static assert_handler handler = &default_assert_handler;
  return handler;
}
}  // namespace detail

/// Replaces the handler of AFFORD_ASSERT (for example with one that throws in tests).
/// Not thread-safe: set it once at start-up. @return the previous handler.
inline assert_handler set_assert_handler(assert_handler handler) {
  assert_handler old = detail::current_assert_handler();
  detail::current_assert_handler() = handler;
  return old;
}

}  // namespace afford

/// AFFORD_ASSERT(cond, msg): checks a precondition in Debug builds (or when
/// AFFORD_ENABLE_ASSERTS is defined); compiles to nothing otherwise.
#ifndef AFFORD_ASSERT
#if !defined(NDEBUG) || defined(AFFORD_ENABLE_ASSERTS)
#define AFFORD_ASSERT(cond, msg) \
  ((cond) ? static_cast<void>(0) \
          : ::afford::detail::current_assert_handler()(#cond, __FILE__, __LINE__, (msg)))
#else
#define AFFORD_ASSERT(cond, msg) static_cast<void>(0)
#endif
#endif
