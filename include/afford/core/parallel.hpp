// SPDX-License-Identifier: MIT
/// @file
/// A small parallel-for on std::thread: static contiguous chunks over all
/// cores (or a given count), exceptions propagated to the caller.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace afford {

/// Number of threads to use for @p requested (0 = all hardware threads).
inline unsigned resolve_threads(unsigned requested) {
  if (requested > 0) return requested;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw > 0 ? hw : 1U;
}

/// Calls fn(i) for every i in [0, n), spread over @p threads threads
/// (0 = all cores). Work is handed out in blocks of @p grain indices from a
/// shared counter, so uneven tasks balance. The caller's thread works too.
///
/// Determinism is the caller's part: fn(i) must depend on i only (derive any
/// randomness from i, see derive_seed) and write only to slot i.
/// If any call throws, the remaining blocks are skipped and the first
/// exception (by time) is rethrown here after all threads have joined.
/// @tparam Fn callable as fn(std::size_t)
template <class Fn>
void parallel_for(std::size_t n, Fn&& fn, unsigned threads = 0, std::size_t grain = 1) {
  if (n == 0) return;
  grain = std::max<std::size_t>(grain, 1);
  const auto t = static_cast<unsigned>(
      std::min<std::size_t>(resolve_threads(threads), (n + grain - 1) / grain));
  if (t <= 1) {
    for (std::size_t i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto worker = [&]() {
    for (;;) {
      if (failed.load(std::memory_order_relaxed)) return;
      const std::size_t begin = next.fetch_add(grain, std::memory_order_relaxed);
      if (begin >= n) return;
      const std::size_t end = std::min(n, begin + grain);
      try {
        for (std::size_t i = begin; i < end; ++i) fn(i);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        failed.store(true, std::memory_order_relaxed);
        return;
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(t - 1);
  for (unsigned k = 0; k + 1 < t; ++k) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace afford
