// SPDX-License-Identifier: MIT
/// @file
/// The temporary files of atomic writes (core/atomic_file.hpp): a small
/// async-signal-safe registry of the live ones, removed on SIGINT and SIGTERM,
/// and the removal of stale ones that a killed process left behind.
///
/// Temporary names are `.NAME.tmp<pid>@<host>_<n>` beside the target NAME
/// (temp_file_name()), so a stale one names the process and the host that
/// made it: it is removed once that process is gone (kill(pid, 0) fails
/// with ESRCH), and only by a process on the same host, since on a file
/// system shared by several hosts (a cluster's home or scratch) another
/// host's pid says nothing here. A temporary of a live process, of a pid
/// that a new process reuses, or of another host is left alone. Names of
/// the older form `.NAME.tmp<pid>_<n>` (no host) are judged by the pid
/// alone, as before.
#pragma once

#include <signal.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cstddef>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <string>
#include <string_view>
#include <system_error>

namespace afford {

namespace detail {

/// Fixed storage, so that the signal handler reads it without allocating or
/// locking. A slot is 0 free, 1 being filled, 2 live.
struct TempRegistry {
  static constexpr std::size_t slots = 64;
  static constexpr std::size_t path_max = 4096;
  std::array<std::atomic<int>, slots> state{};
  char paths[slots][path_max]{};
};
inline constinit TempRegistry temp_registry{};

/// The actions SIGINT and SIGTERM had before ours (restored in the handler).
inline struct sigaction previous_sigint {};
inline struct sigaction previous_sigterm {};

/// Removes every live temporary, restores the previous action and re-raises,
/// so the process ends (or the program's own handler runs) as it would have.
/// Only async-signal-safe calls: atomic loads, unlink, sigaction, raise.
inline void afford_temp_signal_handler(int sig) {
  const int saved_errno = errno;
  for (std::size_t i = 0; i < TempRegistry::slots; ++i) {
    if (temp_registry.state[i].load(std::memory_order_acquire) == 2) {
      ::unlink(temp_registry.paths[i]);
      temp_registry.state[i].store(0, std::memory_order_release);
    }
  }
  ::sigaction(sig, sig == SIGINT ? &previous_sigint : &previous_sigterm, nullptr);
  ::raise(sig);  // delivered when this handler returns
  errno = saved_errno;
}

/// Installs the handler for SIGINT and SIGTERM unless it is installed
/// already or the signal is ignored (a background job keeps ignoring it).
/// Checked at every registration, so a program (or a test framework) that
/// replaced the handler meanwhile gets it back, chained before its own.
inline void install_temp_signal_handlers() {
  static std::mutex m;
  const std::lock_guard<std::mutex> lock(m);
  struct sigaction ours {};
  ours.sa_handler = &afford_temp_signal_handler;
  sigemptyset(&ours.sa_mask);
  ours.sa_flags = 0;
  for (const int sig : {SIGINT, SIGTERM}) {
    struct sigaction now {};
    if (::sigaction(sig, nullptr, &now) != 0) continue;
    if (now.sa_handler == SIG_IGN || now.sa_handler == &afford_temp_signal_handler) continue;
    (sig == SIGINT ? previous_sigint : previous_sigterm) = now;
    ::sigaction(sig, &ours, nullptr);
  }
}

}  // namespace detail

/// A live temporary file, registered for removal on SIGINT / SIGTERM while
/// this object exists. When the registry is full (64 at once) the file is
/// simply not registered: it is still removed on any error, and as stale
/// once the process is gone.
class ScopedTempRegistration {
 public:
  explicit ScopedTempRegistration(const std::filesystem::path& tmp) {
    const std::string s = tmp.string();
    if (s.size() + 1 > detail::TempRegistry::path_max) return;
    detail::install_temp_signal_handlers();
    for (std::size_t i = 0; i < detail::TempRegistry::slots; ++i) {
      int expected = 0;
      if (detail::temp_registry.state[i].compare_exchange_strong(expected, 1)) {
        std::memcpy(detail::temp_registry.paths[i], s.c_str(), s.size() + 1);
        detail::temp_registry.state[i].store(2, std::memory_order_release);
        slot_ = static_cast<int>(i);
        return;
      }
    }
  }
  ~ScopedTempRegistration() {
    if (slot_ >= 0) {
      detail::temp_registry.state[static_cast<std::size_t>(slot_)].store(0,
                                                                         std::memory_order_release);
    }
  }
  ScopedTempRegistration(const ScopedTempRegistration&) = delete;
  ScopedTempRegistration& operator=(const ScopedTempRegistration&) = delete;
  /// Whether the file is in the registry.
  [[nodiscard]] bool registered() const { return slot_ >= 0; }

 private:
  int slot_ = -1;
};

/// This host's name as temporaries carry it: gethostname() with every
/// character other than A-Z, a-z, 0-9 and '-' made '-', at most 32 of them
/// ("unknown" when there is none), so it contains neither '@' nor '_'.
inline const std::string& temp_host() {
  static const std::string host = [] {
    std::array<char, 256> buf{};
    std::string h;
    if (::gethostname(buf.data(), buf.size() - 1) == 0) h = buf.data();
    if (h.size() > 32) h.resize(32);
    for (char& c : h) {
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
      if (!ok) c = '-';
    }
    return h.empty() ? std::string("unknown") : h;
  }();
  return host;
}

/// The name of this process's @p n-th temporary of target file name
/// @p target: `.TARGET.tmp<pid>@<host>_<n>` (host = temp_host()).
inline std::string temp_file_name(std::string_view target, unsigned long n) {
  return "." + std::string(target) + ".tmp" + std::to_string(::getpid()) + "@" + temp_host() + "_" +
         std::to_string(n);
}

/// The host in a temporary's name `.NAME.tmp<pid>@<host>_<n>`; empty for
/// the older form without one, or when @p filename is not a temporary.
inline std::string_view temp_file_host(std::string_view filename) {
  const std::size_t at = filename.rfind(".tmp");
  const std::size_t us = filename.rfind('_');
  if (at == std::string_view::npos || us == std::string_view::npos || us < at) return {};
  const std::size_t sign = filename.find('@', at);
  if (sign == std::string_view::npos || sign > us) return {};
  return filename.substr(sign + 1, us - sign - 1);
}

/// The process id in a temporary's name `.NAME.tmp<pid>@<host>_<n>` (or
/// `.NAME.tmp<pid>_<n>`), or 0 when @p filename is not one (of target
/// @p target when it is not empty).
inline long temp_file_owner(std::string_view filename, std::string_view target = {}) {
  if (filename.size() < 2 || filename.front() != '.') return 0;
  const std::size_t at = filename.rfind(".tmp");
  if (at == std::string_view::npos || at < 2) return 0;
  if (!target.empty() && filename.substr(1, at - 1) != target) return 0;
  const std::string_view rest = filename.substr(at + 4);
  const std::size_t us = rest.rfind('_');
  if (us == 0 || us == std::string_view::npos || us + 1 == rest.size()) return 0;
  const std::size_t sign = rest.find('@');
  const std::size_t digits = sign < us ? sign : us;  // the pid ends at '@' (or '_')
  if (digits == 0 || (sign < us && sign + 1 == us)) return 0;
  long pid = 0;
  const auto r = std::from_chars(rest.data(), rest.data() + digits, pid);
  if (r.ec != std::errc() || r.ptr != rest.data() + digits || pid <= 0) return 0;
  for (const char c : rest.substr(us + 1)) {
    if (c < '0' || c > '9') return 0;
  }
  return pid;
}

/// Removes the temporaries in @p dir that processes of this host which no
/// longer exist left behind (of target file name @p target only, when it is
/// not empty); another host's are never touched.
/// Never throws; a file that cannot be removed is left.
/// @return how many were removed.
inline std::size_t remove_stale_temporaries(const std::filesystem::path& dir,
                                            std::string_view target = {}) {
  namespace fs = std::filesystem;
  std::size_t removed = 0;
  std::error_code ec;
  fs::directory_iterator it(dir, ec);
  if (ec) return 0;
  const long self = static_cast<long>(::getpid());
  for (const fs::directory_iterator end; it != end; it.increment(ec)) {
    if (ec) break;
    const std::string name = it->path().filename().string();
    const long pid = temp_file_owner(name, target);
    if (pid == 0 || pid == self) continue;
    const std::string_view host = temp_file_host(name);
    if (!host.empty() && host != temp_host()) continue;  // its pid means nothing here
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;  // alive, or not ours
    std::error_code rm;
    if (it->is_regular_file(rm) && fs::remove(it->path(), rm)) ++removed;
  }
  return removed;
}

}  // namespace afford
