// SPDX-License-Identifier: MIT
/// @file
/// Checks to run before the work starts, so that an unwritable output or an
/// output that is one of the inputs is found in a second, not after an hour:
/// check_output() for a file that write_file_atomically() will write,
/// check_distinct_outputs() for the outputs of one command,
/// check_output_directory() for a folder of outputs.
#pragma once

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstring>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "afford/core/atomic_file.hpp"
#include "afford/core/error.hpp"

namespace afford {

namespace detail {
inline void require_access(const std::filesystem::path& p, int how, const std::string& what) {
  if (::access(p.c_str(), how) != 0) throw io_error(what + errno_text(errno));
}
}  // namespace detail

/// Checks that write_file_atomically(@p output) can succeed and that it would
/// not overwrite any of @p inputs (the same file by any name: symbolic or
/// hard link, relative path). Inputs that do not exist are ignored.
/// @throws afford::io_error naming the output and the reason.
inline void check_output(const std::filesystem::path& output,
                         const std::vector<std::filesystem::path>& inputs = {}) {
  namespace fs = std::filesystem;
  const std::string name = output.string();
  const fs::path target = detail::follow_symlinks(output);
  struct stat st {};
  const bool exists = ::stat(target.c_str(), &st) == 0;
  if (exists && S_ISDIR(st.st_mode)) throw io_error(name + ": output is a directory");
  if (exists && !S_ISREG(st.st_mode) && !S_ISCHR(st.st_mode) && !S_ISBLK(st.st_mode) &&
      !S_ISFIFO(st.st_mode)) {
    throw io_error(name + ": output is not a regular file, a device or a FIFO");
  }
  if (exists && !S_ISREG(st.st_mode)) {  // written directly
    detail::require_access(target, W_OK, name + ": output is not writable: ");
    return;
  }
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw io_error(name + ": output directory '" + dir.string() + "' does not exist");
  }
  if (exists) {
    detail::require_access(target, W_OK, name + ": output is not writable: ");
  }
  // The temporary is made beside the target (an existing file with links is
  // rewritten in place, but a new one always needs the directory).
  if (!exists || st.st_nlink == 1) {
    detail::require_access(dir, W_OK | X_OK,
                           name + ": cannot create files in '" + dir.string() + "': ");
  }
  if (!exists) return;
  for (const fs::path& in : inputs) {
    std::error_code e;
    if (fs::exists(in, e) && fs::equivalent(in, target, e)) {
      throw io_error(name + ": output is the input file '" + in.string() +
                     "': choose another output");
    }
  }
}

/// Checks that no two of one command's @p outputs name the same file (by any
/// name: the same path spelled differently, a symbolic link, or a hard link
/// when the file exists), so one output never overwrites another.
/// @throws afford::io_error naming both outputs.
inline void check_distinct_outputs(const std::vector<std::filesystem::path>& outputs) {
  namespace fs = std::filesystem;
  std::vector<fs::path> resolved;
  for (const fs::path& o : outputs) {
    std::error_code ec;
    fs::path r = fs::weakly_canonical(detail::follow_symlinks(o), ec);
    resolved.push_back(ec ? fs::absolute(o).lexically_normal() : r);
  }
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    for (std::size_t j = i + 1; j < outputs.size(); ++j) {
      std::error_code ec;
      const bool same =
          resolved[i] == resolved[j] ||
          (fs::exists(resolved[i], ec) && fs::equivalent(resolved[i], resolved[j], ec));
      if (same) {
        throw io_error(outputs[j].string() + ": output is also the output '" + outputs[i].string() +
                       "': choose different outputs");
      }
    }
  }
}

/// Checks that @p dir is (or can be created as) a writable directory of
/// outputs; creates nothing.
/// @throws afford::io_error naming the folder and the reason.
inline void check_output_directory(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  const std::string name = dir.string();
  std::error_code ec;
  const fs::file_status st = fs::status(dir, ec);
  if (fs::exists(st)) {
    if (!fs::is_directory(st)) throw io_error(name + ": output folder is not a directory");
    detail::require_access(dir, W_OK | X_OK, name + ": output folder is not writable: ");
    return;
  }
  // The nearest existing ancestor must be a writable directory.
  fs::path up = dir.has_parent_path() ? dir.parent_path() : fs::path(".");
  while (!up.empty() && !fs::exists(up, ec) && up.has_parent_path() && up != up.parent_path()) {
    up = up.parent_path();
  }
  if (up.empty()) up = ".";
  if (!fs::is_directory(up, ec)) {
    throw io_error(name + ": cannot create the output folder: '" + up.string() +
                   "' is not a directory");
  }
  detail::require_access(up, W_OK | X_OK,
                         name + ": cannot create the output folder in '" + up.string() + "': ");
}

}  // namespace afford
