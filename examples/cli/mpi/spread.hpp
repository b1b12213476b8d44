// SPDX-License-Identifier: MIT
/// @file
/// Tasks (objects, reproduce's cells) spread over MPI ranks, their result
/// blobs gathered to rank 0 in task order, and a failure on any rank turned
/// into one clear message and one exit status on every rank.
///
/// Task i runs on rank i mod N. Every random choice inside a task is keyed
/// by the task (its object's stream key, its cell), never by the rank, so
/// the gathered results — and the files rank 0 writes from them — are the
/// same bytes for any N (docs/distributed.md).
#pragma once

#include <cstddef>
#include <cstdint>
#include <exception>
#include <mutex>
#include <new>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "../args.hpp"
#include "afford/core/error.hpp"
#include "afford/core/parallel.hpp"
#include "bytes.hpp"
#include "ranks.hpp"

namespace afford::cli::mpi {

/// A task failed on some rank; every rank throws it with the same
/// message. main() prints it once (on rank 0) and every rank exits with
/// exit_code() (2 when the task's error was a usage error, else 1).
class rank_failure : public std::runtime_error {
 public:
  rank_failure(const std::string& message, int exit_code)
      : std::runtime_error(message), exit_code_(exit_code) {}
  [[nodiscard]] int exit_code() const { return exit_code_; }

 private:
  int exit_code_;
};

/// The rank that runs task @p i of a job of @p size ranks.
[[nodiscard]] constexpr int owner(std::size_t i, int size) {
  return static_cast<int>(i % static_cast<std::size_t>(size));
}

/// The indices in [0, @p n) that @p ranks's own rank runs, ascending.
[[nodiscard]] inline std::vector<std::size_t> my_tasks(const Ranks& ranks, std::size_t n) {
  std::vector<std::size_t> mine;
  for (std::size_t i = static_cast<std::size_t>(ranks.rank()); i < n;
       i += static_cast<std::size_t>(ranks.size())) {
    mine.push_back(i);
  }
  return mine;
}

/// Runs @p fn and returns 0, or, when it throws, the exit status of its
/// error (2 for a usage error, else 1) with its message in @p what.
template <class Fn>
int caught(Fn&& fn, std::string& what) {
  try {
    fn();
    return 0;
  } catch (const usage_error& e) {
    what = e.what();
    return 2;
  } catch (const std::bad_alloc&) {
    what = "out of memory (try fewer objects or particles)";
    return 1;
  } catch (const std::exception& e) {
    what = e.what();
    return 1;
  }
}

/// Runs work(i) for every task i in [0, n) and returns the n result blobs,
/// in task order, on rank 0 (an empty vector on the other ranks; with
/// @p everyone, on every rank).
///
/// One rank: work(i) for every i over @p threads threads (parallel_for;
/// 1 = in order on the calling thread), and an exception propagates
/// unchanged.
/// Several ranks: each runs its own tasks (over @p threads threads); a task
/// that throws is caught, and once every rank is done each throws
/// rank_failure("rank R, NAME: what") for the failed task of lowest index
/// (NAME = name_of(i), e.g. "object 'mug_3'"), so no rank writes a file.
/// @param done called after each finished task of this rank, one call at a
///        time, with the task and how many of this rank's tasks are done
///        and how many it has
template <class NameOf, class Work, class Done>
std::vector<std::string> spread(const Ranks& ranks, std::size_t n, NameOf&& name_of, Work&& work,
                                Done&& done, unsigned threads = 1, bool everyone = false) {
  const std::vector<std::size_t> mine = ranks.distributed() ? my_tasks(ranks, n) : [n] {
    std::vector<std::size_t> all(n);
    for (std::size_t i = 0; i < n; ++i) all[i] = i;
    return all;
  }();
  std::vector<std::string> results(mine.size());
  std::vector<std::string> errors(mine.size());
  std::vector<int> codes(mine.size(), 0);
  std::mutex report;
  std::size_t finished = 0;
  parallel_for(
      mine.size(),
      [&](std::size_t k) {
        if (!ranks.distributed()) {
          results[k] = work(mine[k]);
        } else {
          codes[k] = caught([&] { results[k] = work(mine[k]); }, errors[k]);
        }
        const std::lock_guard<std::mutex> lock(report);
        done(mine[k], ++finished, mine.size());
      },
      threads, 1);
  if (!ranks.distributed()) return results;

  // Every rank learns whether (and where) a task failed: the status goes to
  // all ranks, the results to rank 0 only.
  ByteWriter status;
  for (std::size_t k = 0; k < mine.size(); ++k) {
    if (codes[k] == 0) continue;
    status.u64(mine[k]).i64(codes[k]).str(errors[k]);
    break;  // this rank's failed task of lowest index
  }
  const std::vector<std::string> statuses = ranks.all_gather(status.take());
  std::size_t worst = n;
  int worst_rank = 0, worst_code = 0;
  std::string worst_what;
  for (std::size_t r = 0; r < statuses.size(); ++r) {
    if (statuses[r].empty()) continue;
    ByteReader in(statuses[r]);
    const auto task = static_cast<std::size_t>(in.u64());
    const auto code = static_cast<int>(in.i64());
    std::string what = in.str();
    if (task < worst) {
      worst = task;
      worst_rank = static_cast<int>(r);
      worst_code = code;
      worst_what = std::move(what);
    }
  }
  if (worst < n) {
    const std::string name = name_of(worst);
    // The message may name the object already ("object 'x': …"): once is enough.
    if (worst_what.rfind(name + ": ", 0) == 0) worst_what.erase(0, name.size() + 2);
    throw rank_failure("rank " + std::to_string(worst_rank) + ", " + name + ": " + worst_what,
                       worst_code);
  }

  ByteWriter blob;
  for (std::size_t k = 0; k < mine.size(); ++k) blob.u64(mine[k]).str(results[k]);
  const std::string bytes = blob.take();
  const std::vector<std::string> blobs = everyone ? ranks.all_gather(bytes) : ranks.gather(bytes);
  std::vector<std::string> ordered;
  if (!ranks.root() && !everyone) return ordered;
  ordered.resize(n);
  std::vector<bool> seen(n, false);
  for (const auto& b : blobs) {
    ByteReader in(b);
    while (!in.done()) {
      const auto i = static_cast<std::size_t>(in.u64());
      if (i >= n || seen[i]) throw io_error("MPI results: task " + std::to_string(i) + " twice");
      seen[i] = true;
      ordered[i] = in.str();
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!seen[i]) throw io_error("MPI results: task " + std::to_string(i) + " is missing");
  }
  return ordered;
}

/// Runs @p step on rank 0 alone — a step only rank 0 does between two
/// collectives (make the output folder, write a file, look up the cache) —
/// and tells every rank how it went, so that a failure there ends every
/// rank instead of leaving the others waiting in the next collective for
/// ever. @p step returns a std::string (or nothing): rank 0's answer, which
/// every rank gets back.
/// One rank: @p step runs, and an exception propagates unchanged.
/// Several ranks: every rank must call it at the same point; when @p step
/// throws on rank 0, every rank throws rank_failure("rank 0: what", 2 for
/// a usage error else 1), which main() prints once.
template <class Step>
std::string on_root(const Ranks& ranks, Step&& step) {
  const auto run = [&]() -> std::string {
    if constexpr (std::is_void_v<std::invoke_result_t<Step&>>) {
      step();
      return {};
    } else {
      return step();
    }
  };
  if (!ranks.distributed()) return run();
  ByteWriter status;
  if (ranks.root()) {
    std::string answer, what;
    const int code = caught([&] { answer = run(); }, what);
    status.i64(code).str(code == 0 ? answer : what);
  }
  std::string bytes = status.take();
  ranks.broadcast(bytes);
  ByteReader in(bytes);
  const auto code = static_cast<int>(in.i64());
  std::string answer = in.str();
  if (code != 0) throw rank_failure("rank 0: " + answer, code);
  return answer;
}

}  // namespace afford::cli::mpi
