// SPDX-License-Identifier: MIT
/// @file
/// Progress of long subcommands on stderr: a live bar with the elapsed time
/// and an ETA when stderr is a terminal, else a plain line every few
/// seconds (and at the end of each task), so logs of batch jobs show it
/// too. `--quiet` silences it. stdout (the figure lines) is never touched.
#pragma once

#include <unistd.h>

#include <chrono>
#include <cstddef>
#include <cstdio>
#include <mutex>
#include <string>
#include <string_view>

namespace afford::cli {

/// Reports "task done/total (item)" lines for one subcommand.
/// Thread-safety: update() and note() may be called from any thread.
class Progress {
 public:
  /// @param command the subcommand's name, prefixed to every line
  /// @param quiet nothing is printed
  /// @param interval seconds between plain lines when stderr is not a terminal
  Progress(std::string command, bool quiet, double interval = 5.0)
      : command_(std::move(command)),
        quiet_(quiet),
        tty_(::isatty(STDERR_FILENO) != 0),
        interval_(interval),
        t0_(clock::now()),
        last_(t0_ - std::chrono::hours(1)) {}
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  ~Progress() { end_line(); }

  /// @p done of @p total items of @p task are finished (the last one @p item).
  void update(std::string_view task, std::size_t done, std::size_t total,
              std::string_view item = {}) {
    if (quiet_) return;
    const std::lock_guard<std::mutex> lock(mutex_);
    const auto now = clock::now();
    if (task != task_) {
      end_line();
      task_ = std::string(task);
      task_t0_ = now;
    }
    const bool finished = total > 0 && done >= total;
    const double since_last = seconds(last_, now);
    if (!tty_ && !finished && since_last < interval_) return;
    if (tty_ && !finished && since_last < 0.2) return;
    last_ = now;
    const double elapsed = seconds(task_t0_, now);
    std::string eta = "";
    // An ETA from under a second of work (often one cached item) is noise.
    if (done > 0 && total > done && elapsed >= min_eta_seconds) {
      const double rest = elapsed * static_cast<double>(total - done) / static_cast<double>(done);
      eta = ", eta " + clock_text(rest);
    }
    char counts[64];
    std::snprintf(counts, sizeof counts, "%zu/%zu", done, total);
    const std::string what = item.empty() ? std::string() : " (" + std::string(item) + ")";
    if (tty_) {
      std::fprintf(stderr, "\r\033[K%s: %s %s %s%s, %s%s", command_.c_str(), task_.c_str(),
                   bar(done, total).c_str(), counts, what.c_str(), clock_text(elapsed).c_str(),
                   eta.c_str());
      open_line_ = true;
      if (finished) end_line();
    } else {
      std::fprintf(stderr, "%s: %s %s%s, %s elapsed%s\n", command_.c_str(), task_.c_str(), counts,
                   what.c_str(), clock_text(elapsed).c_str(), eta.c_str());
    }
    std::fflush(stderr);
  }

  /// One line of its own (a stage starts, a file is written).
  void note(const std::string& line) {
    if (quiet_) return;
    const std::lock_guard<std::mutex> lock(mutex_);
    end_line();
    std::fprintf(stderr, "%s: %s\n", command_.c_str(), line.c_str());
    std::fflush(stderr);
  }

  /// Seconds since construction.
  [[nodiscard]] double elapsed() const { return seconds(t0_, clock::now()); }

 private:
  using clock = std::chrono::steady_clock;
  static constexpr double min_eta_seconds = 1.0;  ///< no ETA before this much of a task

  static double seconds(clock::time_point a, clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  }
  static std::string clock_text(double s) {
    const long t = static_cast<long>(s + 0.5);
    char buf[32];
    if (t >= 3600) {
      std::snprintf(buf, sizeof buf, "%ldh%02ldm", t / 3600, (t / 60) % 60);
    } else {
      std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
    }
    return buf;
  }
  static std::string bar(std::size_t done, std::size_t total) {
    constexpr std::size_t width = 24;
    const std::size_t filled = total > 0 ? std::min(width, done * width / total) : 0;
    return "[" + std::string(filled, '#') + std::string(width - filled, '.') + "]";
  }
  void end_line() {
    if (open_line_) std::fputc('\n', stderr);
    open_line_ = false;
  }

  std::string command_;
  bool quiet_;
  bool tty_;
  double interval_;
  clock::time_point t0_;
  clock::time_point last_;
  clock::time_point task_t0_;
  std::string task_;
  bool open_line_ = false;
  std::mutex mutex_;
};

}  // namespace afford::cli
