// SPDX-License-Identifier: MIT
/// @file
/// Bounded reading of input files: readers refuse what is not a regular file
/// (a character device such as /dev/zero, a FIFO, a directory), files larger
/// than their limit, and lines longer than theirs, so no input can make a
/// reader grow without bound.
#pragma once

#include <sys/stat.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <istream>
#include <string>

#include "afford/core/error.hpp"

namespace afford {

/// Limits of a bounded input.
struct InputLimits {
  std::uintmax_t max_bytes = 16ULL << 30;  ///< the largest file accepted (16 GiB)
  std::size_t max_line = 1U << 20;         ///< the longest line of a text file (1 MiB)
};

/// The size of @p path after checking that it is a regular file (symbolic
/// links followed) of at most @p limits.max_bytes.
/// @throws afford::io_error naming the file and the reason.
inline std::uintmax_t check_input_file(const std::filesystem::path& path,
                                       const InputLimits& limits = {}) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    throw io_error(path.string() + ": cannot open for reading: " + std::strerror(errno));
  }
  if (S_ISDIR(st.st_mode)) throw io_error(path.string() + ": cannot read: is a directory");
  if (!S_ISREG(st.st_mode)) {
    throw io_error(path.string() +
                   ": cannot read: not a regular file (a device, FIFO or socket); copy it to "
                   "a file first");
  }
  const auto size = static_cast<std::uintmax_t>(st.st_size);
  if (size > limits.max_bytes) {
    throw io_error(path.string() + ": file is " + std::to_string(size) +
                   " bytes, more than the limit of " + std::to_string(limits.max_bytes));
  }
  return size;
}

/// check_input_file(), then the file opened in binary mode.
/// @throws afford::io_error naming the file and the reason.
inline std::ifstream open_input_file(const std::filesystem::path& path,
                                     const InputLimits& limits = {}) {
  check_input_file(path, limits);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw io_error(path.string() + ": cannot open for reading: " + std::strerror(errno));
  return in;
}

/// check_input_file(), then the whole content (at most limits.max_bytes,
/// even if the file grows meanwhile).
/// @throws afford::io_error naming the file and the reason.
inline std::string read_input_file(const std::filesystem::path& path,
                                   const InputLimits& limits = {}) {
  const std::uintmax_t size = check_input_file(path, limits);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw io_error(path.string() + ": cannot open for reading: " + std::strerror(errno));
  std::string bytes(static_cast<std::size_t>(size), '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(size));
  bytes.resize(static_cast<std::size_t>(in.gcount()));
  if (in.bad()) throw io_error(path.string() + ": read error");
  return bytes;
}

/// Reads one line ('\n' removed, a '\r' kept) of at most @p max_line bytes.
/// @return false at the end of the input (nothing read).
/// @throws afford::io_error naming @p file and @p line_no when the line is longer.
inline bool read_bounded_line(std::istream& in, std::string& line, std::size_t max_line,
                              const std::string& file, std::size_t line_no) {
  line.clear();
  std::streambuf* sb = in.rdbuf();
  bool any = false;
  for (;;) {
    const auto c = sb->sbumpc();
    if (c == std::char_traits<char>::eof()) {
      in.setstate(std::ios::eofbit);
      return any;
    }
    any = true;
    if (c == '\n') return true;
    if (line.size() >= max_line) {
      throw io_error(where(file, line_no) + ": line longer than " + std::to_string(max_line) +
                     " bytes (not a text file of this kind?)");
    }
    line.push_back(static_cast<char>(c));
  }
}

}  // namespace afford
