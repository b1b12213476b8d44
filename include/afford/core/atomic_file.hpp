// SPDX-License-Identifier: MIT
/// @file
/// Atomic file writing: write to a temporary file beside the target, flush,
/// then rename over it, so a reader never sees a half-written file and a
/// failed write never destroys what was there.
#pragma once

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <system_error>

#include "afford/core/error.hpp"

namespace afford {

/// Writes @p path atomically. @p write receives an open binary stream; when it
/// returns normally and the stream is good, the temporary file replaces
/// @p path. On any failure (exception or stream error) the temporary is
/// removed, @p path is left untouched and afford::io_error is thrown.
inline void write_file_atomically(const std::filesystem::path& path,
                                  const std::function<void(std::ostream&)>& write) {
  namespace fs = std::filesystem;
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw io_error(path.string() + ": cannot write: directory '" + dir.string() +
                   "' does not exist");
  }
  // Unique per process and call, so concurrent writers of different files are safe.
  static std::atomic<unsigned long> counter{0};
  const fs::path tmp = dir / ("." + path.filename().string() + ".tmp" + std::to_string(::getpid()) +
                              "_" + std::to_string(counter.fetch_add(1)));
  try {
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      if (!out) throw io_error(path.string() + ": cannot open temporary file for writing");
      write(out);
      out.flush();
      if (!out) throw io_error(path.string() + ": write failed (disk full?)");
    }
    fs::rename(tmp, path, ec);
    if (ec) throw io_error(path.string() + ": cannot rename temporary file: " + ec.message());
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
}

}  // namespace afford
