// SPDX-License-Identifier: MIT
/// @file
/// Atomic file writing that respects what is there: write to a temporary
/// file beside the target, fsync it, then rename it over the target and fsync
/// the directory, so a reader never sees a half-written file, a failed write
/// never destroys what was there, and a power loss after the call keeps the
/// new content.
///
/// What is at the output path decides how it is written:
///  - a symbolic link: the file it points to is written (the link stays);
///  - a character or block device or a FIFO: written directly, never replaced
///    (so `--out /dev/null` as root leaves /dev/null a device); opening a
///    FIFO waits for its reader, as any writer does;
///  - an existing regular file: its permission bits are given to the new
///    file and its owner and group where the process may (fchown); a file
///    with several hard links, or whose owner cannot be given, is rewritten
///    in place from the complete temporary instead (links and owner kept;
///    atomic against a failing producer, not against a kill during the copy);
///    when that is not allowed either, it is replaced and the report says
///    what was not kept;
///  - a directory or a socket: refused.
/// Temporaries are registered for removal on SIGINT / SIGTERM, and stale
/// ones of dead processes beside the target are removed (core/temp_files.hpp).
#pragma once

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <ostream>
#include <streambuf>
#include <string>
#include <system_error>

#include "afford/core/error.hpp"
#include "afford/core/temp_files.hpp"

namespace afford {

/// What write_file_atomically() did.
struct AtomicWriteReport {
  std::filesystem::path target;  ///< the file written (the path with symbolic links followed)
  bool direct = false;           ///< a device or FIFO, written directly
  bool in_place = false;         ///< rewritten in place (hard links or owner kept)
  std::string not_kept;          ///< what of the old file could not be kept; empty when all was
};

namespace detail {

/// The message of errno value @p e.
inline std::string errno_text(int e) { return std::strerror(e); }

/// An output stream buffer over a POSIX file descriptor that remembers the
/// first write error (errno), so the caller can say why a write failed.
class FdStreamBuf : public std::streambuf {
 public:
  explicit FdStreamBuf(int fd) : fd_(fd) { setp(buf_.data(), buf_.data() + buf_.size()); }
  [[nodiscard]] int error() const { return error_; }

 protected:
  int_type overflow(int_type c) override {
    if (!drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }
  int sync() override { return drain() ? 0 : -1; }

 private:
  bool drain() {
    const char* p = pbase();
    std::size_t n = static_cast<std::size_t>(pptr() - pbase());
    while (n > 0 && error_ == 0) {
      const ssize_t w = ::write(fd_, p, n);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) {
        error_ = w < 0 ? errno : EIO;
        break;
      }
      p += w;
      n -= static_cast<std::size_t>(w);
    }
    setp(buf_.data(), buf_.data() + buf_.size());
    return error_ == 0;
  }
  int fd_;
  int error_ = 0;
  std::array<char, 1 << 16> buf_{};
};

/// Closes a descriptor on scope exit.
struct FdCloser {
  int fd = -1;
  ~FdCloser() {
    if (fd >= 0) ::close(fd);
  }
};

/// @p path with symbolic links of its last component followed (a dangling
/// link gives its target, which is then created).
/// @throws afford::io_error on a link loop.
inline std::filesystem::path follow_symlinks(const std::filesystem::path& path) {
  namespace fs = std::filesystem;
  fs::path p = path;
  for (int hops = 0; hops < 40; ++hops) {
    std::error_code ec;
    if (!fs::is_symlink(fs::symlink_status(p, ec))) return p;
    const fs::path t = fs::read_symlink(p, ec);
    if (ec) throw io_error(path.string() + ": cannot read symbolic link: " + ec.message());
    p = t.is_absolute() ? t : p.parent_path() / t;
  }
  throw io_error(path.string() + ": too many levels of symbolic links");
}

/// Runs @p write on a stream over @p fd; throws naming the reason on failure.
inline void write_to_fd(int fd, const std::string& what,
                        const std::function<void(std::ostream&)>& write) {
  FdStreamBuf buf(fd);
  std::ostream os(&buf);
  write(os);
  os.flush();
  if (!os || buf.error() != 0) {
    throw io_error(what + ": write failed: " +
                   (buf.error() != 0 ? errno_text(buf.error()) : std::string("stream error")));
  }
}

/// fsync, tolerating descriptors that cannot be synced (EINVAL: devices, pipes).
inline void sync_fd(int fd, const std::string& what) {
  if (::fsync(fd) != 0 && errno != EINVAL && errno != EROFS) {
    throw io_error(what + ": cannot sync to disk: " + errno_text(errno));
  }
}

/// fsync of a directory (the rename's durability); best effort.
inline void sync_directory(const std::filesystem::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

/// Copies the content of @p from (positioned anywhere) over @p to_path in
/// place (O_TRUNC), fsynced. @return 0, or the errno of the open when the
/// target cannot be opened; throws for later failures.
inline int copy_in_place(int from, const std::filesystem::path& to_path, const std::string& what) {
  const int to = ::open(to_path.c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC | O_NOCTTY);
  if (to < 0) return errno;
  FdCloser close_to{to};
  std::array<char, 1 << 16> buf{};
  off_t at = 0;
  for (;;) {
    const ssize_t n = ::pread(from, buf.data(), buf.size(), at);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw io_error(what + ": cannot read back the temporary file: " + errno_text(errno));
    if (n == 0) break;
    at += n;
    const char* p = buf.data();
    auto left = static_cast<std::size_t>(n);
    while (left > 0) {
      const ssize_t w = ::write(to, p, left);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) throw io_error(what + ": write failed: " + errno_text(w < 0 ? errno : EIO));
      p += w;
      left -= static_cast<std::size_t>(w);
    }
  }
  sync_fd(to, what);
  return 0;
}

}  // namespace detail

/// Writes @p path atomically (see the file comment for what happens to
/// links, devices, FIFOs and existing files). @p write receives an open
/// binary stream; when it returns normally and every byte was written, the
/// temporary file replaces the target. On any failure (exception or write
/// error) the temporary is removed, the target is left untouched and
/// afford::io_error is thrown with the reason (strerror).
/// @return what was done, and what of an existing file could not be kept.
inline AtomicWriteReport write_file_atomically(const std::filesystem::path& path,
                                               const std::function<void(std::ostream&)>& write) {
  namespace fs = std::filesystem;
  AtomicWriteReport report;
  const fs::path target = detail::follow_symlinks(path);
  report.target = target;
  const std::string name = path.string();
  struct stat st {};
  const bool exists = ::stat(target.c_str(), &st) == 0;
  if (exists && S_ISDIR(st.st_mode)) throw io_error(name + ": cannot write: is a directory");
  if (exists && (S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode) || S_ISFIFO(st.st_mode))) {
    const int fd = ::open(target.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY);
    if (fd < 0) throw io_error(name + ": cannot open for writing: " + detail::errno_text(errno));
    detail::FdCloser closer{fd};
    detail::write_to_fd(fd, name, write);
    detail::sync_fd(fd, name);
    report.direct = true;
    return report;
  }
  if (exists && !S_ISREG(st.st_mode)) {
    throw io_error(name + ": cannot write: not a regular file, a device or a FIFO");
  }
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw io_error(name + ": cannot write: directory '" + dir.string() + "' does not exist");
  }
  const std::string base = target.filename().string();
  remove_stale_temporaries(dir, base);
  // Unique per process and call, so concurrent writers of different files are safe.
  static std::atomic<unsigned long> counter{0};
  const fs::path tmp = dir / temp_file_name(base, counter.fetch_add(1));
  const mode_t mode = exists ? static_cast<mode_t>(st.st_mode & 07777) : 0666;
  const int fd = ::open(tmp.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, mode);
  if (fd < 0) {
    throw io_error(name + ": cannot open temporary file '" + tmp.string() +
                   "' for writing: " + detail::errno_text(errno));
  }
  const ScopedTempRegistration registration(tmp);
  detail::FdCloser closer{fd};
  try {
    detail::write_to_fd(fd, name, write);
    bool owner_lost = false;
    bool links = false;
    if (exists) {
      struct stat now {};
      ::fstat(fd, &now);
      if (::fchmod(fd, mode) != 0) report.not_kept = "mode";
      owner_lost = (now.st_uid != st.st_uid || now.st_gid != st.st_gid) &&
                   ::fchown(fd, st.st_uid, st.st_gid) != 0;
      links = st.st_nlink > 1;
    }
    detail::sync_fd(fd, name);
    if (owner_lost || links) {
      if (detail::copy_in_place(fd, target, name) == 0) {
        report.in_place = true;
        report.not_kept.clear();
        ::unlink(tmp.c_str());
        return report;
      }
      // Not writable in place: replace it, and say what is lost.
      auto add = [&](const char* what) {
        report.not_kept += (report.not_kept.empty() ? "" : ", ") + std::string(what);
      };
      if (owner_lost) add("owner");
      if (links) add("hard links");
    }
    if (::rename(tmp.c_str(), target.c_str()) != 0) {
      throw io_error(name + ": cannot rename temporary file: " + detail::errno_text(errno));
    }
    detail::sync_directory(dir);
  } catch (...) {
    ::unlink(tmp.c_str());
    throw;
  }
  return report;
}

}  // namespace afford
