// SPDX-License-Identifier: MIT
/// @file
/// Wall time per named pipeline stage ("sense", "features", "simulate",
/// "learn", "vote", …), summed over calls and threads: data for the
/// programs' printed figures, never printed by the library.
#pragma once

#include <chrono>
#include <cstddef>
#include <map>
#include <mutex>
#include <string>
#include <utility>

namespace afford {

/// Wall time per named stage, summed over calls.
/// Thread-safety: add() and entries() may be called from any thread.
class StageTimes {
 public:
  /// Adds @p seconds to @p stage (and one call).
  void add(const std::string& stage, double seconds) {
    const std::lock_guard<std::mutex> lock(mutex_);
    auto& e = entries_[stage];
    e.first += seconds;
    e.second += 1;
  }
  /// stage → (seconds, calls), sorted by name.
  [[nodiscard]] std::map<std::string, std::pair<double, std::size_t>> entries() const {
    const std::lock_guard<std::mutex> lock(mutex_);
    return entries_;
  }

 private:
  mutable std::mutex mutex_;
  std::map<std::string, std::pair<double, std::size_t>> entries_;
};

/// Adds its own lifetime to a stage of a StageTimes; does nothing when the
/// StageTimes pointer is null.
class ScopedStage {
 public:
  ScopedStage(StageTimes* times, std::string stage)
      : times_(times), stage_(std::move(stage)), t0_(std::chrono::steady_clock::now()) {}
  ScopedStage(const ScopedStage&) = delete;
  ScopedStage& operator=(const ScopedStage&) = delete;
  ~ScopedStage() {
    if (times_ != nullptr) {
      times_->add(stage_,
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count());
    }
  }

 private:
  StageTimes* times_;
  std::string stage_;
  std::chrono::steady_clock::time_point t0_;
};

}  // namespace afford
